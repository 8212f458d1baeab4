"""Going first past a walker the vehicle clears in time (``pass_ahead_margin``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from negotiation.agents.mpc.config import MpcConfig, build_mpc
from negotiation.agents.mpc.controller import MpcControllerParams, MpcVehicle
from negotiation.env import SharedSpaceEnv
from negotiation.rollout import build_agents, play_episode
from negotiation.scenarios import get_scenario
from negotiation.scenarios.setup import PAPER_MIXED_CONTROLLER, get_setup
from negotiation.seeding import episode_seed
from negotiation.zones import Zone

SAFE = np.array([int(Zone.SAFE)])  # the safe zone: no intention lowering there
X, SPEED = -12.5, 6.3  # [m], [m/s]: the rear passes x = 0 after ceil(14.77 / 6.3 / 0.1) = 24 steps
SCENARIO = get_scenario("paper-mixed")
BAND = SCENARIO.vehicle.half_width + SCENARIO.pedestrian.radius  # [m] 1.17


def vehicle(margin: float = 0.2) -> MpcVehicle:
    controller = MpcControllerParams(pass_ahead_margin=margin)
    return MpcVehicle(SCENARIO, "explicit", controller=controller)


def passes_first(v: MpcVehicle, pedestrians: np.ndarray) -> list[bool]:
    """``v.passes_first`` for a vehicle at ``X`` and ``SPEED``."""
    return v.passes_first(pedestrians, v.pass_steps(X, SPEED, pedestrians)).tolist()


def walker(y: float, vy: float, x: float = 0.0) -> np.ndarray:
    return np.array([[x, y, 0.0, vy]])


def test_a_walker_the_vehicle_passes_first_gets_the_lowered_d_min() -> None:
    v = vehicle()
    slow = walker(-3.5, 0.5)  # the band 4.66 s away; the rear is past after 2.4 s
    first = v.passes_first(slow, v.pass_steps(X, SPEED, slow))
    assert first.tolist() == [True]
    scale, d_min = v.lowered(SAFE, np.array([1.0]), slow, None, first)
    assert d_min[0] == pytest.approx(v.lowered_distance_floor)
    assert scale[0] == pytest.approx(v.controller.min_lowered_intention)


@pytest.mark.parametrize(
    ("y", "vy", "why"),
    [
        (-3.5, 1.4, "reaches the band 1.66 s later"),
        (-3.5, 1.0, "reaches the band 2.33 s later: before the rear has passed"),
        (-3.5, 0.9, "reaches the band 2.59 s later: within the 0.2 s margin of 2.4 s"),
        (-1.0, 0.5, "is in the band now"),
        (2.0, 1.0, "walks away from the band"),
        (-3.5, 0.0, "stands"),
    ],
)
def test_a_walker_who_may_meet_the_vehicle_keeps_d_min(y: float, vy: float, why: str) -> None:
    v = vehicle()
    first = v.passes_first(walker(y, vy), v.pass_steps(X, SPEED, walker(y, vy)))
    assert first.tolist() == [False], why
    scale, d_min = v.lowered(SAFE, np.array([1.0]), walker(y, vy), None, first)
    assert scale[0] == 1.0 and d_min[0] == v.spec.d_min


def test_a_walker_behind_the_rear_is_not_passed_first() -> None:
    v = vehicle()
    assert passes_first(v, walker(-3.5, 0.5, x=-16.0)) == [False]


def test_the_margin_is_measured_on_the_step_grid() -> None:
    # 14.77 m at 6.3 m/s is 2.34 s, counted as 24 steps: an entry 2.7 s away clears a margin
    # of 0.29 s, not one of 0.31 s
    coming = walker(-BAND - 2.7, 1.0)
    assert passes_first(vehicle(0.29), coming) == [True]
    assert passes_first(vehicle(0.31), coming) == [False]


def test_off_by_default() -> None:
    v = MpcVehicle(SCENARIO, "explicit")
    assert math.isinf(v.controller.pass_ahead_margin)
    assert passes_first(v, walker(-3.5, 0.5)) == [False]


@pytest.mark.parametrize("bad", [-0.1, math.nan])
def test_a_bad_margin_is_rejected(bad: float) -> None:
    with pytest.raises(ValueError, match=r"pass_ahead_margin must be >= 0 s \(inf: off\)"):
        MpcControllerParams(pass_ahead_margin=bad)


def test_the_explicit_mpc_goes_first_instead_of_an_emergency_stop() -> None:
    # paper-mixed, base seed 1, run 49: a constant-speed walker the vehicle can pass 0.5 s
    # before he reaches its path; without the rule it stops at 6 m/s^2 (J -12.37)
    setup = get_setup("paper-mixed")
    assert PAPER_MIXED_CONTROLLER.pass_ahead_margin == 0.2
    env = SharedSpaceEnv(setup.scenario)
    seed = episode_seed(1, 49)
    going = play_episode(env, build_agents(env, "explicit-mpc", setup=setup), seed).metrics
    config = setup.config_as("explicit-mpc", MpcConfig)
    off = dataclasses.replace(
        config, controller=dataclasses.replace(config.controller, pass_ahead_margin=math.inf)
    )
    stopping = dataclasses.replace(setup, configs={**setup.configs, "explicit-mpc": off})
    stopped = play_episode(env, build_agents(env, "explicit-mpc", setup=stopping), seed).metrics
    assert not going.collided and not stopped.collided
    assert going.j_overall > 5.0 and going.max_abs_acceleration < 1.0
    assert stopped.j_overall < -10.0 and stopped.max_abs_acceleration > 5.0
    assert going.min_clearance > stopped.min_clearance


def test_build_mpc_carries_the_margin() -> None:
    setup = get_setup("paper-mixed")
    v = build_mpc(setup.scenario, "implicit", setup.config_as("implicit-mpc", MpcConfig))
    assert v.controller.pass_ahead_margin == 0.2
