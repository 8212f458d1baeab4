"""Several vehicles in the core: names, spaces, frames, per-vehicle metrics, mirrored scenes."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.test import parallel_api_test, parallel_seed_test

from negotiation.actions import vehicle_names
from negotiation.agents.protocol import Action, pedestrian_action
from negotiation.env import SharedSpaceEnv
from negotiation.levels import PedestrianDecision
from negotiation.paths import StraightPath, observed_vehicles
from negotiation.rollout import build_agents, play_episode, run_episode
from negotiation.scenarios import Scenario, get_scenario
from negotiation.spaces import Persona
from negotiation.vehicles import stacked
from negotiation.zones import ZoneGeometry
from tests.conftest import cruise, walk

LANES = (StraightPath(origin=(0.0, -1.5)), StraightPath(origin=(0.0, 1.5), heading=math.pi))


def two_lanes(n_pedestrians: int = 2) -> Scenario:
    """Two vehicles in opposite lanes of a 6 m road, pedestrians crossing both."""
    return dataclasses.replace(
        get_scenario("crossing"), name="two-lanes", n_pedestrians=n_pedestrians,
        zones=ZoneGeometry(road_width=6.0), paths=LANES,
    )


def mirrored(scenario: Scenario) -> Scenario:
    """``scenario`` turned by 180 degrees: the vehicle drives -x, pedestrians cross towards -y."""
    turn = StraightPath(heading=math.pi)
    return dataclasses.replace(
        scenario, zones=dataclasses.replace(scenario.zones, centreline=turn), paths=(turn,),
    )


class GoalWalker:
    """Walks to its goal at its desired speed (world frame) and says it crosses."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario

    def reset(self, seed: int | None = None) -> None:
        """Nothing to forget."""

    def act(self, observation: Mapping[str, Any]) -> Action:
        """Head for the goal."""
        persona = Persona.of(observation)
        own = observation["self"]
        to_goal = np.array(persona.goal) - own[:2]
        velocity = to_goal / max(float(np.hypot(*to_goal)), 1e-9) * persona.desired_speed
        return pedestrian_action(velocity, intention=persona.intention,
                                 decision=PedestrianDecision.CROSS,
                                 horizon=self.scenario.plan_horizon)


def test_vehicle_names() -> None:
    assert vehicle_names(1) == ("vehicle",)
    assert vehicle_names(3) == ("vehicle_0", "vehicle_1", "vehicle_2")
    with pytest.raises(ValueError, match="the number of vehicles must be an integer >= 1, got 0"):
        vehicle_names(0)


def test_two_vehicles_are_agents_with_their_spaces() -> None:
    env = SharedSpaceEnv(two_lanes(3))
    assert env.vehicle_agents == ["vehicle_0", "vehicle_1"]
    assert env.possible_agents == ["vehicle_0", "vehicle_1", "pedestrian_0", "pedestrian_1",
                                   "pedestrian_2"]
    single = SharedSpaceEnv(get_scenario("crossing"), n_pedestrians=3)
    vehicle = env.observation_space("vehicle_1")
    assert isinstance(vehicle, spaces.Dict)
    assert vehicle["vehicles"].shape == (2, 5)
    assert {k: v for k, v in vehicle.spaces.items() if k != "vehicles"} == dict(
        single.observation_space("vehicle").spaces)  # type: ignore[attr-defined]
    assert env.action_space("vehicle_1") == single.action_space("vehicle")
    pedestrian = env.observation_space("pedestrian_0")
    assert isinstance(pedestrian, spaces.Dict)
    assert "vehicle" not in pedestrian.spaces
    assert pedestrian["vehicles"].shape == (2, 5)
    assert pedestrian["channel_open"] == spaces.MultiBinary((2, 4))
    assert pedestrian["ehmi"] == spaces.MultiDiscrete([2, 2])
    assert pedestrian["plan"].shape == (2, 30, 2)
    assert pedestrian["emergency_brake"] == spaces.MultiDiscrete([2, 2])
    assert env.state_space.shape == (1 + 2 * 3 + 3 * 11,)


def test_stacking_a_space_over_vehicles() -> None:
    assert stacked(spaces.Discrete(3), 2) == spaces.MultiDiscrete([3, 3])
    box = stacked(spaces.Box(-1.0, 2.0, (4,)), 3)
    assert box == spaces.Box(-1.0, 2.0, (3, 4))
    with pytest.raises(ValueError, match="cannot stack a space over vehicles"):
        stacked(spaces.Text(3), 2)


@pytest.mark.filterwarnings("ignore:.*:UserWarning")
def test_pettingzoo_parallel_api_with_two_vehicles() -> None:
    parallel_api_test(SharedSpaceEnv(two_lanes()), num_cycles=200)
    parallel_seed_test(lambda: SharedSpaceEnv(two_lanes()), num_cycles=200)


def test_each_vehicle_observes_in_its_own_path_frame() -> None:
    scenario = two_lanes()
    env = SharedSpaceEnv(scenario)
    observations, _ = env.reset(seed=2)
    world = env.world
    states = np.column_stack((world.positions, world.velocities))
    for m, name in enumerate(env.vehicle_agents):
        seen = observations[name]
        np.testing.assert_array_equal(seen["vehicle"], world.vehicles[m])
        np.testing.assert_array_equal(seen["pedestrians"], LANES[m].local_states(states))
        assert env.observation_space(name).contains(seen)
    # the vehicle driving -x sees pedestrians walking world +y as moving to its right (-d)
    assert (observations["vehicle_1"]["pedestrians"][:, 3] < 0).all()
    assert (observations["vehicle_0"]["pedestrians"][:, 3] > 0).all()
    walker = observations["pedestrian_0"]
    assert env.observation_space("pedestrian_0").contains(walker)
    poses = observed_vehicles(walker, scenario.paths)
    np.testing.assert_array_equal(poses[:, :3], [[-12.5, -1.5, 0.0], [12.5, 1.5, math.pi]])
    np.testing.assert_array_equal(poses[:, 3], world.vehicles[:, 1])


def test_a_pedestrian_receives_each_vehicles_signals_on_its_own_channel() -> None:
    env = SharedSpaceEnv(two_lanes(1))
    env.reset(seed=0)
    ehmi = {"vehicle_0": cruise(ehmi=1, decision=1), "vehicle_1": cruise(ehmi=0, decision=2)}
    observations, *_ = env.step({**ehmi, "pedestrian_0": walk(vy=1.0)})
    walker = observations["pedestrian_0"]
    assert walker["ehmi"].tolist() == [1, 0]
    assert walker["decision"].tolist()[0] in (0, 1)  # the strategic level may be closed
    assert walker["channel_open"].shape == (2, 4)
    assert (walker["channel_open"][0] == walker["channel_open"][1]).all()  # one zone gates both


def test_an_action_error_names_the_vehicle() -> None:
    env = SharedSpaceEnv(two_lanes(1))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action of vehicle_1 lacks its operational command"):
        env.step({"vehicle_0": cruise(), "vehicle_1": {"ehmi": 1}, "pedestrian_0": walk()})
    with pytest.raises(ValueError, match=r"vehicle_0.acceleration must lie in \[-6.0, 2.0\]"):
        env.step({"vehicle_0": cruise(5.0), "vehicle_1": cruise(), "pedestrian_0": walk()})


def test_the_episode_ends_when_every_vehicle_has_passed() -> None:
    scenario = two_lanes(1)
    env = SharedSpaceEnv(scenario)
    env.reset(seed=1)
    # the pedestrian stays put far off the road; vehicle 1 drives, vehicle 0 crawls behind
    env._world = env.world._replace(  # noqa: SLF001 - a test sets up the state
        positions=np.array([[0.0, -8.0]]), velocities=np.zeros((1, 2)))
    env._seen = [np.zeros((1, 4))] * 2  # noqa: SLF001 - nothing threatening seen
    steps = 0
    infos: dict[str, Any] = {}
    while env.agents:
        actions = {"vehicle_0": cruise(-1.0 if steps < 20 else 2.0), "vehicle_1": cruise(2.0),
                   "pedestrian_0": walk()}
        _, rewards, terminated, _, infos = env.step(actions)
        steps += 1
    each = env.vehicle_metrics
    assert each is not None and set(each) == {"vehicle_0", "vehicle_1"}
    assert each["vehicle_0"].passed and each["vehicle_1"].passed
    assert each["vehicle_1"].total_time < each["vehicle_0"].total_time
    metrics = env.episode_metrics
    assert metrics is not None and metrics.passed and terminated["pedestrian_0"]
    assert metrics.total_time == pytest.approx(each["vehicle_0"].total_time)
    assert metrics.ttc_min == min(each[name].ttc_min for name in each)
    assert metrics.min_clearance == min(each[name].min_clearance for name in each)
    assert rewards["vehicle_0"] == each["vehicle_0"].j_overall
    assert rewards["vehicle_1"] == each["vehicle_1"].j_overall
    assert infos["pedestrian_0"]["vehicle_metrics"]["vehicle_1"] == each["vehicle_1"].as_dict()
    assert infos["vehicle_0"]["metrics"] == metrics.as_dict()


def test_a_collision_with_either_vehicle_ends_the_episode() -> None:
    env = SharedSpaceEnv(two_lanes(1))
    env.reset(seed=1)
    front = env.world.vehicles[1, 0] + 2.0  # vehicle 1's front, at x = 12.5 - 2 - ...
    x, y = LANES[1].position(front + 0.1)
    env._world = env.world._replace(  # noqa: SLF001 - a walker right ahead of vehicle 1
        positions=np.array([[x, y]]), velocities=np.zeros((1, 2)))
    off = {"emergency_brake": 0}
    _, _, terminated, _, _ = env.step({"vehicle_0": cruise(**off), "vehicle_1": cruise(**off),
                                       "pedestrian_0": walk()})
    each = env.vehicle_metrics
    assert terminated["vehicle_0"] and each is not None
    assert each["vehicle_1"].collided and not each["vehicle_0"].collided
    assert env.episode_metrics is not None and env.episode_metrics.collided


@pytest.mark.parametrize("controller", ["rule-based", "cruise", "explicit-mpc"])
def test_a_mirrored_scene_plays_exactly_as_the_original(controller: str) -> None:
    """A vehicle driving -x sees in its frame what today's vehicle sees: the same episode."""
    base = get_scenario("crossing")
    results = []
    for scenario in (base, mirrored(base)):
        env = SharedSpaceEnv(scenario)
        agents = build_agents(env, controller)
        agents["pedestrian_0"] = GoalWalker(scenario)
        results.append((run_episode(env, agents, seed=4), env.world))
    (original, world), (turned, turned_world) = results
    assert dataclasses.replace(turned, compute_time={}) == dataclasses.replace(
        original, compute_time={})
    np.testing.assert_array_equal(turned_world.vehicles, world.vehicles)
    np.testing.assert_array_equal(turned_world.positions, -world.positions)


def test_build_agents_takes_one_controller_per_vehicle() -> None:
    env = SharedSpaceEnv(two_lanes(1))
    agents = build_agents(env, ["cruise", "rule-based"])
    assert type(agents["vehicle_0"]).__name__ != type(agents["vehicle_1"]).__name__
    with pytest.raises(ValueError, match=r"one vehicle controller per vehicle: 2 vehicles"):
        build_agents(env, ["cruise"])
    result = play_episode(env, agents, seed=0)
    assert set(result.vehicles) == {"vehicle_0", "vehicle_1"}
    assert result.metrics.fallbacks == sum(part.fallbacks for part in result.vehicles.values())


def test_the_image_shows_both_vehicles() -> None:
    env = SharedSpaceEnv(two_lanes(1), render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image is not None
    p = env.render_params

    def colour_at(x: float, y: float) -> tuple[int, ...]:
        row = int((p.y_max - y) * p.pixels_per_metre)
        column = int((x - p.x_min) * p.pixels_per_metre)
        return tuple(image[row, column].tolist())

    assert colour_at(-12.5, -1.5) == p.vehicle
    assert colour_at(12.5, 1.5) == p.vehicle
    assert colour_at(0.0, 1.5) == p.road
