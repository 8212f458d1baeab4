"""Controllers in a lane beside the road's centre measure the road from the centreline."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.belief import WAITING
from negotiation.agents.mpc.controller import MpcVehicle
from negotiation.agents.protocol import Agent, Seat
from negotiation.agents.registry import pedestrian_factory, vehicle_factory
from negotiation.agents.rule_based import RuleBasedVehicle
from negotiation.env import SharedSpaceEnv
from negotiation.paths import StraightPath
from negotiation.road_frame import RoadFrame
from negotiation.rollout import build_agents, run_episode
from negotiation.scenarios import Scenario, get_scenario
from negotiation.scenarios.setup import get_setup
from negotiation.zones import Zone, ZoneGeometry

TWO_LANES = ZoneGeometry(road_width=6.0)
BASE = dataclasses.replace(get_scenario("crossing"), zones=TWO_LANES, time_limit=6.0)
IN_LANE = dataclasses.replace(BASE, paths=(StraightPath(origin=(0.0, -1.5)),))
"""One vehicle in the +x lane of a two-lane road (two-way's vehicle_0 alone)."""
SHIFTED = dataclasses.replace(
    BASE, zones=dataclasses.replace(TWO_LANES, centreline=StraightPath(origin=(0.0, 1.5)))
)
"""The same scene shifted by +1.5 m: the vehicle on y = 0, the road's centre at y = +1.5 m."""

CONTROLLERS = ["rule-based", "implicit-mpc", "explicit-mpc"]


def observations(scenario: Scenario, seed: int) -> list[dict]:
    """What a rule-based vehicle saw in one episode of ``scenario`` (constant-speed walker)."""
    env = SharedSpaceEnv(scenario)
    driver = RuleBasedVehicle(scenario)
    seen: list[dict] = []

    class Recorder:
        def reset(self, seed: int | None = None) -> None:
            driver.reset(seed)

        def act(self, observation: dict) -> dict:
            seen.append({key: np.copy(value) for key, value in observation.items()})
            return driver.act(observation)

    walker = pedestrian_factory("constant-speed")(Seat("pedestrian_0", scenario))
    run_episode(env, {VEHICLE: Recorder(), "pedestrian_0": walker}, seed=seed)
    return seen


def accelerations(vehicle: Agent, seen: list[dict]) -> list[float]:
    vehicle.reset(0)
    return [float(vehicle.act(observation)["acceleration"][0]) for observation in seen]


@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_controller_in_a_lane_acts_like_one_on_a_shifted_scene(name: str) -> None:
    seen = observations(IN_LANE, seed=1)
    in_lane = vehicle_factory(name)(Seat(VEHICLE, IN_LANE))
    shifted = vehicle_factory(name)(Seat(VEHICLE, SHIFTED))
    assert in_lane.road == shifted.road == RoadFrame(offset=1.5)
    assert accelerations(in_lane, seen) == accelerations(shifted, seen)


@pytest.mark.parametrize("name", ["rule-based", "implicit-mpc"])
def test_the_road_s_place_changes_what_a_lane_controller_does(name: str) -> None:
    seen = observations(IN_LANE, seed=1)
    in_lane = vehicle_factory(name)(Seat(VEHICLE, IN_LANE))
    centred = vehicle_factory(name)(Seat(VEHICLE, BASE))  # the road on its own path
    assert centred.road == RoadFrame()
    assert accelerations(in_lane, seen) != accelerations(centred, seen)


def test_each_vehicle_of_two_way_gets_its_own_road() -> None:
    env = SharedSpaceEnv("two-way")
    agents = build_agents(env, ["implicit-mpc", "rule-based"], setup=get_setup("two-way"))
    assert agents["vehicle_0"].road == RoadFrame(offset=1.5)
    assert agents["vehicle_1"].road == RoadFrame(
        offset=1.5, mirrored=True)


def test_the_rules_see_a_walker_in_the_other_lane_still_on_the_road() -> None:
    vehicle = RuleBasedVehicle(IN_LANE, road=RoadFrame(offset=1.5))
    vehicle.reset(0)
    start = np.array([[5.0, -3.5, 0.0, 1.2]])  # world y = -5.0: below the road
    assert not vehicle.crossed(start)[0]
    other_lane = np.array([[5.0, 3.5, 0.0, 1.2]])  # world y = +2.0: in the far lane
    assert not vehicle.crossed(other_lane)[0]
    beyond = np.array([[5.0, 5.0, 0.0, 1.2]])  # world y = +3.5: off the road beyond it
    assert vehicle.crossed(beyond)[0]


def test_the_mpc_lowers_a_walker_who_can_still_stop_at_its_kerb() -> None:
    # in the +x lane a walker 1.5 m from the road's edge (world y = -4.5 m) walking at
    # 0.8 m/s can still stop at the kerb; measured from the vehicle's own path it looked
    # as if it were on the road already
    walker = np.array([[5.0, -3.0, 0.0, 0.8]])
    near, intention = np.array([int(Zone.NEAR)]), np.array([0.1])
    waiting = np.zeros((1, 3))
    waiting[0, WAITING] = 1.0
    lane = MpcVehicle(IN_LANE, "explicit", road=RoadFrame(offset=1.5))
    scale, _ = lane.lowered(near, intention, walker, waiting)
    assert scale[0] < 1.0
    on_path = MpcVehicle(IN_LANE, "explicit", road=RoadFrame())
    scale, _ = on_path.lowered(near, intention, walker, waiting)
    assert scale[0] == 1.0


def test_the_sfm_prediction_of_a_lane_keeps_a_waiting_walker_at_its_real_kerb() -> None:
    # from above the road (world y = +3.5 m, d = +5.0 m in the +x lane) without intent
    walkers = np.array([[6.0, 5.0, 0.0, -1.0]])
    intention = np.array([0.1])
    lane = MpcVehicle(IN_LANE, "implicit", road=RoadFrame(offset=1.5))
    predicted = lane.sfm_prediction(-8.0, 6.0, walkers, intention)
    assert predicted.shape == (1, lane.params.horizon_steps + 1, 2)
    np.testing.assert_array_equal(predicted[:, 0], walkers[:, :2])  # in the vehicle's frame
    from_centre = predicted[0, :, 1] - 1.5
    assert from_centre.min() > IN_LANE.zones.road_half_width  # it stops before the road


def test_a_lone_vehicle_in_a_lane_of_two_way_s_road_does_not_wait_for_nothing() -> None:
    # before the road was measured from the centreline 8 of 10 such runs hit the time limit
    lone = dataclasses.replace(get_scenario("two-way"), paths=(StraightPath(origin=(0.0, -1.5)),))
    setup = dataclasses.replace(get_setup("two-way"), scenario=lone)
    env = SharedSpaceEnv(lone)
    agents = build_agents(env, "implicit-mpc", setup=setup)
    results = [run_episode(env, agents, seed=seed) for seed in range(4)]
    assert not any(r.collided for r in results)
    assert not any(r.truncated for r in results)
