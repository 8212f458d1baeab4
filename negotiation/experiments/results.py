"""What an evaluation returns: one record per run, figures per controller, paired differences.

- ``RunResult``: one controller's metrics on one episode, with the vehicle's act times;
- ``summarise``: one controller's figures over its runs. Mean ``J_overall`` comes with a
  two-sided Student-t interval (``negotiation.experiments.statistics``). Compute time is
  the vehicle controller's ``act`` wall time [s] of every step of every run of that
  controller, pooled: the mean and the 99th percentile (numpy's linear interpolation) are
  over those steps, not over per-run figures; the per-run columns give the same two figures
  over that run's steps;
- ``paired_difference``: the interval of ``J(first) - J(second)`` over shared episodes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from negotiation.experiments.statistics import mean_confidence_interval
from negotiation.metrics import EpisodeMetrics
from negotiation.shield import REASON_NAMES


@dataclass(frozen=True, slots=True)
class Trajectory:
    """States of one run at every step, from time 0 to the end.

    Attributes:
        time: ``(T,)`` simulation time [s].
        vehicle: ``(T, 3)`` vehicle x [m], speed [m/s], acceleration [m/s^2].
        pedestrians: ``(T, N, 4)`` pedestrian x, y [m] and vx, vy [m/s].
        constant_speed: ``(N,)`` mixed model: which pedestrians walked at constant speed
            (the others followed the scenario's pedestrian model); ``None``: not recorded.
        crossing_intent: ``(N,)`` which pedestrians meant to cross; ``None``: not recorded.

    """

    time: NDArray[np.float64]
    vehicle: NDArray[np.float64]
    pedestrians: NDArray[np.float64]
    constant_speed: NDArray[np.bool_] | None = None
    crossing_intent: NDArray[np.bool_] | None = None


@dataclass(frozen=True, slots=True)
class RunResult:
    """One controller's score on one episode."""

    controller: str
    run: int  # [-] index within the base seed
    seed: int  # [-] episode seed: `negotiation run --seed SEED` replays it
    ttc_min: float  # [s]
    total_time: float  # [s]
    max_abs_acceleration: float  # [m/s^2]
    min_clearance: float  # [m]
    collided: bool
    passed: bool
    truncated: bool
    j_overall: float
    fallbacks: int  # [steps] on which the controller fell back to a safe plan
    act_time_mean: float  # [s] vehicle act time, mean over this run's steps
    act_time_p99: float  # [s] vehicle act time, 99th percentile over this run's steps
    step_times: NDArray[np.float64] = field(compare=False, repr=False)  # (steps,) [s]
    trajectory: Trajectory | None = field(default=None, compare=False, repr=False)
    # [s] the untimed warm-up act before the first run of a worker task (0 for the others)
    warmup_time: float = field(default=0.0, compare=False)
    shield_overrides: int = 0  # [steps] on which the env's safety shield overrode the command
    shield_emergencies: int = 0  # [steps] of those with the emergency flag raised
    shield_reasons: Mapping[str, int] = field(default_factory=dict)  # per reason [steps]

    def row(self) -> dict[str, object]:
        """The plain-data fields, one CSV row (step times and trajectory left out)."""
        shield = {f"shield_{reason}": int(self.shield_reasons.get(reason, 0))
                  for reason in REASON_NAMES.values()}
        return {
            "controller": self.controller,
            "run": self.run,
            "seed": self.seed,
            "ttc_min": self.ttc_min,
            "total_time": self.total_time,
            "max_abs_acceleration": self.max_abs_acceleration,
            "min_clearance": self.min_clearance,
            "collided": self.collided,
            "passed": self.passed,
            "truncated": self.truncated,
            "j_overall": self.j_overall,
            "fallbacks": self.fallbacks,
            "act_time_mean": self.act_time_mean,
            "act_time_p99": self.act_time_p99,
            "shield_overrides": self.shield_overrides,
            "shield_emergencies": self.shield_emergencies,
            **shield,
        }

    def outcome(self) -> tuple[object, ...]:
        """The deterministic fields: everything but the wall-clock timings."""
        row = self.row()
        return tuple(value for key, value in row.items() if not key.startswith("act_time"))


def run_record(
    controller: str,
    run: int,
    seed: int,
    metrics: EpisodeMetrics,
    step_times: NDArray[np.float64],
    trajectory: Trajectory | None = None,
    warmup_time: float = 0.0,
) -> RunResult:
    """The record of one run from its episode metrics and the vehicle's act times [s]."""
    return RunResult(
        controller=controller,
        run=run,
        seed=seed,
        ttc_min=metrics.ttc_min,
        total_time=metrics.total_time,
        max_abs_acceleration=metrics.max_abs_acceleration,
        min_clearance=metrics.min_clearance,
        collided=metrics.collided,
        passed=metrics.passed,
        truncated=metrics.truncated,
        j_overall=metrics.j_overall,
        fallbacks=metrics.fallbacks,
        act_time_mean=float(step_times.mean()),
        act_time_p99=float(np.percentile(step_times, 99)),
        step_times=step_times,
        trajectory=trajectory,
        warmup_time=warmup_time,
        shield_overrides=metrics.shield_overrides,
        shield_emergencies=metrics.shield_emergencies,
        shield_reasons=metrics.shield_reasons,
    )


@dataclass(frozen=True, slots=True)
class ControllerSummary:
    """One controller's figures over all runs."""

    controller: str
    runs: int  # [-]
    j_mean: float
    j_ci_low: float  # lower bound of the interval around j_mean (NaN for one run)
    j_ci_high: float
    j_std: float  # sample standard deviation (NaN for one run)
    ttc_min_mean: float  # [s]
    total_time_mean: float  # [s]
    max_abs_acceleration_mean: float  # [m/s^2]
    min_clearance_mean: float  # [m] mean over runs of each run's smallest clearance
    min_clearance: float  # [m] smallest clearance of all runs
    collisions: int  # [runs]
    truncations: int  # [runs]
    passed: int  # [runs]
    fallbacks: int  # [steps] over all runs
    steps: int  # [-] vehicle decisions over all runs
    shield_overrides: int  # [steps] over all runs on which the safety shield overrode
    shield_emergencies: int  # [steps] of those with the emergency flag
    compute_time_mean: float  # [s] vehicle act time, mean over all steps of all runs
    compute_time_p99: float  # [s] vehicle act time, 99th percentile over all steps
    warmup_time_max: float = 0.0  # [s] longest one-off warm-up act (excluded from the above)

    def as_dict(self) -> dict[str, object]:
        """Plain data for JSON; NaN becomes ``None``."""
        return plain_data(self)


def plain_data(record: Any) -> dict[str, object]:
    """The fields of a dataclass instance as plain data for JSON; NaN becomes ``None``."""
    data: dict[str, object] = {}
    for item in fields(record):
        value = getattr(record, item.name)
        data[item.name] = None if isinstance(value, float) and math.isnan(value) else value
    return data


def summarise(
    controller: str, runs: Sequence[RunResult], confidence: float = 0.95
) -> ControllerSummary:
    """Figures of one controller over ``runs`` (see the module docstring)."""
    if not runs:
        raise ValueError(f"no runs of controller {controller!r} to summarise")

    def column(name: str) -> NDArray[np.float64]:
        return np.array([getattr(run, name) for run in runs], dtype=np.float64)

    j = column("j_overall")
    j_mean, low, high = mean_confidence_interval(j, confidence)
    clearance = column("min_clearance")
    step_times = np.concatenate([run.step_times for run in runs])
    return ControllerSummary(
        controller=controller,
        runs=len(runs),
        j_mean=j_mean,
        j_ci_low=low,
        j_ci_high=high,
        j_std=float(j.std(ddof=1)) if j.size > 1 else math.nan,
        ttc_min_mean=float(column("ttc_min").mean()),
        total_time_mean=float(column("total_time").mean()),
        max_abs_acceleration_mean=float(column("max_abs_acceleration").mean()),
        min_clearance_mean=float(clearance.mean()),
        min_clearance=float(clearance.min()),
        collisions=sum(run.collided for run in runs),
        truncations=sum(run.truncated for run in runs),
        passed=sum(run.passed for run in runs),
        fallbacks=sum(run.fallbacks for run in runs),
        steps=int(step_times.size),
        shield_overrides=sum(run.shield_overrides for run in runs),
        shield_emergencies=sum(run.shield_emergencies for run in runs),
        compute_time_mean=float(step_times.mean()) if step_times.size else math.nan,
        compute_time_p99=float(np.percentile(step_times, 99)) if step_times.size else math.nan,
        warmup_time_max=max(run.warmup_time for run in runs),
    )


@dataclass(frozen=True, slots=True)
class PairedDifference:
    """Mean of ``J(first) - J(second)`` over the episodes both played, with its interval."""

    first: str
    second: str
    runs: int  # [-] paired episodes
    mean: float
    ci_low: float  # NaN for one run
    ci_high: float

    @property
    def excludes_zero(self) -> bool:
        """The interval lies entirely above or below zero."""
        return self.ci_low > 0.0 or self.ci_high < 0.0

    def as_dict(self) -> dict[str, object]:
        """Plain data for JSON; NaN becomes ``None``."""
        return plain_data(self) | {"excludes_zero": self.excludes_zero}


def paired_difference(
    first: str, second: str, a: Sequence[RunResult], b: Sequence[RunResult],
    confidence: float = 0.95,
) -> PairedDifference:
    """The paired difference of J between the runs ``a`` of ``first`` and ``b`` of ``second``.

    Runs of the same episode seed are paired: the interval is the Student-t interval of the
    per-episode differences (``mean_confidence_interval``), narrower than comparing the two
    per-controller intervals when the episodes' difficulty is shared.
    """
    j_first = {run.seed: run.j_overall for run in a}
    j_second = {run.seed: run.j_overall for run in b}
    seeds = [seed for seed in j_first if seed in j_second]
    if not seeds:
        raise ValueError(f"controllers {first!r} and {second!r} share no episode")
    differences = np.array([j_first[seed] - j_second[seed] for seed in seeds])
    mean, low, high = mean_confidence_interval(differences, confidence)
    return PairedDifference(first, second, len(seeds), mean, low, high)
