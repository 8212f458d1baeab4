import dataclasses

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.sfm_pedestrian import MixedPedestrian, SocialForcePedestrian, seat_index
from negotiation.agents.social_force import CrossingState
from negotiation.env import SharedSpaceEnv
from negotiation.levels import PedestrianDecision
from negotiation.scenarios import Scenario, get_scenario


def stopped_vehicle_scenario(intent: float) -> Scenario:
    base = get_scenario("paper-sfm")
    initial = dataclasses.replace(
        base.initial, vehicle_x=-40.0, vehicle_speed_mean=0.0, vehicle_speed_std=0.0,
        intent_probability=intent,
    )
    return dataclasses.replace(base, initial=initial, time_limit=8.0)


def walk(scenario: Scenario, seed: int = 0) -> tuple[list, list, SocialForcePedestrian]:
    env = SharedSpaceEnv(scenario)
    pedestrian = SocialForcePedestrian("pedestrian_0", env.scenario)
    observations, _ = env.reset(seed=seed)
    pedestrian.reset(seed)
    ys, decisions = [], []
    while env.agents:
        action = pedestrian.act(observations["pedestrian_0"])
        decisions.append(action["decision"])
        observations, *_ = env.step(
            {VEHICLE: {"acceleration": np.array([0.0])}, "pedestrian_0": action}
        )
        ys.append(env.world.positions[0, 1])  # the vehicle stands still, far away
    return ys, decisions, pedestrian


def test_pedestrian_with_intent_crosses_when_the_vehicle_is_far() -> None:
    ys, decisions, pedestrian = walk(stopped_vehicle_scenario(intent=1.0))
    assert ys[-1] > 1.5  # reached the far side of the road
    assert PedestrianDecision.CROSS in decisions
    assert pedestrian.crossing_state in (CrossingState.CROSS, CrossingState.FINISH)


def test_pedestrian_without_intent_waits_in_the_near_zone() -> None:
    ys, decisions, pedestrian = walk(stopped_vehicle_scenario(intent=0.0))
    assert -3.5 <= ys[-1] < -1.5  # in the near zone, not on the road
    assert decisions[-1] == PedestrianDecision.WAIT
    assert pedestrian.crossing_state is CrossingState.WAIT


def test_mixed_choice_is_reproducible_and_close_to_its_probability() -> None:
    scenario = get_scenario("paper-mixed")
    draws = [bool(scenario.sample(np.random.default_rng(seed)).constant_speed[0])
             for seed in range(1000)]
    again = [bool(scenario.sample(np.random.default_rng(seed)).constant_speed[0])
             for seed in range(1000)]
    assert draws == again
    share = np.mean(draws)
    # 0.5 +- 4 standard errors of a Bernoulli(0.5) mean over 1000 draws
    assert abs(share - 0.5) < 4 * np.sqrt(0.25 / 1000)


def test_mixed_pedestrian_follows_its_persona() -> None:
    env = SharedSpaceEnv("paper-mixed")
    pedestrian = MixedPedestrian("pedestrian_0", env.scenario)
    kinds = set()
    for seed in range(6):
        observations, _ = env.reset(seed=seed)
        pedestrian.reset(seed)
        constant = bool(env.initial_state.constant_speed[0])
        first = pedestrian.act(observations["pedestrian_0"])
        if constant:  # a constant-speed walker keeps its initial velocity exactly
            assert first["velocity"].tolist() == env.initial_state.velocities[0].tolist()
        kinds.add(constant)
    assert kinds == {True, False}


def test_seat_names_are_checked() -> None:
    assert seat_index("pedestrian_12") == 12
    with pytest.raises(ValueError, match="a pedestrian agent sits in a seat 'pedestrian_<k>'"):
        seat_index("vehicle")
