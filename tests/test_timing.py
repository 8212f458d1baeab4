from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.mpc.controller import MpcVehicle
from negotiation.agents.protocol import Action, Diagnostics
from negotiation.agents.rule_based import RuleBasedVehicle
from negotiation.agents.simple import CruiseParams, CruiseVehicle
from negotiation.env import SharedSpaceEnv
from negotiation.rollout import build_agents, run_episode
from negotiation.scenarios import get_scenario
from negotiation.timing import TimedAgent, fallback_count, timed, unwrapped


class Counting:
    """A vehicle that declares diagnostics: one fallback per act."""

    def __init__(self, inner: CruiseVehicle) -> None:
        self.inner = inner
        self.fallbacks = 0
        self.solve_times: list[float] = []

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)
        self.fallbacks = 0

    def act(self, observation: Mapping[str, Any]) -> Action:
        self.fallbacks += 1
        return self.inner.act(observation)


def test_the_mpcs_declare_diagnostics_and_the_rule_based_vehicle_does_not() -> None:
    scenario = get_scenario("crossing")
    assert isinstance(MpcVehicle(scenario, "explicit"), Diagnostics)
    assert not isinstance(RuleBasedVehicle(scenario), Diagnostics)
    assert fallback_count(RuleBasedVehicle(scenario)) == 0


def test_timed_agent_times_every_act_and_forgets_on_reset() -> None:
    env = SharedSpaceEnv("crossing")
    vehicle = TimedAgent(CruiseVehicle(env.scenario, CruiseParams()), keep_observations=True)
    observations, _ = env.reset(seed=0)
    vehicle.reset(0)
    vehicle.act(observations[VEHICLE])
    vehicle.act(observations[VEHICLE])
    assert len(vehicle.act_times) == 2 and all(t >= 0.0 for t in vehicle.act_times)
    kept = vehicle.observations[0]
    assert kept.keys() == observations[VEHICLE].keys()
    np.testing.assert_array_equal(kept["pedestrians"], observations[VEHICLE]["pedestrians"])
    assert kept["pedestrians"] is not observations[VEHICLE]["pedestrians"]  # a copy
    vehicle.reset(1)
    assert vehicle.act_times == [] and vehicle.observations == []


def test_a_timed_agent_is_wrapped_once() -> None:
    vehicle = TimedAgent(CruiseVehicle(get_scenario("crossing"), CruiseParams()))
    assert timed(vehicle) is vehicle and unwrapped(vehicle) is vehicle.agent
    with pytest.raises(ValueError, match="the agent is already a TimedAgent; wrap the agent "
                                         "itself once"):
        TimedAgent(vehicle)


def test_run_episode_times_through_the_given_wrapper_and_reads_declared_fallbacks() -> None:
    env = SharedSpaceEnv("crossing")
    agents = build_agents(env, "cruise")
    vehicle = TimedAgent(Counting(CruiseVehicle(env.scenario, CruiseParams())))
    agents[VEHICLE] = vehicle
    metrics = run_episode(env, agents, seed=2)
    steps = len(vehicle.act_times)
    assert steps == env.world.step and metrics.fallbacks == steps
    times = np.array(vehicle.act_times)
    assert metrics.compute_time[VEHICLE] == (float(times.mean()), float(np.percentile(times, 99)))
