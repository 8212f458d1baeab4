"""Run one episode: agents act, the env steps, act times are measured."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from negotiation.actions import pedestrian_name
from negotiation.agents.protocol import Agent, BeliefHolder, Seat
from negotiation.agents.registry import pedestrian_factory, vehicle_factory
from negotiation.env import SharedSpaceEnv
from negotiation.metrics import EpisodeMetrics
from negotiation.scenarios.setup import Setup, setup_for
from negotiation.seeding import start_episode
from negotiation.timing import fallback_count, timed, unwrapped


class EpisodeResult(NamedTuple):
    """What one episode scored: all of it, and each vehicle's part."""

    metrics: EpisodeMetrics  # the episode's (every vehicle's together when there are several)
    vehicles: dict[str, EpisodeMetrics]  # by vehicle agent name, each with its fallbacks


def build_agents(
    env: SharedSpaceEnv, vehicle: str | Sequence[str], pedestrian: str | None = None,
    setup: Setup | None = None,
) -> dict[str, Agent]:
    """One agent per seat: the vehicle controllers ``vehicle`` and the pedestrian policy.

    Args:
        env: the env whose seats to fill (each agent is built for ``env.scenario``).
        vehicle: vehicle controller name (registry, entry point or ``module:attribute``)
            for every vehicle, or one name per vehicle in ``env.vehicle_agents`` order.
        pedestrian: pedestrian policy name; default: the set-up's ``pedestrian_model``.
        setup: the experiment set-up whose pedestrian model and agents' parameters to use;
            default: the set-up registered under the scenario's name (``setup_for``: the
            same as ``--scenario NAME``), ``Setup(env.scenario)`` for an unregistered one.
    """
    setup = setup or setup_for(env.scenario)
    pedestrian = pedestrian or setup.pedestrian_model
    scenario = env.scenario
    seats = env.vehicle_agents
    names = [vehicle] * len(seats) if isinstance(vehicle, str) else list(vehicle)
    if len(names) != len(seats):
        raise ValueError(
            f"one vehicle controller per vehicle: {len(seats)} vehicles {seats}, "
            f"got {len(names)} controllers {names}"
        )
    agents: dict[str, Agent] = {
        seat: vehicle_factory(name)(Seat(seat, scenario, setup.config_for(name)))
        for seat, name in zip(seats, names, strict=True)
    }
    policy = pedestrian_factory(pedestrian)
    for name in env.pedestrian_agents:
        agents[name] = policy(Seat(name, scenario, setup.config_for(pedestrian)))
    return agents


def run_episode(
    env: SharedSpaceEnv, agents: Mapping[str, Agent], seed: int | None
) -> EpisodeMetrics:
    """Play one episode and return its metrics (``play_episode``'s ``metrics``)."""
    return play_episode(env, agents, seed).metrics


def record_beliefs(env: SharedSpaceEnv, believers: Mapping[str, BeliefHolder]) -> None:
    """Log the vehicles' beliefs of this step; with several vehicles, rows per vehicle."""
    assert env.recorder is not None
    time = env.world.time
    if len(env.vehicle_agents) == 1:
        (believer,) = believers.values()
        env.recorder.log_belief(time, *believer.belief)
        return
    hypotheses: tuple[str, ...] = ()
    rows: list[str] = []
    blocks = []
    for name, believer in believers.items():
        hypotheses, probabilities = believer.belief
        rows += [f"{name}: {pedestrian_name(k)}" for k in range(probabilities.shape[0])]
        blocks.append(probabilities)
    env.recorder.log_belief(time, hypotheses, np.concatenate(blocks), rows)


def play_episode(
    env: SharedSpaceEnv, agents: Mapping[str, Agent], seed: int | None
) -> EpisodeResult:
    """Play one episode and return its metrics and each vehicle's, with every act time.

    Args:
        env: the env; its recorder, if any, records the episode.
        agents: one agent for every seat in ``env.possible_agents``.
        seed: the episode seed of the env and every agent (``negotiation.seeding``;
            ``None``: fresh entropy).

    Every seat plays through a ``TimedAgent`` (``negotiation.timing``; an agent given as
    one is used as it is, so its caller reads the act times after the episode). A vehicle
    controller that declares ``Diagnostics`` has its fallback count copied into its
    vehicle's metrics (and summed into the episode's); one that keeps a belief over the
    pedestrians' behaviour (``BeliefHolder``) has it recorded every step, when the env
    records (every vehicle's, with several).

    """
    missing = [name for name in env.possible_agents if name not in agents]
    if missing:
        raise ValueError(f"no agent for the seats {missing}")
    seats = {name: timed(agents[name]) for name in env.possible_agents}
    observations = start_episode(env, seats, seed)
    believers = {
        name: vehicle for name in env.vehicle_agents
        if isinstance(vehicle := unwrapped(seats[name]), BeliefHolder)
    }
    while env.agents:
        actions = {name: seats[name].act(observations[name]) for name in env.agents}
        if believers and env.recorder is not None:
            record_beliefs(env, believers)
        observations, *_ = env.step(actions)
    metrics = env.episode_metrics
    each = env.vehicle_metrics
    assert metrics is not None and each is not None  # the loop ends when the episode has
    compute = {
        name: (float(np.mean(seat.act_times)), float(np.percentile(seat.act_times, 99)))
        for name, seat in seats.items()
        if seat.act_times
    }
    fallbacks = {name: fallback_count(unwrapped(seats[name])) for name in each}
    vehicles = {
        name: dataclasses.replace(part, compute_time=compute, fallbacks=fallbacks[name])
        for name, part in each.items()
    }
    return EpisodeResult(
        dataclasses.replace(metrics, compute_time=compute, fallbacks=sum(fallbacks.values())),
        vehicles,
    )
