"""Monte-Carlo evaluation: one set-up x vehicle controllers x runs, over worker processes.

Seeds (paired comparison): run ``i`` of base seed ``s`` is always the episode seeded with
``episode_seed(s, i)`` (``negotiation.seeding``), and every controller plays the same episode
seeds. ``negotiation run --seed SEED`` replays any row of the runs table.

Work: the runs are cut into chunks of ``chunk_size`` consecutive runs of one controller; a
chunk builds its env and agents inside the worker from names, seeds and the set-up
dataclass (CasADi functions are never pickled) and plays its runs in order. The chunk layout
depends only on the run count, never on ``jobs``, so ``jobs=1`` and ``jobs=2`` give the same
episodes even for a controller that carried state from one run to the next. Workers start
from a ``forkserver`` that has imported this module once: each worker forks from a clean,
single-threaded process (no CasADi or solver threads of the parent are inherited) without
paying the imports again (faster to start than ``spawn``).

Results: ``negotiation.experiments.results`` (run records, per-controller summaries, paired
differences), built on ``negotiation.experiments.statistics`` (Student-t intervals).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from negotiation.actions import VEHICLE
from negotiation.agents.protocol import Agent
from negotiation.agents.registry import pedestrian_factory, vehicle_factory
from negotiation.env import SharedSpaceEnv
from negotiation.experiments.executors import process_pool
from negotiation.experiments.fleet import play_fleet_runs, split_vehicle_runs, vehicle_summaries
from negotiation.experiments.results import (
    ControllerSummary,
    PairedDifference,
    RunResult,
    Trajectory,
    paired_difference,
    run_record,
    summarise,
)
from negotiation.rollout import build_agents, run_episode
from negotiation.scenarios.base import Scenario
from negotiation.scenarios.setup import Setup
from negotiation.seeding import episode_seed, start_episode
from negotiation.timing import TimedAgent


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
class EvaluationResult:
    """Every run and the per-controller summaries of one evaluation."""

    setup: Setup
    controllers: tuple[str, ...]
    config: EvaluationConfig
    runs: tuple[RunResult, ...]  # ordered by controller (as given), then run index
    summaries: tuple[ControllerSummary, ...]  # in the order of ``controllers``
    wall_time: float  # [s] of the whole evaluation
    # several vehicles: each vehicle's runs and summaries, labelled ``vehicle_label`` (by
    # controller, then vehicle); empty with one vehicle
    vehicle_runs: tuple[RunResult, ...] = ()
    vehicle_summaries: tuple[ControllerSummary, ...] = ()

    @property
    def scenario(self) -> Scenario:
        """The set-up's scenario."""
        return self.setup.scenario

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


def paired_differences(result: EvaluationResult) -> tuple[PairedDifference, ...]:
    """For each pair of controllers (in the given order), the paired difference of J.

    Every controller plays the same episode seeds, so run ``i`` of one and run ``i`` of the
    other are the same episode (``paired_difference``).
    """
    return tuple(
        paired_difference(first, second, result.runs_of(first), result.runs_of(second),
                          result.config.confidence)
        for position, first in enumerate(result.controllers)
        for second in result.controllers[position + 1 :]
    )


# -- workers ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Chunk:
    """What a worker needs to play consecutive runs of one controller: data, no solvers."""

    setup: Setup
    controller: str
    runs: tuple[tuple[int, int], ...]  # (run index, episode seed)
    trajectory_runs: int


def _trajectory(vehicle: TimedAgent, env: SharedSpaceEnv) -> Trajectory:
    world = env.world
    seen = vehicle.observations
    times = [float(observation["time"][0]) for observation in seen] + [world.time]
    states = [observation["vehicle"] for observation in seen]
    states.append(np.array([world.vehicle.x, world.vehicle.speed, world.vehicle.acceleration]))
    pedestrians = [observation["pedestrians"] for observation in seen]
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
    seats = {name: TimedAgent(agents[name]) for name in env.possible_agents}
    observations = start_episode(env, seats, seed)
    for name in env.agents:
        seats[name].act(observations[name])
    return max(seats[name].act_times[0] for name in env.vehicle_agents)


def _play_chunk(chunk: _Chunk) -> list[RunResult]:
    """Build the env and agents here, in the worker, and play the chunk's runs in order."""
    env = SharedSpaceEnv(chunk.setup.scenario)
    agents = build_agents(env, chunk.controller, setup=chunk.setup)
    warmup = warm_up(env, agents, chunk.runs[0][1])
    if len(env.vehicle_agents) > 1:
        return play_fleet_runs(env, agents, chunk.controller, chunk.runs, warmup)
    vehicle = TimedAgent(agents[VEHICLE])
    agents[VEHICLE] = vehicle
    results = []
    for run, seed in chunk.runs:
        vehicle.keep_observations = run < chunk.trajectory_runs
        metrics = run_episode(env, agents, seed=seed)
        results.append(run_record(
            chunk.controller, run, seed, metrics, np.array(vehicle.act_times, dtype=np.float64),
            trajectory=_trajectory(vehicle, env) if vehicle.keep_observations else None,
            warmup_time=warmup if run == chunk.runs[0][0] else 0.0,
        ))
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
    setup: Setup,
    controllers: Sequence[str],
    config: EvaluationConfig | None = None,
    *,
    executor: Executor | None = None,
) -> EvaluationResult:
    """Play ``config.runs`` episodes of ``setup`` with every controller and summarise them.

    Args:
        setup: the scenario, the pedestrians' policy (``pedestrian_model``) and each
            controller's parameters (``configs``).
        controllers: vehicle controller registry names (or entry points, module:attribute).
        config: runs, seeds and processes.
        executor: a pool to reuse (e.g. ``worker_pool``); ``None`` makes one for this call,
            or plays in this process when ``config.workers`` is 1.

    Returns:
        Every run (ordered by controller, then run index) and a summary per controller.

    """
    if not isinstance(setup, Setup):
        hint = f"get_setup({setup!r})" if isinstance(setup, str) else "get_setup(name)"
        wrap = "; a Scenario alone is Setup(scenario)" if isinstance(setup, Scenario) else ""
        raise TypeError(f"setup must be a Setup (negotiation.scenarios.setup.{hint}{wrap}), "
                        f"got {type(setup).__name__} {setup!r}")
    if config is not None and not isinstance(config, EvaluationConfig):
        raise TypeError(f"config must be an EvaluationConfig, got {type(config).__name__}")
    config = config or EvaluationConfig()
    names = check_controllers(controllers)
    pedestrian_factory(setup.pedestrian_model)
    seeds = [(run, episode_seed(config.seed, run)) for run in range(config.runs)]
    chunks = [
        _Chunk(setup, name, tuple(seeds[start : start + config.chunk_size]),
               config.trajectory_runs)
        for name in names
        for start in range(0, config.runs, config.chunk_size)
    ]
    started = time.perf_counter()
    bar = tqdm(
        total=config.runs * len(names),
        desc=f"evaluate {setup.name}",
        unit="run",
        file=sys.stderr,
        disable=not config.progress or not sys.stderr.isatty(),
    )
    with bar:
        played = _play(chunks, config, executor, lambda count: bar.update(count))
    played, vehicle_runs = split_vehicle_runs(played, names)
    order = {name: position for position, name in enumerate(names)}
    played.sort(key=lambda run: (order[run.controller], run.run))
    summaries = tuple(
        summarise(name, [run for run in played if run.controller == name], config.confidence)
        for name in names
    )
    return EvaluationResult(
        setup=setup,
        controllers=names,
        config=config,
        runs=tuple(played),
        summaries=summaries,
        wall_time=time.perf_counter() - started,
        vehicle_runs=vehicle_runs,
        vehicle_summaries=vehicle_summaries(vehicle_runs, config.confidence),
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
                advance(len({run.run for run in runs}))  # a vehicle's rows are no extra run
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


def record_representative_runs(result: EvaluationResult, out_dir: str | Path) -> dict[str, Path]:
    """Replay each controller's representative run into ``<out_dir>/<controller>.rrd``."""
    from negotiation.recording import Recorder

    paths = {}
    for controller in result.controllers:
        run = representative_run(result, controller)
        path = Path(out_dir) / f"{controller.replace(':', '_')}.rrd"
        recorder = Recorder.to_file(path)
        env = SharedSpaceEnv(result.scenario, recorder=recorder)
        run_episode(env, build_agents(env, controller, setup=result.setup), seed=run.seed)
        recorder.close()
        paths[controller] = path
    return paths
