import dataclasses

import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.rule_based import RuleBasedVehicle, RuleParams
from negotiation.agents.simple import ConstantSpeedPedestrian
from negotiation.env import SharedSpaceEnv
from negotiation.levels import VehicleDecision
from negotiation.rollout import run_episode
from negotiation.scenarios import get_scenario


def episode(scenario_name: str, seed: int, **initial: object) -> tuple[SharedSpaceEnv, dict]:
    scenario = get_scenario(scenario_name)
    if initial:
        scenario = dataclasses.replace(
            scenario, initial=dataclasses.replace(scenario.initial, **initial)
        )
    env = SharedSpaceEnv(scenario)
    agents = {VEHICLE: RuleBasedVehicle(env.scenario),
              "pedestrian_0": ConstantSpeedPedestrian(env.scenario)}
    return env, run_episode(env, agents, seed=seed).as_dict()


def test_stops_for_a_crossing_pedestrian() -> None:
    _, metrics = episode("crossing-deterministic", 0)
    assert not metrics["collided"] and metrics["passed"]
    assert metrics["max_abs_acceleration"] > 2.0  # it braked


def test_drives_past_a_standing_pedestrian_with_low_intention() -> None:
    _, metrics = episode(
        "crossing-deterministic", 0, pedestrian_speed_mean=0.0, intention_with_intent=(0.1, 0.1)
    )
    assert metrics["passed"] and metrics["total_time"] < 3.5


def test_signals_yield_while_stopping() -> None:
    env = SharedSpaceEnv("crossing-deterministic")
    observations, _ = env.reset(seed=0)
    vehicle = RuleBasedVehicle(env.scenario)
    action = vehicle.act(observations[VEHICLE])
    assert action["decision"] == VehicleDecision.YIELD  # intention 0.9 > 0.68
    assert action["plan_length"] == env.scenario.plan_horizon


def test_no_collision_with_constant_speed_walkers_over_100_seeds() -> None:
    """Golden value: the rules stop for every straight walker of the crossing scenario."""
    results = [episode("crossing", seed)[1] for seed in range(100)]
    assert sum(r["collided"] for r in results) == 0
    assert sum(r["truncated"] for r in results) == 0


def test_bad_thresholds_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"RuleParams.high_intention must lie in \[0, 1\]"):
        RuleParams(high_intention=1.5)


def test_a_pedestrian_who_starts_on_the_plus_y_side_is_not_taken_for_passed() -> None:
    env = SharedSpaceEnv("crossing-deterministic")
    observations, _ = env.reset(seed=0)
    observation = dict(observations[VEHICLE])
    mirrored = observation["pedestrians"].copy()
    mirrored[:, 1] *= -1.0  # the same walker, mirrored: starts at +3.5 m, walks towards -y
    mirrored[:, 3] *= -1.0
    observation["pedestrians"] = mirrored
    vehicle = RuleBasedVehicle(env.scenario)
    vehicle.reset(0)
    assert vehicle.must_stop(observation).all()  # intention 0.9: stop, as on the -y side
    crossed = mirrored.copy()
    crossed[:, 1] = -2.5  # later: off the road on the far (-y) side
    observation["pedestrians"] = crossed
    assert not vehicle.must_stop(observation).any()
