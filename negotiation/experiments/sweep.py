"""Sensitivity study: one-at-a-time sweep of the paper's open choices, per controller.

Design: one at a time (OAT) around a base scenario. Each knob is moved over its levels
while every other knob keeps the base scenario's value, so a knob's line shows its own
effect with its interval (6 knobs x 5 levels: 25 distinct points, where a full grid would
need 5^6 = 15625 and a low-discrepancy design attributes effects only through a fitted
model that 2 cores and minutes of budget cannot feed). Interactions are not measured.

Every point is one :func:`negotiation.experiments.evaluation.evaluate` call with the same base seed:
every point and every controller play the same episode seeds (common random numbers), so
differences between points come from the knob, and the explicit-vs-implicit difference at
a point is a paired interval. A level equal to the base value reuses the base evaluation.

A point changes the experiment set-up (``negotiation.scenarios.setup.Setup``) through
``dataclasses.replace``: the simulated side (the scenario's ``initial`` and
``observation_noise``, the set-up's ``pedestrian_model``) and/or the controllers' model
(the ``MpcParams`` of the ``explicit-mpc`` and ``implicit-mpc`` configurations).
:data:`KNOBS` states, per knob, which side it changes.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from negotiation.agents.mpc.config import MpcConfig
from negotiation.agents.mpc.params import MpcParams
from negotiation.experiments.evaluation import (
    EvaluationConfig,
    EvaluationResult,
    check_controllers,
    evaluate,
    paired_differences,
    worker_pool,
)
from negotiation.scenarios.base import ObservationNoise, Scenario
from negotiation.scenarios.setup import Setup

MPC_CONTROLLERS = ("explicit-mpc", "implicit-mpc")
"""The controllers whose model the MPC knobs change."""

BOTH = "simulated pedestrians and controllers' model"
SIDES = ("controllers' model", "simulated pedestrians", BOTH, "vehicle's sensors and belief")


def with_mpc_parameter(setup: Setup, name: str, value: float) -> Setup:
    """``setup`` with the ``MpcParams`` field ``name`` set to ``value`` for both MPCs."""
    for controller in MPC_CONTROLLERS:
        setup = setup.with_values(controller, {name: value})
    return setup


def _with_scenario(setup: Setup, **changes: object) -> Setup:
    return dataclasses.replace(setup, scenario=dataclasses.replace(setup.scenario, **changes))


def _mpc_value(setup: Setup, name: str) -> float:
    config = setup.config_for("explicit-mpc")
    params = config.params if isinstance(config, MpcConfig) else MpcParams()
    return float(getattr(params, name))


def _set_character(setup: Setup, value: float) -> Setup:
    return with_mpc_parameter(setup, "ped_character", value)


def _set_pedestrian_speed(setup: Setup, value: float) -> Setup:
    initial = dataclasses.replace(setup.scenario.initial, pedestrian_speed_mean=value)
    return _with_scenario(with_mpc_parameter(setup, "ped_v_ref", value), initial=initial)


def _set_distance(setup: Setup, value: float) -> Setup:
    return with_mpc_parameter(setup, "d_min", value)


def _set_constant_speed_share(setup: Setup, value: float) -> Setup:
    if setup.pedestrian_model not in ("social-force", "mixed"):
        raise ValueError(f"the constant-speed share needs SFM pedestrians (pedestrian_model "
                         f"'social-force' or 'mixed'), scenario {setup.name!r} has "
                         f"{setup.pedestrian_model!r}")
    initial = dataclasses.replace(setup.scenario.initial, constant_speed_probability=value)
    model = "mixed" if value > 0.0 else setup.pedestrian_model
    return dataclasses.replace(_with_scenario(setup, initial=initial), pedestrian_model=model)


def _set_intention_noise(setup: Setup, value: float) -> Setup:
    initial = dataclasses.replace(setup.scenario.initial, intention_noise_std=value)
    return _with_scenario(setup, initial=initial)


def _set_observation_noise(setup: Setup, value: float) -> Setup:
    noise = ObservationNoise(position_std=value, velocity_std=value)
    return _with_scenario(setup, observation_noise=noise)


@dataclass(frozen=True, slots=True)
class Knob:
    """One swept parameter: its levels, unit, the side it changes and how it is set."""

    name: str
    unit: str
    side: str  # one of SIDES
    levels: tuple[float, ...]
    apply: Callable[[Setup, float], Setup]  # the set-up of one level
    base_value: Callable[[Setup], float]  # the value the base set-up holds
    label: str = ""  # axis label of the plots

    def __post_init__(self) -> None:
        if self.side not in SIDES:
            raise ValueError(f"Knob.side must be one of {SIDES}, got {self.side!r}")
        if not self.levels:
            raise ValueError(f"knob {self.name!r} needs at least one level")
        if any(not math.isfinite(level) for level in self.levels):
            raise ValueError(f"knob {self.name!r}: levels must be finite, got {self.levels}")
        if len(set(self.levels)) != len(self.levels):
            raise ValueError(f"knob {self.name!r}: levels given twice in {self.levels}")

    def with_levels(self, levels: Sequence[float]) -> Knob:
        """This knob over other levels (sorted)."""
        return dataclasses.replace(self, levels=tuple(sorted(float(v) for v in levels)))


KNOBS: tuple[Knob, ...] = (
    Knob("ped_character", "s", "controllers' model", (-1.0, 0.0, 1.0, 2.0, 3.0),
         _set_character, lambda s: _mpc_value(s, "ped_character"),
         "pedestrian character c [s] (MPC model)"),
    Knob("v_ped_ref", "m/s", BOTH, (1.0, 1.2, 1.4, 1.6, 1.8),
         _set_pedestrian_speed, lambda s: s.scenario.initial.pedestrian_speed_mean,
         "v_ped_ref [m/s] (walkers' mean speed and MPC model)"),
    Knob("d_min", "m", "controllers' model", (2.0, 2.5, 3.0, 3.5, 4.0),
         _set_distance, lambda s: _mpc_value(s, "d_min"), "MPC d_min [m]"),
    Knob("constant_speed_share", "-", "simulated pedestrians", (0.0, 0.25, 0.5, 0.75, 1.0),
         _set_constant_speed_share, lambda s: s.scenario.initial.constant_speed_probability,
         "share of constant-speed walkers [-]"),
    Knob("intention_noise", "-", "simulated pedestrians", (0.0, 0.1, 0.2, 0.3, 0.5),
         _set_intention_noise, lambda s: s.scenario.initial.intention_noise_std,
         "noise std on signalled intention [-]"),
    Knob("observation_noise", "m, m/s", "vehicle's sensors and belief",
         (0.0, 0.05, 0.1, 0.2, 0.3), _set_observation_noise,
         lambda s: s.scenario.observation_noise.position_std,
         "observation noise std [m, m/s]"),
)
"""The six knobs with their default levels (the base scenario's value among them)."""


def knob(name: str, levels: Sequence[float] | None = None) -> Knob:
    """The knob ``name`` of :data:`KNOBS`, over ``levels`` if given."""
    known = {item.name: item for item in KNOBS}
    if name not in known:
        raise ValueError(f"unknown sweep knob {name!r}; known: {', '.join(known)}")
    return known[name] if levels is None else known[name].with_levels(levels)


def parse_knob(text: str) -> Knob:
    """``NAME`` or ``NAME=V1,V2,...``: a knob over its default or the given levels."""
    name, _, levels = text.partition("=")
    if not levels:
        return knob(name.strip())
    try:
        values = [float(value) for value in levels.split(",") if value.strip()]
    except ValueError:
        raise ValueError(f"knob {text!r}: levels must be numbers, e.g. d_min=2,2.5,3") from None
    return knob(name.strip(), values)


@dataclass(frozen=True, slots=True)
class SweepConfig:
    """Runs, seeds and processes of a sweep."""

    runs: int = 20  # [-] episodes per point and controller
    seed: int = 0  # [-] base seed of every point: the same episodes everywhere
    jobs: int = 2  # [-] worker processes (1: in this process)
    confidence: float = 0.95  # [-] level of the intervals
    progress: bool = True  # tqdm bar on stderr (only when it is a terminal)

    def __post_init__(self) -> None:
        for name, low in (("runs", 2), ("seed", 0), ("jobs", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"SweepConfig.{name} must be an integer >= {low}, got {value!r}")
        if not 0.0 < self.confidence < 1.0:
            raise ValueError(f"SweepConfig.confidence must lie in (0, 1), got "
                             f"{self.confidence!r}")


@dataclass(frozen=True, slots=True)
class SweepPoint:
    """One level of one knob and its evaluation."""

    knob: Knob
    value: float
    is_base: bool  # the base scenario's own value (its evaluation is shared by the knobs)
    result: EvaluationResult


@dataclass(frozen=True, slots=True)
class SweepResult:
    """Every point of a sweep, knob by knob in level order."""

    setup: Setup
    controllers: tuple[str, ...]
    config: SweepConfig
    knobs: tuple[Knob, ...]
    points: tuple[SweepPoint, ...]
    evaluations: int  # [-] distinct points evaluated
    wall_time: float  # [s]

    @property
    def scenario(self) -> Scenario:
        """The base set-up's scenario."""
        return self.setup.scenario

    def of(self, name: str) -> list[SweepPoint]:
        """The points of knob ``name`` in level order."""
        return [point for point in self.points if point.knob.name == name]


def sweep(
    setup: Setup,
    controllers: Sequence[str],
    knobs: Sequence[Knob] = KNOBS,
    config: SweepConfig | None = None,
    *,
    executor: Executor | None = None,
) -> SweepResult:
    """Evaluate every controller at every level of every knob (one at a time).

    Args:
        setup: the base set-up; a knob's other levels are ``knob.apply`` of it.
        controllers: vehicle controller names.
        knobs: the knobs and their levels.
        config: runs, seed, jobs.
        executor: a pool or Ray executor to run the episodes on; ``None``: one local
            process pool for the whole sweep (or this process for ``jobs=1``).
    """
    config = config or SweepConfig()
    names = check_controllers(controllers)
    if not knobs:
        raise ValueError("no knobs to sweep; name at least one")
    plan = [(item, value, item.apply(setup, value)) for item in knobs for value in item.levels]
    base_values = {item.name: item.base_value(setup) for item in knobs}
    evaluation = EvaluationConfig(runs=config.runs, seed=config.seed, jobs=config.jobs,
                                  trajectory_runs=0, confidence=config.confidence,
                                  progress=False)
    distinct = 1 + sum(1 for item, value, _ in plan if value != base_values[item.name])
    started = time.perf_counter()
    bar = tqdm(total=distinct * len(names) * config.runs, desc=f"sweep {setup.name}",
               unit="run", file=sys.stderr,
               disable=not config.progress or not sys.stderr.isatty())
    points = []
    with bar, _executor_or(executor, config.jobs) as pool:

        def run(point: Setup) -> EvaluationResult:
            result = evaluate(point, names, evaluation, executor=pool)
            bar.update(config.runs * len(names))
            return result

        base = run(setup)
        for item, value, point in plan:
            is_base = value == base_values[item.name]
            points.append(SweepPoint(item, value, is_base, base if is_base else run(point)))
    return SweepResult(setup, names, config, tuple(knobs), tuple(points), distinct,
                       time.perf_counter() - started)


def sweep_command(
    scenario: str, controllers: Sequence[str], knobs: Sequence[Knob], config: SweepConfig,
    ray: str | None = None, out: str | None = None,
) -> str:
    """The ``negotiation sweep`` command line that reproduces a sweep."""
    parts = ["negotiation sweep", f"--scenario {scenario}",
             f"--controllers {','.join(controllers)}"]
    defaults = {item.name: item.levels for item in KNOBS}
    if [item.name for item in knobs] != list(defaults) or any(
        item.levels != defaults[item.name] for item in knobs
    ):
        for item in knobs:
            parts.append(f"--knob {item.name}=" + ",".join(f"{v:g}" for v in item.levels))
    parts += [f"--runs {config.runs}", f"--seed {config.seed}", f"--jobs {config.jobs}"]
    if ray is not None:
        parts.append(f"--ray {ray}")
    if out is not None:
        parts.append(f"--out {out}")
    return " ".join(parts)


@contextmanager
def _executor_or(executor: Executor | None, jobs: int) -> Iterator[Executor | None]:
    if executor is not None or jobs == 1:
        yield executor
        return
    with worker_pool(jobs) as pool:
        yield pool


# -- tables ----------------------------------------------------------------------------------

POINT_COLUMNS = (
    "knob", "unit", "side", "value", "is_base", "controller", "runs", "j_mean", "j_ci_low",
    "j_ci_high", "collisions", "truncations", "shield_overrides", "fallbacks",
)
PAIRED_COLUMNS = (
    "knob", "value", "first", "second", "runs", "mean", "ci_low", "ci_high", "excludes_zero",
)


def point_rows(result: SweepResult) -> Iterator[dict[str, object]]:
    """One row per point and controller (``points.csv``)."""
    for point in result.points:
        for summary in point.result.summaries:
            yield {
                "knob": point.knob.name, "unit": point.knob.unit, "side": point.knob.side,
                "value": point.value, "is_base": point.is_base,
                "controller": summary.controller, "runs": summary.runs,
                "j_mean": summary.j_mean, "j_ci_low": summary.j_ci_low,
                "j_ci_high": summary.j_ci_high, "collisions": summary.collisions,
                "truncations": summary.truncations,
                "shield_overrides": summary.shield_overrides, "fallbacks": summary.fallbacks,
            }


def paired_rows(result: SweepResult) -> Iterator[dict[str, object]]:
    """One row per point and controller pair: the paired difference of J (``paired.csv``)."""
    for point in result.points:
        for pair in paired_differences(point.result):
            yield {"knob": point.knob.name, "value": point.value, "first": pair.first,
                   "second": pair.second, "runs": pair.runs, "mean": pair.mean,
                   "ci_low": pair.ci_low, "ci_high": pair.ci_high,
                   "excludes_zero": pair.excludes_zero}


def _write_csv(path: Path, columns: Sequence[str], rows: Iterator[Mapping[str, object]]) -> Path:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(columns))
        writer.writeheader()
        writer.writerows(rows)
    return path


def _interval(mean: float, low: float, high: float) -> str:
    return f"{mean:.2f} [{low:.2f}, {high:.2f}]"


def knob_table(result: SweepResult, name: str) -> str:
    """Markdown table of one knob: per level J [CI] (collisions) per controller, and pairs."""
    points = result.of(name)
    pairs = [f"{a} − {b}" for a, b in _pairs(result.controllers)]
    header = ["value", *result.controllers, *pairs]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for point in points:
        cells = [f"{point.value:g}" + (" (base)" if point.is_base else "")]
        for summary in point.result.summaries:
            stuck = f", {summary.truncations} trunc." if summary.truncations else ""
            cells.append(f"{_interval(summary.j_mean, summary.j_ci_low, summary.j_ci_high)} "
                         f"({summary.collisions} coll.{stuck})")
        for pair in paired_differences(point.result):
            mark = " *" if pair.excludes_zero else ""
            cells.append(_interval(pair.mean, pair.ci_low, pair.ci_high) + mark)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _pairs(controllers: Sequence[str]) -> list[tuple[str, str]]:
    return [(a, b) for i, a in enumerate(controllers) for b in controllers[i + 1 :]]


def report_markdown(result: SweepResult, command: str = "") -> str:
    """``report.md``: the setup, the command and one table per knob."""
    config = result.config
    lines = [
        f"# Sensitivity study on `{result.scenario.name}`",
        "",
        f"One at a time around the base scenario; {config.runs} runs per point and "
        f"controller, base seed {config.seed} at every point (the same episodes), "
        f"{result.evaluations} distinct points, {result.wall_time:.0f} s wall time.",
        f"Cells: mean J_overall [{config.confidence:.0%} Student-t interval] (collisions and, "
        f"if any, truncations of {config.runs}); pair columns: paired difference of J on the "
        "same episodes, `*` when its interval excludes 0.",
    ]
    if command:
        lines += ["", "Command:", "", f"    {command}"]
    for item in result.knobs:
        lines += ["", f"## {item.name} [{item.unit}] — changes: {item.side}", "",
                  knob_table(result, item.name).rstrip("\n")]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True, slots=True)
class SweepFiles:
    """The files a sweep writes."""

    points_csv: Path
    paired_csv: Path
    report_md: Path
    pngs: tuple[Path, ...]


def write_sweep(result: SweepResult, folder: str | Path, command: str = "") -> SweepFiles:
    """Write ``points.csv``, ``paired.csv``, ``report.md`` and the PNGs into ``folder``."""
    from negotiation.experiments.sweep_plots import plot_advantage, plot_knob, plot_overview

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    points_csv = _write_csv(out / "points.csv", POINT_COLUMNS, point_rows(result))
    paired_csv = _write_csv(out / "paired.csv", PAIRED_COLUMNS, paired_rows(result))
    report = out / "report.md"
    report.write_text(report_markdown(result, command))
    pngs = [plot_overview(result, out / "sweep-overview.png")]
    if {"explicit-mpc", "implicit-mpc"} <= set(result.controllers):
        pngs.append(plot_advantage(result, out / "sweep-advantage.png"))
    pngs += [plot_knob(result, item.name, out / f"sweep-{item.name}.png") for item in result.knobs]
    return SweepFiles(points_csv, paired_csv, report, tuple(pngs))
