import dataclasses

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.mpc.config import MpcConfig
from negotiation.agents.mpc.controller import MpcControllerParams, MpcVehicle
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.protocol import Seat
from negotiation.agents.registry import pedestrian_factory, vehicle_factory
from negotiation.agents.sfm_pedestrian import SocialForcePedestrian
from negotiation.agents.simple import ConstantSpeedPedestrian
from negotiation.env import SharedSpaceEnv
from negotiation.metrics import EpisodeMetrics
from negotiation.rollout import run_episode
from negotiation.scenarios import Scenario, get_scenario
from negotiation.scenarios.setup import get_setup


def scenario_with(name: str = "paper-sfm", time_limit: float = 20.0, **initial: object) -> Scenario:
    base = get_scenario(name)
    return dataclasses.replace(
        base, time_limit=time_limit, initial=dataclasses.replace(base.initial, **initial)
    )


class Trace:
    """Wraps a vehicle agent and keeps what it commanded."""

    def __init__(self, agent: MpcVehicle) -> None:
        self.agent = agent
        self.actions: list[dict] = []
        self.speeds: list[float] = []

    @property
    def fallbacks(self) -> int:
        return self.agent.fallbacks

    @property
    def solve_times(self) -> list[float]:
        return self.agent.solve_times

    def reset(self, seed: int | None = None) -> None:
        self.agent.reset(seed)

    def act(self, observation: dict) -> dict:
        action = self.agent.act(observation)
        self.actions.append(action)
        self.speeds.append(float(observation["vehicle"][1]))
        return action


def play(scenario: Scenario, vehicle: MpcVehicle, pedestrian: str = "social-force",
         seed: int = 0) -> tuple[EpisodeMetrics, Trace]:
    env = SharedSpaceEnv(scenario)
    trace = Trace(vehicle)
    agents = {VEHICLE: trace,
              "pedestrian_0": pedestrian_factory(pedestrian)(Seat("pedestrian_0", env.scenario))}
    return run_episode(env, agents, seed=seed), trace


@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_commands_and_plans_respect_the_bounds(kind: str) -> None:
    scenario = get_scenario("paper-sfm")
    for seed in range(3):
        _, trace = play(scenario, MpcVehicle(scenario, kind), seed=seed)
        v = scenario.vehicle
        for action in trace.actions:
            assert v.min_acceleration - 1e-9 <= action["acceleration"][0] <= (
                v.max_acceleration + 1e-9
            )
            rows = action["plan"][: action["plan_length"]]
            assert (rows[:, 1] >= v.min_speed - 1e-6).all()
            assert (rows[:, 1] <= v.max_speed + 1e-6).all()


@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_stops_for_a_pedestrian_who_crosses_early(kind: str) -> None:
    # a fast constant-speed walker starting 2 m from the path: the vehicle must give way
    scenario = scenario_with(
        "crossing", pedestrian_distance_mean=2.0, pedestrian_distance_std=0.0,
        pedestrian_x_std=0.0, pedestrian_speed_mean=1.6, pedestrian_speed_std=0.0,
        vehicle_speed_std=0.0, intent_probability=1.0,
    )
    metrics, trace = play(scenario, MpcVehicle(scenario, kind), pedestrian="constant-speed")
    assert not metrics.collided and metrics.passed
    assert min(trace.speeds) < 3.0  # it braked hard for the pedestrian
    assert any(action["decision"] == 1 for action in trace.actions)  # signalled YIELD


def kerb_waiter(intention: float) -> Scenario:
    """An SFM pedestrian without crossing intent, waiting at the kerb in the near zone."""
    return scenario_with(
        "paper-sfm", time_limit=15.0, intent_probability=0.0,
        intention_without_intent=(intention, intention), pedestrian_x_std=0.0,
        pedestrian_distance_std=0.0, vehicle_speed_std=0.0,
    )


def test_intention_lowering_prevents_the_deadlock() -> None:
    scenario = kerb_waiter(intention=0.2)
    metrics, _ = play(scenario, MpcVehicle(scenario, "explicit"))
    assert metrics.passed and not metrics.collided
    assert metrics.total_time < 8.0  # passes within a bounded time


def test_without_intention_lowering_the_vehicle_deadlocks() -> None:
    scenario = kerb_waiter(intention=0.2)
    vehicle = MpcVehicle(
        scenario, "explicit", controller=MpcControllerParams(intention_lowering=False)
    )
    metrics, trace = play(scenario, vehicle)
    assert metrics.truncated and not metrics.passed  # waits until the time limit
    assert trace.speeds[-1] < 0.5


@pytest.mark.parametrize("fault", ["status", "nan"])
def test_fallback_engages_on_solver_failure_and_the_vehicle_stays_clear(fault: str) -> None:
    scenario = scenario_with(
        "crossing", time_limit=8.0, intent_probability=1.0, pedestrian_x_std=0.0,
        pedestrian_distance_std=0.0, vehicle_speed_std=0.0,
    )
    vehicle = MpcVehicle(scenario, "explicit", fault_injection=fault)
    metrics, trace = play(scenario, vehicle, pedestrian="constant-speed")
    assert not metrics.collided
    assert metrics.fallbacks == len(trace.actions)  # every step fell back
    assert all(np.isfinite(action["plan"]).all() for action in trace.actions)
    assert vehicle.last_solution is not None and not vehicle.last_solution.success


def test_a_plan_with_nan_is_rejected() -> None:
    scenario = get_scenario("crossing")
    vehicle = MpcVehicle(scenario, "explicit", fault_injection="nan")
    env = SharedSpaceEnv(scenario)
    observations, _ = env.reset(seed=0)
    action = vehicle.act(observations[VEHICLE])
    assert vehicle.fallbacks == 1
    assert action["acceleration"][0] == scenario.vehicle.min_acceleration  # braking
    assert np.isfinite(action["plan"]).all()


@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_no_collision_over_100_seeds_of_paper_sfm_with_untuned_weights(kind: str) -> None:
    scenario = get_scenario("paper-sfm")
    env = SharedSpaceEnv(scenario)
    vehicle = MpcVehicle(env.scenario, kind)  # default MpcParams: the untuned weights
    assert vehicle.params.w_dist == MpcParams().w_dist
    pedestrian = SocialForcePedestrian("pedestrian_0", env.scenario)
    results = [run_episode(env, {VEHICLE: vehicle, "pedestrian_0": pedestrian}, seed)
               for seed in range(100)]
    assert sum(r.collided for r in results) == 0
    assert sum(r.truncated for r in results) == 0


@pytest.mark.parametrize("name", ["explicit-mpc", "implicit-mpc"])
def test_shipped_controllers_read_the_scenarios_tuned_weights(name: str) -> None:
    setup = get_setup("paper-mixed")
    vehicle = vehicle_factory(name)(Seat(VEHICLE, setup.scenario, setup.config_for(name)))
    assert isinstance(vehicle, MpcVehicle) and vehicle.problem.mixed
    assert vehicle.params.w_dist == setup.config_as(name, MpcConfig).params.w_dist
    assert vehicle.controller.lowering_max_speed == 0.3


def test_mixed_variant_keeps_clear_of_a_constant_speed_walker() -> None:
    scenario = get_scenario("paper-mixed")
    vehicle = MpcVehicle(scenario, "explicit", mixed=True)
    env = SharedSpaceEnv(scenario)
    walker = ConstantSpeedPedestrian(env.scenario)
    for seed in range(10):
        metrics = run_episode(env, {VEHICLE: vehicle, "pedestrian_0": walker}, seed)
        assert not metrics.collided


def test_overrides_must_name_mpc_parameters() -> None:
    with pytest.raises(ValueError, match=r"unknown MPC parameters \['w9'\]"):
        get_setup("paper-sfm").with_values("explicit-mpc", {"w9": 1.0})


def test_unknown_kind_is_rejected() -> None:
    with pytest.raises(ValueError, match="MPC kind must be one of"):
        MpcVehicle(get_scenario("paper-sfm"), "psychic")
