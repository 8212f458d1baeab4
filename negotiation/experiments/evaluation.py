"""Monte-Carlo evaluation: one scenario x vehicle controllers x runs, over worker processes.

Seeds (paired comparison): run ``i`` of base seed ``s`` is always the episode seeded with
``episode_seed(s, i)`` (``negotiation.seeding``), and every controller plays the same episode
seeds. ``negotiation run --seed SEED`` replays any row of the runs table.

Work: the runs are cut into chunks of ``chunk_size`` consecutive runs of one controller; a
chunk builds its env and agents inside the worker from names, seeds and the scenario
dataclass (CasADi functions are never pickled) and plays its runs in order. The chunk layout
depends only on the run count, never on ``jobs``, so ``jobs=1`` and ``jobs=2`` give the same
episodes even for a controller that carried state from one run to the next. Workers start
from a ``forkserver`` that has imported this module once: each worker forks from a clean,
single-threaded process (no CasADi or solver threads of the parent are inherited) without
paying the imports again (measured on 2 cores: pool start 0.47 s, ``spawn`` 0.68 s).

Statistics:

- mean ``J_overall`` with a two-sided Student-t interval ``mean ± t(1 - α/2, n - 1) s / √n``
  (``s`` the sample standard deviation); J is skewed by the collision penalty, so the
  interval leans on the central limit theorem (n = 100 in the paper's setting);
- compute time: the vehicle controller's ``act`` wall time [s] of every step of every run of
  that controller, pooled; the mean and the 99th percentile (numpy's linear interpolation)
  are over those steps, not over per-run figures. The per-run columns give the same two
  figures over that run's steps.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from negotiation.actions import VEHICLE
from negotiation.agents.protocol import Action, Agent
from negotiation.agents.registry import pedestrian_factory, vehicle_factory
from negotiation.env import SharedSpaceEnv
from negotiation.experiments.executors import process_pool
from negotiation.rollout import build_agents, run_episode
from negotiation.scenarios.base import Scenario
from negotiation.seeding import episode_seed, start_episode
from negotiation.shield import REASON_NAMES


@dataclass(frozen=True, slots=True)
class EvaluationConfig:
    """How many runs, which seeds, how many processes."""

    runs: int = 100  # [-] episodes per controller, the paper's 100
    seed: int = 0  # [-] base seed; run i plays episode_seed(seed, i)
    jobs: int | None = None  # [-] worker processes; None: os.cpu_count(); 1: in this process
    chunk_size: int = 10  # [runs] per worker task; fixed so results do not depend on jobs
    trajectory_runs: int = 3  # [-] first runs whose trajectories are kept for the plots
    confidence: float = 0.95  # [-] level of the interval around mean J
    progress: bool = True  # tqdm bar on stderr (shown only when stderr is a terminal)

    def __post_init__(self) -> None:
        if not isinstance(self.runs, int) or self.runs < 1:
            raise ValueError(f"runs must be an integer >= 1, got {self.runs!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.jobs is not None and (not isinstance(self.jobs, int) or self.jobs < 1):
            raise ValueError(f"jobs must be an integer >= 1, got {self.jobs!r}")
        if not isinstance(self.chunk_size, int) or self.chunk_size < 1:
            raise ValueError(f"chunk_size must be an integer >= 1, got {self.chunk_size!r}")
        if not isinstance(self.trajectory_runs, int) or self.trajectory_runs < 0:
            raise ValueError(
                f"trajectory_runs must be an integer >= 0, got {self.trajectory_runs!r}"
            )
        if not 0.0 < self.confidence < 1.0:
            raise ValueError(f"confidence must lie in (0, 1), got {self.confidence!r}")

    @property
    def workers(self) -> int:
        """Worker processes to use (``jobs``, or the CPU count)."""
        return self.jobs if self.jobs is not None else (os.cpu_count() or 1)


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


@dataclass(frozen=True, slots=True)
class EvaluationResult:
    """Every run and the per-controller summaries of one evaluation."""

    scenario: Scenario
    controllers: tuple[str, ...]
    config: EvaluationConfig
    runs: tuple[RunResult, ...]  # ordered by controller (as given), then run index
    summaries: tuple[ControllerSummary, ...]  # in the order of ``controllers``
    wall_time: float  # [s] of the whole evaluation

    def summary(self, controller: str) -> ControllerSummary:
        """The summary of ``controller``."""
        for summary in self.summaries:
            if summary.controller == controller:
                return summary
        raise ValueError(f"controller {controller!r} was not evaluated; evaluated: "
                         f"{', '.join(self.controllers)}")

    def runs_of(self, controller: str) -> list[RunResult]:
        """The runs of ``controller`` by run index."""
        return [run for run in self.runs if run.controller == controller]


# -- statistics ------------------------------------------------------------------------------

_TINY = 1e-300


def _beta_continued_fraction(a: float, b: float, x: float) -> float:
    # Modified Lentz evaluation of the continued fraction of the incomplete beta function.
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > _TINY else _TINY)
    fraction = d
    for m in range(1, 10_000):
        for numerator in (
            m * (b - m) * x / ((a + 2 * m - 1.0) * (a + 2 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1.0)),
        ):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > _TINY else _TINY)
            c = 1.0 + numerator / c
            c = c if abs(c) > _TINY else _TINY
            fraction *= c * d
        if abs(c * d - 1.0) < 1e-15:
            break
    return fraction


def regularized_incomplete_beta(a: float, b: float, x: float) -> float:
    """``I_x(a, b)`` for ``a, b > 0`` and ``0 <= x <= 1``."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = (
        math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
        + a * math.log(x) + b * math.log1p(-x)
    )
    front = math.exp(log_front)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _beta_continued_fraction(a, b, x) / a
    return 1.0 - front * _beta_continued_fraction(b, a, 1.0 - x) / b


def student_t_cdf(t: float, df: float) -> float:
    """Cumulative distribution of Student's t with ``df`` degrees of freedom."""
    tail = 0.5 * regularized_incomplete_beta(0.5 * df, 0.5, df / (df + t * t))
    return 1.0 - tail if t >= 0.0 else tail


def student_t_quantile(probability: float, df: float) -> float:
    """The ``probability`` quantile of Student's t (bisection to machine precision)."""
    if not 0.0 < probability < 1.0:
        raise ValueError(f"probability must lie in (0, 1), got {probability!r}")
    if df <= 0.0:
        raise ValueError(f"df must be > 0, got {df!r}")
    if probability < 0.5:
        return -student_t_quantile(1.0 - probability, df)
    low, high = 0.0, 1.0
    while student_t_cdf(high, df) < probability:
        low, high = high, 2.0 * high
    for _ in range(200):
        middle = 0.5 * (low + high)
        if student_t_cdf(middle, df) < probability:
            low = middle
        else:
            high = middle
        if high - low <= 1e-14 * high:
            break
    return 0.5 * (low + high)


def mean_confidence_interval(
    values: Sequence[float] | NDArray[np.float64], confidence: float = 0.95
) -> tuple[float, float, float]:
    """Mean and two-sided Student-t interval ``mean ± t(1 - α/2, n - 1) s / √n``.

    Returns:
        ``(mean, low, high)``; the bounds are NaN for fewer than two values.

    """
    data = np.asarray(values, dtype=np.float64)
    if data.size == 0:
        raise ValueError("a confidence interval needs at least one value")
    mean = float(data.mean())
    if data.size < 2:
        return mean, math.nan, math.nan
    quantile = student_t_quantile(0.5 + 0.5 * confidence, data.size - 1)
    half_width = quantile * float(data.std(ddof=1)) / math.sqrt(data.size)
    return mean, mean - half_width, mean + half_width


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


def paired_differences(result: EvaluationResult) -> tuple[PairedDifference, ...]:
    """For each pair of controllers (in the given order), the paired difference of J.

    Every controller plays the same episode seeds, so run ``i`` of one and run ``i`` of the
    other are the same episode: the interval is the Student-t interval of the per-episode
    differences (``mean_confidence_interval``), narrower than comparing the two
    per-controller intervals when the episodes' difficulty is shared.
    """
    pairs = []
    for position, first in enumerate(result.controllers):
        for second in result.controllers[position + 1 :]:
            a = {run.seed: run.j_overall for run in result.runs_of(first)}
            b = {run.seed: run.j_overall for run in result.runs_of(second)}
            seeds = [seed for seed in a if seed in b]
            if not seeds:
                raise ValueError(f"controllers {first!r} and {second!r} share no episode")
            differences = np.array([a[seed] - b[seed] for seed in seeds])
            mean, low, high = mean_confidence_interval(differences, result.config.confidence)
            pairs.append(PairedDifference(first, second, len(seeds), mean, low, high))
    return tuple(pairs)


# -- workers ---------------------------------------------------------------------------------


class TimedVehicle:
    """Wraps a vehicle controller: times each ``act`` and, if asked, keeps the states seen."""

    def __init__(self, controller: Agent) -> None:
        self.controller = controller
        self.keep_trajectory = False
        self.step_times: list[float] = []
        self.observed: list[tuple[float, NDArray[np.float64], NDArray[np.float64]]] = []

    @property
    def fallbacks(self) -> int:
        """The wrapped controller's fallback count (read by ``run_episode``)."""
        return int(getattr(self.controller, "fallbacks", 0))

    def reset(self, seed: int | None = None) -> None:
        """Reset the controller and forget the last run's timings and states."""
        self.controller.reset(seed)
        self.step_times = []
        self.observed = []

    def act(self, observation: Mapping[str, Any]) -> Action:
        """The controller's action; its wall time goes into ``step_times``."""
        start = time.perf_counter()
        action = self.controller.act(observation)
        self.step_times.append(time.perf_counter() - start)
        if self.keep_trajectory:
            self.observed.append((
                float(observation["time"][0]),
                np.array(observation["vehicle"], dtype=np.float64),
                np.array(observation["pedestrians"], dtype=np.float64),
            ))
        return action


@dataclass(frozen=True, slots=True)
class _Chunk:
    """What a worker needs to play consecutive runs of one controller: data, no solvers."""

    scenario: Scenario
    controller: str
    runs: tuple[tuple[int, int], ...]  # (run index, episode seed)
    trajectory_runs: int


def _trajectory(vehicle: TimedVehicle, env: SharedSpaceEnv) -> Trajectory:
    world = env.world
    times = [sample[0] for sample in vehicle.observed] + [world.time]
    states = [sample[1] for sample in vehicle.observed]
    states.append(np.array([world.vehicle.x, world.vehicle.speed, world.vehicle.acceleration]))
    pedestrians = [sample[2] for sample in vehicle.observed]
    pedestrians.append(np.concatenate((world.positions, world.velocities), axis=1))
    initial = env.initial_state
    return Trajectory(
        time=np.array(times), vehicle=np.stack(states), pedestrians=np.stack(pedestrians),
        constant_speed=initial.constant_speed.copy(),
        crossing_intent=initial.crossing_intent.copy(),
    )


def warm_up(env: SharedSpaceEnv, agents: Mapping[str, Agent], seed: int) -> float:
    """One untimed first step of every agent; returns the vehicle's act time [s].

    The first ``act`` of a fresh controller pays one-off costs — loading or compiling the
    numba kernels (the implicit MPC's pedestrian prediction, seconds when the cache is
    cold), CasADi's first solve — that say nothing about the per-step compute time, so it
    is played once here, before the timed runs, whose ``run_episode`` resets env and agents.
    """
    observations = start_episode(env, agents, seed)
    elapsed = 0.0
    for name in env.agents:
        start = time.perf_counter()
        agents[name].act(observations[name])
        if name == VEHICLE:
            elapsed = time.perf_counter() - start
    return elapsed


def _play_chunk(chunk: _Chunk) -> list[RunResult]:
    """Build the env and agents here, in the worker, and play the chunk's runs in order."""
    env = SharedSpaceEnv(chunk.scenario)
    agents = build_agents(env, chunk.controller)
    warmup = warm_up(env, agents, chunk.runs[0][1])
    vehicle = TimedVehicle(agents[VEHICLE])
    agents[VEHICLE] = vehicle
    results = []
    for run, seed in chunk.runs:
        vehicle.keep_trajectory = run < chunk.trajectory_runs
        metrics = run_episode(env, agents, seed=seed)
        step_times = np.array(vehicle.step_times, dtype=np.float64)
        results.append(
            RunResult(
                controller=chunk.controller,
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
                trajectory=_trajectory(vehicle, env) if vehicle.keep_trajectory else None,
                warmup_time=warmup if run == chunk.runs[0][0] else 0.0,
                shield_overrides=metrics.shield_overrides,
                shield_emergencies=metrics.shield_emergencies,
                shield_reasons=metrics.shield_reasons,
            )
        )
    return results


@contextmanager
def worker_pool(jobs: int) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``jobs`` worker processes started from a forkserver; reuse it across calls."""
    with process_pool(jobs, preload=[__name__]) as pool:
        yield pool


def check_controllers(controllers: Sequence[str]) -> tuple[str, ...]:
    """The controller names, each resolved once so that a typo fails before any work.

    Raises:
        TypeError: ``controllers`` is one string (``"rule-based"``) or not a sequence of
            strings.
        ValueError: no, duplicate or unknown names.

    """
    if isinstance(controllers, str):
        raise TypeError(f"controllers must be a list of names, e.g. [{controllers!r}], not the "
                        f"string {controllers!r}")
    try:
        names = tuple(controllers)
    except TypeError:
        raise TypeError(f"controllers must be a list of names, got {controllers!r}") from None
    wrong = [name for name in names if not isinstance(name, str)]
    if wrong:
        raise TypeError(f"controllers must be names (str), got {wrong[0]!r}")
    if not names:
        raise ValueError("no controllers given; name at least one vehicle controller")
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise ValueError(f"controllers given twice: {', '.join(duplicates)}")
    for name in names:
        vehicle_factory(name)
    return names


def evaluate(
    scenario: Scenario,
    controllers: Sequence[str],
    config: EvaluationConfig | None = None,
    *,
    executor: Executor | None = None,
) -> EvaluationResult:
    """Play ``config.runs`` episodes of ``scenario`` with every controller and summarise them.

    Args:
        scenario: the scenario; its ``controller_overrides`` set each controller's parameters
            and ``pedestrian_model`` names the pedestrians' policy.
        controllers: vehicle controller registry names (or entry points, module:attribute).
        config: runs, seeds and processes.
        executor: a pool to reuse (e.g. ``worker_pool``); ``None`` makes one for this call,
            or plays in this process when ``config.workers`` is 1.

    Returns:
        Every run (ordered by controller, then run index) and a summary per controller.

    """
    if not isinstance(scenario, Scenario):
        hint = f"get_scenario({scenario!r})" if isinstance(scenario, str) else "get_scenario(name)"
        raise TypeError(f"scenario must be a Scenario (negotiation.scenarios.{hint}), got "
                        f"{type(scenario).__name__} {scenario!r}")
    if config is not None and not isinstance(config, EvaluationConfig):
        raise TypeError(f"config must be an EvaluationConfig, got {type(config).__name__}")
    config = config or EvaluationConfig()
    names = check_controllers(controllers)
    pedestrian_factory(scenario.pedestrian_model)
    seeds = [(run, episode_seed(config.seed, run)) for run in range(config.runs)]
    chunks = [
        _Chunk(scenario, name, tuple(seeds[start : start + config.chunk_size]),
               config.trajectory_runs)
        for name in names
        for start in range(0, config.runs, config.chunk_size)
    ]
    started = time.perf_counter()
    bar = tqdm(
        total=config.runs * len(names),
        desc=f"evaluate {scenario.name}",
        unit="run",
        file=sys.stderr,
        disable=not config.progress or not sys.stderr.isatty(),
    )
    with bar:
        played = _play(chunks, config, executor, lambda count: bar.update(count))
    order = {name: position for position, name in enumerate(names)}
    played.sort(key=lambda run: (order[run.controller], run.run))
    summaries = tuple(
        summarise(name, [run for run in played if run.controller == name], config.confidence)
        for name in names
    )
    return EvaluationResult(
        scenario=scenario,
        controllers=names,
        config=config,
        runs=tuple(played),
        summaries=summaries,
        wall_time=time.perf_counter() - started,
    )


def _play(
    chunks: list[_Chunk],
    config: EvaluationConfig,
    executor: Executor | None,
    advance: Callable[[int], object],
) -> list[RunResult]:
    played: list[RunResult] = []
    if executor is None and min(config.workers, len(chunks)) == 1:
        for chunk in chunks:
            played.extend(_play_chunk(chunk))
            advance(len(chunk.runs))
        return played
    with _pool_or(executor, min(config.workers, len(chunks))) as pool:
        futures = [pool.submit(_play_chunk, chunk) for chunk in chunks]
        try:
            for future in as_completed(futures):
                runs = future.result()
                played.extend(runs)
                advance(len(runs))
        except BaseException:
            for future in futures:
                future.cancel()
            raise
    return played


@contextmanager
def _pool_or(executor: Executor | None, jobs: int) -> Iterator[Executor]:
    if executor is not None:
        yield executor
        return
    with worker_pool(jobs) as pool:
        yield pool


def representative_run(result: EvaluationResult, controller: str) -> RunResult:
    """The run of ``controller`` whose J is the median (the lower one for an even count)."""
    runs = sorted(result.runs_of(controller), key=lambda run: (run.j_overall, run.run))
    if not runs:
        raise ValueError(f"no runs of controller {controller!r} in this evaluation")
    return runs[(len(runs) - 1) // 2]


def record_representative_runs(
    result: EvaluationResult, scenario: Scenario, out_dir: str | Path
) -> dict[str, Path]:
    """Replay each controller's representative run into ``<out_dir>/<controller>.rrd``."""
    from negotiation.recording import Recorder

    paths = {}
    for controller in result.controllers:
        run = representative_run(result, controller)
        path = Path(out_dir) / f"{controller.replace(':', '_')}.rrd"
        recorder = Recorder.to_file(path)
        env = SharedSpaceEnv(scenario, recorder=recorder)
        run_episode(env, build_agents(env, controller), seed=run.seed)
        recorder.close()
        paths[controller] = path
    return paths
