"""Evaluations of scenes with several vehicles: each vehicle's own runs and figures.

A run of a scene with ``M > 1`` vehicles, all driven by one controller, gives one
``RunResult`` for the episode, under the controller's name (``env.episode_metrics``: TTC
and clearance over every pair, collided if any vehicle collided, passed if all passed, J
from those; act times of every vehicle pooled), and one per vehicle, under
``vehicle_label(controller, vehicle)`` (that vehicle's ``EpisodeMetrics`` and act times).
The episodes' rows are what a one-vehicle evaluation has; the vehicles' rows go to
``EvaluationResult.vehicle_runs`` and ``vehicle_summaries``, and reports show them as a
table of their own. With one vehicle nothing here is used.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from negotiation.agents.protocol import Agent
from negotiation.env import SharedSpaceEnv
from negotiation.experiments.results import ControllerSummary, RunResult, run_record, summarise
from negotiation.rollout import play_episode
from negotiation.timing import TimedAgent

if TYPE_CHECKING:
    from negotiation.experiments.evaluation import EvaluationResult


def vehicle_label(controller: str, vehicle: str) -> str:
    """The name of one vehicle's rows: ``explicit-mpc [vehicle_0]``."""
    return f"{controller} [{vehicle}]"


def play_fleet_runs(
    env: SharedSpaceEnv,
    agents: Mapping[str, Agent],
    controller: str,
    runs: Sequence[tuple[int, int]],
    warmup: float,
) -> list[RunResult]:
    """Play ``runs`` (run index, episode seed) of a scene with several vehicles, in order.

    Returns per run the episode's record, then each vehicle's (``vehicle_label``); the
    first run's records carry the warm-up time [s]. No trajectories are kept.
    """
    timed = {name: TimedAgent(agents[name]) for name in env.vehicle_agents}
    seats = {**agents, **timed}
    results = []
    for run, seed in runs:
        played = play_episode(env, seats, seed)
        warmup_time = warmup if run == runs[0][0] else 0.0
        steps = {name: np.array(timed[name].act_times, dtype=np.float64) for name in timed}
        results.append(run_record(controller, run, seed, played.metrics,
                                  np.concatenate(list(steps.values())), warmup_time=warmup_time))
        results.extend(
            run_record(vehicle_label(controller, name), run, seed, played.vehicles[name],
                       steps[name], warmup_time=warmup_time)
            for name in env.vehicle_agents
        )
    return results


def split_vehicle_runs(
    played: list[RunResult], controllers: Sequence[str]
) -> tuple[list[RunResult], tuple[RunResult, ...]]:
    """The episodes' records (of ``controllers``) and the vehicles' records, sorted by label."""
    names = set(controllers)
    episodes = [run for run in played if run.controller in names]
    vehicles = sorted((run for run in played if run.controller not in names),
                      key=lambda run: (run.controller, run.run))
    return episodes, tuple(vehicles)


def vehicle_summaries(
    vehicle_runs: Sequence[RunResult], confidence: float
) -> tuple[ControllerSummary, ...]:
    """One summary per vehicle label, in label order."""
    labels = sorted({run.controller for run in vehicle_runs})
    return tuple(
        summarise(label, [run for run in vehicle_runs if run.controller == label], confidence)
        for label in labels
    )


def per_vehicle(result: EvaluationResult) -> EvaluationResult | None:
    """The evaluation with the vehicles' rows as its controllers, for the tables.

    ``None`` with one vehicle.
    """
    if not result.vehicle_summaries:
        return None
    return dataclasses.replace(
        result,
        controllers=tuple(summary.controller for summary in result.vehicle_summaries),
        runs=result.vehicle_runs,
        summaries=result.vehicle_summaries,
    )
