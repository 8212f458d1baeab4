"""Benchmarks that print figures: the env's step time."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from negotiation.actions import VEHICLE
from negotiation.agents.protocol import pedestrian_action, vehicle_action
from negotiation.env import SharedSpaceEnv
from negotiation.scenarios import get_scenario


@dataclass(frozen=True, slots=True)
class StepTiming:
    """Step time of the env without recording."""

    n_pedestrians: int
    steps: int
    median_us: float
    mean_us: float
    p99_us: float


def bench_env(n_pedestrians: int, steps: int = 20_000, seed: int = 0) -> StepTiming:
    """Time ``env.step`` with fixed, valid actions (agents' decisions excluded)."""
    scenario = get_scenario("crossing")
    env = SharedSpaceEnv(scenario, n_pedestrians=n_pedestrians)
    horizon = env.scenario.plan_horizon
    plan = np.zeros((horizon, 2))
    actions = {VEHICLE: vehicle_action(1.0, plan=plan, horizon=horizon)}
    for name in env.pedestrian_agents:
        actions[name] = pedestrian_action([0.0, 1.2], intention=0.8, plan=plan, horizon=horizon)
    durations = np.empty(steps)
    clock = time.perf_counter
    env.reset(seed=seed)
    for i in range(steps):
        if not env.agents:
            env.reset()
        live = {name: actions[name] for name in env.agents}
        start = clock()
        env.step(live)
        durations[i] = clock() - start
    micro = durations * 1e6
    return StepTiming(
        n_pedestrians=n_pedestrians,
        steps=steps,
        median_us=float(np.median(micro)),
        mean_us=float(micro.mean()),
        p99_us=float(np.percentile(micro, 99)),
    )
