"""Scaling benchmarks: step time against the crowd size, and Ray against the local pool.

``bench_scale``: the wall time of one full step (every agent's ``act`` plus ``env.step``) of
the ``crowd`` scenario (SFM pedestrians in two opposing flows) with N pedestrians, for each
vehicle controller; ``growth_exponent`` fits ``t ~ N^k`` by least squares in log-log;
``plot_scale`` draws it. ``crowd_episodes``: whole 50-pedestrian episodes, for the real-time
and collision figures. ``bench_ray``: one evaluation on the local process pool and the same
on a Ray cluster, timed in the same run, with their per-run results compared.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from negotiation.agents.mpc.controller import MpcVehicle
from negotiation.agents.protocol import Agent
from negotiation.env import SharedSpaceEnv
from negotiation.rollout import build_agents
from negotiation.scenarios.setup import get_setup
from negotiation.seeding import start_episode

COUNTS = (1, 5, 10, 20, 50, 100)
"""[-] crowd sizes of ``bench scale``."""

CONTROLLERS = ("rule-based", "implicit-mpc", "explicit-mpc")
"""Vehicle controllers of ``bench scale``."""


@dataclass(frozen=True, slots=True)
class ScaleRow:
    """Full-step wall times of one controller with one crowd size."""

    controller: str
    n_pedestrians: int
    steps: int
    median_ms: float
    mean_ms: float
    p99_ms: float
    max_ms: float


@dataclass(frozen=True, slots=True)
class EpisodeRow:
    """One whole crowd episode."""

    scenario: str
    controller: str
    seed: int
    steps: int
    median_ms: float
    p99_ms: float
    max_ms: float
    collided: bool
    passed: bool
    truncated: bool
    # steps on which more pedestrians could reach a vehicle than its largest problem holds,
    # summed over the vehicles
    overflow_steps: int


def _timed_steps(
    env: SharedSpaceEnv, agents: Mapping[str, Agent], seed: int, max_steps: int | None
) -> list[float]:
    """Play from ``reset(seed)`` for at most ``max_steps`` steps; each full step's time [s]."""
    observations = start_episode(env, agents, seed)
    clock = time.perf_counter
    times: list[float] = []
    while env.agents and (max_steps is None or len(times) < max_steps):
        start = clock()
        actions = {name: agents[name].act(observations[name]) for name in env.agents}
        observations, *_ = env.step(actions)
        times.append(clock() - start)
    return times


def bench_scale(
    counts: Sequence[int] = COUNTS,
    controllers: Sequence[str] = CONTROLLERS,
    steps: int = 60,
    seed: int = 0,
) -> list[ScaleRow]:
    """Full-step wall times over ``steps`` steps per controller and crowd size.

    Episodes of ``crowd`` with ``n_pedestrians`` replaced, seeds ``seed``, ``seed + 1``, …
    until ``steps`` steps are timed. The first step of an episode is included (each seat
    joins the shared crowd step then). One untimed step per configuration warms up the
    compiled kernel and the solver.
    """
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    base = get_setup("crowd")
    rows = []
    for controller in controllers:
        for n in counts:
            env = SharedSpaceEnv(dataclasses.replace(base.scenario, n_pedestrians=n))
            agents = build_agents(env, controller, setup=base)
            _timed_steps(env, agents, seed, 1)  # warm-up
            times: list[float] = []
            episode = seed
            while len(times) < steps:
                played = _timed_steps(env, agents, episode, steps - len(times))
                times += played
                episode += 1
            ms = np.array(times) * 1e3
            rows.append(ScaleRow(controller, n, len(ms), float(np.median(ms)),
                                 float(ms.mean()), float(np.percentile(ms, 99)),
                                 float(ms.max())))
    return rows


def growth_exponent(counts: Sequence[int], times: Sequence[float]) -> float:
    """``k`` of the least-squares fit ``log t = k log N + c`` [-]."""
    if len(counts) != len(times) or len(counts) < 2:
        raise ValueError(f"need two or more (N, t) pairs of equal count, got {len(counts)} "
                         f"and {len(times)}")
    slope, _ = np.polyfit(np.log(np.asarray(counts, dtype=float)),
                          np.log(np.asarray(times, dtype=float)), 1)
    return float(slope)


def exponents(rows: Sequence[ScaleRow]) -> dict[str, float]:
    """The median step time's growth exponent per controller."""
    out = {}
    for controller in dict.fromkeys(row.controller for row in rows):
        mine = [row for row in rows if row.controller == controller]
        out[controller] = growth_exponent([r.n_pedestrians for r in mine],
                                          [r.median_ms for r in mine])
    return out


def plot_scale(rows: Sequence[ScaleRow], path: str | Path) -> Path:
    """Log-log plot of the median step time against N per controller, with the fits."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fits = exponents(rows)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for controller, k in fits.items():
        mine = [row for row in rows if row.controller == controller]
        n = np.array([r.n_pedestrians for r in mine], dtype=float)
        t = np.array([r.median_ms for r in mine])
        (line,) = ax.loglog(n, t, "o-", label=f"{controller}: t ~ N^{k:.2f}")
        c = np.exp(np.mean(np.log(t)) - k * np.mean(np.log(n)))
        ax.loglog(n, c * n**k, ":", color=line.get_color())
    ax.axhline(100.0, color="grey", lw=0.8, ls="--", label="dt = 100 ms (real time)")
    ax.set_xlabel("SFM pedestrians N")
    ax.set_ylabel("median full step [ms] (all acts + env.step)")
    ax.set_title("negotiation bench scale (crowd scenario)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


CROWD_SCENARIOS = ("crowd", "crowd-two-way")
"""The 50-pedestrian scenes whose whole episodes ``bench scale`` times: one and two vehicles."""


def crowd_episodes(
    controller: str = "explicit-mpc", seeds: Sequence[int] = range(5), scenario: str = "crowd"
) -> list[EpisodeRow]:
    """Whole episodes of a 50-pedestrian crowd scenario, every step timed."""
    rows = []
    setup = get_setup(scenario)
    env = SharedSpaceEnv(setup.scenario)
    agents = build_agents(env, controller, setup=setup)
    _timed_steps(env, agents, 0, 1)  # warm-up
    for seed in seeds:
        times = _timed_steps(env, agents, seed, None)
        metrics = env.episode_metrics
        assert metrics is not None
        ms = np.array(times) * 1e3
        vehicles = [agents[name] for name in env.vehicle_agents]
        overflows = sum(int(vehicle.relevance.overflows) for vehicle in vehicles
                        if isinstance(vehicle, MpcVehicle))  # counted since the reset
        rows.append(EpisodeRow(
            scenario, controller, seed, len(ms), float(np.median(ms)),
            float(np.percentile(ms, 99)), float(ms.max()), metrics.collided, metrics.passed,
            metrics.truncated, overflows,
        ))
    return rows


@dataclass(frozen=True, slots=True)
class RayComparison:
    """One evaluation timed on the local pool and on a Ray cluster, in the same run.

    The two alternate in the order local, Ray, Ray, local (``rounds`` times each), so a
    drift of the machine's speed during the run weighs on both alike.
    """

    scenario: str
    controllers: tuple[str, ...]
    episodes: int
    local_s: tuple[float, ...]  # wall time of each local evaluation [s]
    ray_s: tuple[float, ...]  # wall time of each Ray evaluation [s]
    ray_cpus: int
    identical: bool  # every evaluation gave the same per-run results

    @property
    def ratio(self) -> float:
        """Ray's total wall time over the local pool's [-]."""
        local = sum(self.local_s)
        return sum(self.ray_s) / local if local > 0 else math.inf


def bench_ray(
    address: str, runs: int = 600, jobs: int = 2, scenario: str = "paper-sfm",
    controllers: Sequence[str] = ("explicit-mpc",), seed: int = 0, rounds: int = 2,
) -> RayComparison:
    """Evaluate ``runs`` runs per controller on ``jobs`` local processes and on Ray.

    A Ray evaluation's time counts from connecting to the cluster at ``address`` (already
    running) to the last result; a local one's from starting the pool to the last result.
    """
    from negotiation.experiments.evaluation import EvaluationConfig, evaluate
    from negotiation.experiments.executors import RayExecutor

    if not isinstance(rounds, int) or rounds < 1:
        raise ValueError(f"rounds must be an integer >= 1, got {rounds!r}")
    chosen = get_setup(scenario)
    config = EvaluationConfig(runs=runs, seed=seed, jobs=jobs, progress=False)
    times: dict[str, list[float]] = {"local": [], "ray": []}
    outcomes = []
    cpus = 0
    for backend in ("local", "ray", "ray", "local") * ((rounds + 1) // 2):
        if len(times[backend]) == rounds:
            continue
        started = time.perf_counter()
        if backend == "local":
            result = evaluate(chosen, controllers, config)
        else:
            with RayExecutor(address) as executor:
                cpus = executor.cpus
                result = evaluate(chosen, controllers, config, executor=executor)
        times[backend].append(time.perf_counter() - started)
        outcomes.append([run.outcome() for run in result.runs])
    same = all(other == outcomes[0] for other in outcomes[1:])
    return RayComparison(scenario, tuple(controllers), len(outcomes[0]), tuple(times["local"]),
                         tuple(times["ray"]), cpus, same)
