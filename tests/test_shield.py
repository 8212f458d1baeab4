import dataclasses

import numpy as np
import pytest

from negotiation.agents.safety import SafetyParams, check_command
from negotiation.env import SharedSpaceEnv
from negotiation.scenarios import Scenario, get_scenario
from negotiation.shield import (
    ShieldParams,
    ShieldReason,
    ShieldVerdict,
    geometry,
    shield_command,
    stopping_distance,
)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return get_scenario("crossing")


def verdict(scenario: Scenario, x: float, speed: float, pedestrian: tuple[float, ...],
            planned: float = 0.0, **params: float) -> ShieldVerdict:
    return shield_command(x, speed, planned, False, np.array([pedestrian]), scenario,
                          ShieldParams(**params))  # type: ignore[arg-type]


def test_a_body_on_the_path_that_the_plan_would_hit_brings_full_braking(
    scenario: Scenario,
) -> None:
    # front at x = 2 - ... : vehicle at -5 (front -3), walker standing in the lane at x = 0
    # gap 3 - 0.27 - 0.2 = 2.53 m; at 6 m/s full braking needs 3 m: emergency as well
    result = verdict(scenario, -5.0, 5.0, (0.0, 0.0, 0.0, 0.0), planned=1.0)
    assert result.reason is ShieldReason.ON_PATH and result.pedestrian == 0
    assert result.acceleration == scenario.vehicle.min_acceleration
    gap = 3.0 - 0.27 - 0.2
    assert result.emergency == (stopping_distance(5.0, 6.0) > gap)


def test_a_predicted_entry_brakes_before_the_body_is_on_the_path(scenario: Scenario) -> None:
    # walker at y = -2.5 walking at 1.4 m/s: enters |y| <= 1.17 m after 0.95 s, before a
    # vehicle at 6 m/s with its front 8 m away has passed; 6 m/s stops in 3 m + one step
    far = verdict(scenario, -12.0, 6.0, (0.0, -2.5, 0.0, 1.4))
    assert far.reason is ShieldReason.NONE  # room to stop later: the plan stands
    close = verdict(scenario, -5.6, 6.0, (0.0, -2.5, 0.0, 1.4))
    assert close.reason is ShieldReason.CONSTANT_VELOCITY
    assert close.acceleration == scenario.vehicle.min_acceleration and not close.emergency


def test_only_the_worst_case_speed_sees_a_brisk_walker_who_would_enter_in_time(
    scenario: Scenario,
) -> None:
    # heading at 0.6 m/s from y = -1.9: constant velocity enters after 1.2 s, when the
    # vehicle (rear past x = 0.27 after 0.95 s) has passed; at 2 m/s it enters after 0.37 s
    walker = (0.0, -1.9, 0.0, 0.6)
    result = verdict(scenario, -3.4, 6.0, walker)
    assert result.reason is ShieldReason.WORST_CASE
    assert verdict(scenario, -3.4, 6.0, walker, worst_case_speed=0.0).reason is (
        ShieldReason.NONE)
    standing = (0.0, -1.9, 0.0, 0.1)  # below heading_speed: not assumed to jump
    assert verdict(scenario, -3.4, 6.0, standing).reason is ShieldReason.NONE


def test_no_override_when_the_vehicle_passes_first_or_is_alongside(scenario: Scenario) -> None:
    # the walker enters after 2.3 s; the vehicle's rear is past it after 1.1 s
    assert verdict(scenario, -4.5, 6.0, (0.0, -4.4, 0.0, 1.4)).reason is ShieldReason.NONE
    # body beside the vehicle, walking into its side: braking would keep the car in its way
    assert verdict(scenario, 0.0, 3.0, (0.5, -1.6, 0.0, 1.4)).reason is ShieldReason.NONE
    # already braking fully: nothing to change
    braking = verdict(scenario, -4.0, 2.0, (0.0, 0.0, 0.0, 0.0), planned=-6.0)
    assert braking.reason is ShieldReason.NONE


def test_the_on_path_check_of_the_controllers_is_the_shield_on_the_path(
    scenario: Scenario,
) -> None:
    body = np.array([[0.0, 0.0, 0.0, 0.0]])
    result = check_command(-5.0, 5.0, 1.0, body, scenario, SafetyParams())
    assert result.overridden and result.acceleration == scenario.vehicle.min_acceleration
    entering = np.array([[0.0, -2.5, 0.0, 1.4]])  # not on the path yet: not its business
    assert not check_command(-5.6, 6.0, 0.0, entering, scenario, SafetyParams()).overridden


def test_the_env_raises_the_emergency_flag_for_the_pedestrians(scenario: Scenario) -> None:
    env = SharedSpaceEnv(get_scenario("crossing-deterministic"))
    observations, _ = env.reset(seed=0)
    world = env.world
    # the walker on the path 2.5 m (+ margins) ahead of the front: only the emergency flag
    # (8 m/s^2) stops short from 6 m/s
    ahead = world.vehicle.x + 2.0 + 2.5 + 0.27 + 0.2
    env._world = world._replace(  # noqa: SLF001 - a test sets up the state
        positions=np.array([[ahead, 0.0]]), velocities=np.zeros((1, 2)))
    env._seen = [np.array([[ahead, 0.0, 0.0, 0.0]])]  # noqa: SLF001 - and what the vehicle saw
    action = {"acceleration": np.array([0.0]), "emergency_brake": 0}
    walk = {"velocity": np.zeros(2), "intention": np.array([0.5])}
    observations, *_ = env.step({"vehicle": action, "pedestrian_0": walk})
    assert observations["pedestrian_0"]["emergency_brake"] == 1
    assert env.world.vehicle.acceleration == pytest.approx(-8.0)
    off = dataclasses.replace(get_scenario("crossing-deterministic"),
                              shield=ShieldParams(enabled=False))
    env = SharedSpaceEnv(off)
    env.reset(seed=0)
    env._world = env.world._replace(  # noqa: SLF001
        positions=np.array([[world.vehicle.x + 5.5, 0.0]]), velocities=np.zeros((1, 2)))
    observations, *_ = env.step({"vehicle": action, "pedestrian_0": walk})
    assert observations["pedestrian_0"]["emergency_brake"] == 0


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("horizon", 0.0, r"ShieldParams.horizon must be a finite number > 0 \[s\], got 0.0"),
        ("lateral_margin", -0.1, r"ShieldParams.lateral_margin must be a finite number >= 0"),
        ("worst_case_speed", float("nan"), r"ShieldParams.worst_case_speed must be a finite"),
        ("enabled", 1, r"ShieldParams.enabled must be True or False, got 1"),
    ],
)
def test_bad_shield_parameters_are_rejected(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ShieldParams(**{field: value})  # type: ignore[arg-type]


def test_the_env_shield_acts_on_what_the_vehicle_saw() -> None:
    env = SharedSpaceEnv(get_scenario("crossing-deterministic"))
    env.reset(seed=0)
    world = env.world
    far = np.array([[world.vehicle.x + 40.0, -6.0]])  # truly far off the road
    env._world = world._replace(positions=far, velocities=np.zeros((1, 2)))  # noqa: SLF001
    ahead = world.vehicle.x + 2.0 + 2.5 + 0.27 + 0.2
    env._seen = [np.array([[ahead, 0.0, 0.0, 0.0]])]  # noqa: SLF001 - a sensor sees it on the path
    action = {"acceleration": np.array([0.0]), "emergency_brake": 0}
    walk = {"velocity": np.zeros(2), "intention": np.array([0.5])}
    observations, *_ = env.step({"vehicle": action, "pedestrian_0": walk})
    assert observations["pedestrian_0"]["emergency_brake"] == 1


def test_constants_derived_once_give_the_verdict_of_the_cached_ones(scenario: Scenario) -> None:
    params = scenario.shield
    constants = geometry(scenario, params)
    rng = np.random.default_rng(0)
    for _ in range(200):
        pedestrians = rng.uniform((-6.0, -4.0, -1.5, -1.5), (8.0, 4.0, 1.5, 1.5), (3, 4))
        x, speed, planned = rng.uniform(-8.0, 0.0), rng.uniform(0.0, 8.0), rng.uniform(-3, 2)
        assert shield_command(x, speed, planned, False, pedestrians, scenario, params,
                              constants) == shield_command(x, speed, planned, False,
                                                           pedestrians, scenario, params)
