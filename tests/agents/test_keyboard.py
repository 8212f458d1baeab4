import math
from pathlib import Path

import numpy as np
import pytest

from negotiation.actions import VEHICLE, check_actions
from negotiation.agents.keyboard import KeyboardPedestrian, KeyCommand
from negotiation.agents.protocol import Agent
from negotiation.agents.scripted import ScriptedPedestrian, load_script, save_script
from negotiation.agents.simple import CruiseVehicle
from negotiation.env import SharedSpaceEnv
from negotiation.levels.signals import PedestrianDecision
from negotiation.scenarios import Scenario, get_scenario

PEDESTRIAN = "pedestrian_0"


@pytest.fixture
def walker(scenario: Scenario) -> KeyboardPedestrian:
    return KeyboardPedestrian(scenario)


def press(walker: KeyboardPedestrian, *keys: str) -> None:
    for key in keys:
        assert walker.press(key), f"key {key!r} should do something"


def test_starts_still_facing_the_road_with_no_signals(walker: KeyboardPedestrian) -> None:
    assert walker.speed == 0.0
    assert walker.heading == 90.0
    assert walker.intention == 0.0
    assert walker.decision is PedestrianDecision.NONE
    assert walker.velocity.tolist() == [0.0, 0.0]


def test_up_and_down_step_the_speed_without_drift(walker: KeyboardPedestrian) -> None:
    press(walker, *["up"] * 7)
    assert walker.speed == 1.4  # exactly, not 1.4000000000000001
    assert walker.velocity.tolist() == [0.0, 1.4]  # heading 90 deg: along +y only
    press(walker, "down", "down")
    assert walker.speed == 1.0
    press(walker, *["down"] * 9)
    assert walker.speed == 0.0, "speed must not go negative"


def test_speed_is_capped_at_the_pedestrians_max_speed(walker: KeyboardPedestrian) -> None:
    press(walker, *["up"] * 40)
    assert walker.speed == walker.scenario.pedestrian.max_speed
    press(walker, "space")
    assert walker.speed == 0.0


def test_left_and_right_turn_the_heading(walker: KeyboardPedestrian) -> None:
    press(walker, "up", "up", "up", "up", "up", "left")
    assert walker.heading == 105.0
    vx, vy = walker.velocity
    assert vx == pytest.approx(1.0 * math.cos(math.radians(105)), abs=1e-9)
    assert vy == pytest.approx(1.0 * math.sin(math.radians(105)), abs=1e-9)
    press(walker, *["right"] * 8)
    assert walker.heading == 345.0  # wrapped into [0, 360)
    assert walker.velocity[1] < 0.0 < walker.velocity[0]


def test_number_keys_set_the_intention_and_plus_minus_fine_tune(
    walker: KeyboardPedestrian,
) -> None:
    press(walker, "7")
    assert walker.intention == 0.7
    press(walker, "[3]")  # keypad
    assert walker.intention == 0.3
    press(walker, "=", "+")
    assert walker.intention == 0.4
    press(walker, "-", "[-]", "[-]")
    assert walker.intention == 0.25
    press(walker, "9", "=", "=", "=")
    assert walker.intention == 1.0, "intention is capped at 1"
    press(walker, "0", "-")
    assert walker.intention == 0.0, "intention is floored at 0"


def test_c_and_w_toggle_the_strategic_decision(walker: KeyboardPedestrian) -> None:
    press(walker, "c")
    assert walker.decision is PedestrianDecision.CROSS
    press(walker, "w")
    assert walker.decision is PedestrianDecision.WAIT
    press(walker, "w")
    assert walker.decision is PedestrianDecision.NONE
    walker.apply(KeyCommand.TOGGLE_CROSS)
    assert walker.decision is PedestrianDecision.CROSS


def test_other_keys_do_nothing(walker: KeyboardPedestrian) -> None:
    assert walker.press("x") is False
    assert walker.press("f5") is False
    assert (walker.speed, walker.intention) == (0.0, 0.0)


def test_actions_are_valid_and_logged(scenario: Scenario) -> None:
    env = SharedSpaceEnv(scenario)
    walker = KeyboardPedestrian(scenario)
    observations, _ = env.reset(seed=0)
    press(walker, "up", "8", "c")
    action = walker.act(observations[PEDESTRIAN])
    _, checked = check_actions({VEHICLE: {"acceleration": 0.0}, PEDESTRIAN: action}, scenario)
    assert checked.velocity[0].tolist() == [0.0, 0.2]
    assert checked.intention[0] == 0.8
    assert checked.decision[0] == PedestrianDecision.CROSS
    assert checked.plan_length[0] == scenario.plan_horizon
    timeline = walker.timeline()
    assert timeline.times.tolist() == [0.0]
    assert timeline.velocities.tolist() == [[0.0, 0.2]]
    walker.reset()
    with pytest.raises(ValueError, match="has sent no action yet"):
        walker.timeline()


def _drive(env: SharedSpaceEnv, pedestrian: Agent, keys_at: dict[int, list[str]]) -> dict:
    observations, _ = env.reset(seed=3)
    vehicle = CruiseVehicle(env.scenario)
    step = 0
    while env.agents:
        if isinstance(pedestrian, KeyboardPedestrian):
            for key in keys_at.get(step, []):
                pedestrian.press(key)
        actions = {
            VEHICLE: vehicle.act(observations[VEHICLE]),
            PEDESTRIAN: pedestrian.act(observations[PEDESTRIAN]),
        }
        observations, *_ = env.step(actions)
        step += 1
    metrics = env.episode_metrics
    assert metrics is not None
    return metrics.as_dict()


def test_the_saved_timeline_replays_the_run_exactly(tmp_path: Path) -> None:
    scenario = get_scenario("crossing")
    walker = KeyboardPedestrian(scenario)
    keys_at = {0: ["3"], 2: ["up"] * 6, 5: ["left", "9"], 9: ["right", "right", "c"],
               14: ["space"], 20: ["up"] * 8, 25: ["w", "-"]}
    played = _drive(SharedSpaceEnv(scenario), walker, keys_at)
    path = tmp_path / "inputs.toml"
    save_script(path, walker.timeline(), comment="keyboard run")
    script = load_script(path)
    assert np.array_equal(script.velocities, walker.timeline().velocities)
    replayed = _drive(SharedSpaceEnv(scenario), ScriptedPedestrian(scenario, script), {})
    assert replayed == played


@pytest.mark.parametrize(
    ("steps", "message"),
    [
        ({"speed_step": 0.0}, "KeyboardPedestrian.speed_step must be a finite number > 0"),
        ({"heading_step": 270.0}, "KeyboardPedestrian.heading_step must lie in"),
        ({"intention_step": -0.1}, "KeyboardPedestrian.intention_step must lie in"),
    ],
)
def test_bad_steps_are_rejected(scenario: Scenario, steps: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        KeyboardPedestrian(scenario, **steps)
