"""Run one episode: agents act, the env steps, act times are measured."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from negotiation.actions import VEHICLE
from negotiation.agents.protocol import Agent, BeliefHolder, Seat
from negotiation.agents.registry import pedestrian_factory, vehicle_factory
from negotiation.env import SharedSpaceEnv
from negotiation.metrics import EpisodeMetrics
from negotiation.scenarios.setup import Setup
from negotiation.seeding import start_episode
from negotiation.timing import fallback_count, timed, unwrapped


def build_agents(
    env: SharedSpaceEnv, vehicle: str, pedestrian: str | None = None,
    setup: Setup | None = None,
) -> dict[str, Agent]:
    """One agent per seat: the vehicle controller ``vehicle`` and the pedestrian policy.

    Args:
        env: the env whose seats to fill (each agent is built for ``env.scenario``).
        vehicle: vehicle controller name (registry, entry point or ``module:attribute``).
        pedestrian: pedestrian policy name; default: the set-up's ``pedestrian_model``.
        setup: the experiment set-up whose pedestrian model and agents' parameters to use;
            default: ``Setup(env.scenario)`` (constant-speed pedestrians, default
            parameters). ``negotiation.scenarios.setup.get_setup(name)`` gives a named one.
    """
    setup = setup or Setup(env.scenario)
    pedestrian = pedestrian or setup.pedestrian_model
    scenario = env.scenario
    agents: dict[str, Agent] = {
        VEHICLE: vehicle_factory(vehicle)(Seat(VEHICLE, scenario, setup.config_for(vehicle)))
    }
    policy = pedestrian_factory(pedestrian)
    for name in env.pedestrian_agents:
        agents[name] = policy(Seat(name, scenario, setup.config_for(pedestrian)))
    return agents


def run_episode(
    env: SharedSpaceEnv, agents: Mapping[str, Agent], seed: int | None
) -> EpisodeMetrics:
    """Play one episode and return its metrics, with each agent's act time.

    Args:
        env: the env; its recorder, if any, records the episode.
        agents: one agent for every seat in ``env.possible_agents``.
        seed: the episode seed of the env and every agent (``negotiation.seeding``;
            ``None``: fresh entropy).

    Every seat plays through a ``TimedAgent`` (``negotiation.timing``; an agent given as
    one is used as it is, so its caller reads the act times after the episode). A vehicle
    controller that declares ``Diagnostics`` has its fallback count copied into the
    metrics; one that keeps a belief over the pedestrians' behaviour (``BeliefHolder``) has
    it recorded every step, when the env records.

    """
    missing = [name for name in env.possible_agents if name not in agents]
    if missing:
        raise ValueError(f"no agent for the seats {missing}")
    seats = {name: timed(agents[name]) for name in env.possible_agents}
    observations = start_episode(env, seats, seed)
    vehicle = unwrapped(seats[VEHICLE])
    believer = vehicle if isinstance(vehicle, BeliefHolder) else None
    while env.agents:
        actions = {name: seats[name].act(observations[name]) for name in env.agents}
        if believer is not None and env.recorder is not None:
            env.recorder.log_belief(env.world.time, *believer.belief)
        observations, *_ = env.step(actions)
    metrics = env.episode_metrics
    assert metrics is not None  # the loop ends only when the episode has ended
    compute = {
        name: (float(np.mean(seat.act_times)), float(np.percentile(seat.act_times, 99)))
        for name, seat in seats.items()
        if seat.act_times
    }
    fallbacks = fallback_count(vehicle)
    return dataclasses.replace(metrics, compute_time=compute, fallbacks=fallbacks)
