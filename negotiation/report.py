"""Outputs of an evaluation: per-run CSV, summary JSON, Markdown tables, PNG plots, report.

The Markdown table is laid out like the paper's Tables I and II: one column per controller,
rows ``mean J_overall [95% CI]`` and ``average compute time per step [s]``, then extras.
Plots use matplotlib's object interface (``Figure`` renders with Agg on ``savefig``), so
no global backend is switched and no window opens.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from negotiation.evaluation import (
    ControllerSummary,
    EvaluationResult,
    RunResult,
    Trajectory,
    paired_differences,
)

RUNS_CSV = "runs.csv"
SUMMARY_JSON = "summary.json"
TABLE_MD = "table.md"
REPORT_MD = "report.md"
J_PNG = "j_distribution.png"
TRAJECTORIES_PNG = "trajectories.png"
SPEEDS_PNG = "speed_profiles.png"

SEED_CONVENTION = (
    "run i of base seed s plays the episode seeded with the first 32-bit word of "
    "numpy.random.SeedSequence(s, spawn_key=(i,)); every controller plays the same seeds"
)
INTERVAL_METHOD = "two-sided Student-t interval: mean ± t(1 - a/2, n - 1) s / sqrt(n)"
COMPUTE_TIME_DEFINITION = (
    "wall time of the vehicle controller's act() per step [s], pooled over every step of "
    "every run of that controller; mean and 99th percentile (linear interpolation) of those"
)
DPI = 120  # [dots/inch] of the PNGs


@dataclass(frozen=True, slots=True)
class ReportFiles:
    """Where ``write_report`` put each output."""

    runs_csv: Path
    summary_json: Path
    table_md: Path
    j_distribution_png: Path
    trajectories_png: Path
    speed_profiles_png: Path
    report_md: Path


def write_runs_csv(result: EvaluationResult, path: Path) -> Path:
    """One row per controller and run (see ``RunResult.row``)."""
    rows = [run.row() for run in result.runs]
    with path.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def summary_document(result: EvaluationResult) -> dict[str, object]:
    """The summary as plain data: settings, definitions and one entry per controller."""
    scenario = result.scenario
    config = result.config
    return {
        "scenario": scenario.name,
        "pedestrian_model": scenario.pedestrian_model,
        "n_pedestrians": scenario.n_pedestrians,
        "controllers": list(result.controllers),
        "controller_overrides": {
            name: scenario.overrides_for(name) for name in result.controllers
        },
        "runs": config.runs,
        "base_seed": config.seed,
        "seed_convention": SEED_CONVENTION,
        "confidence": config.confidence,
        "interval_method": INTERVAL_METHOD,
        "compute_time": COMPUTE_TIME_DEFINITION,
        "wall_time_s": result.wall_time,
        "summaries": {summary.controller: summary.as_dict() for summary in result.summaries},
        "paired_differences": [pair.as_dict() for pair in paired_differences(result)],
    }


def write_summary_json(result: EvaluationResult, path: Path) -> Path:
    """``summary_document`` as indented JSON."""
    path.write_text(json.dumps(summary_document(result), indent=2) + "\n")
    return path


def _number(value: float, digits: int = 2) -> str:
    return "n/a" if math.isnan(value) else f"{value:.{digits}f}"


def _seconds(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value:.2g}"


def _interval(summary: ControllerSummary) -> str:
    if math.isnan(summary.j_ci_low):
        return f"{_number(summary.j_mean)} [n/a]"
    return (
        f"{_number(summary.j_mean)} [{_number(summary.j_ci_low)}, {_number(summary.j_ci_high)}]"
    )


def markdown_table(result: EvaluationResult) -> str:
    """Controllers as columns; the paper's two rows first, then the extras."""
    level = f"{100 * result.config.confidence:g}%"
    rows: list[tuple[str, Callable[[ControllerSummary], str]]] = [
        (f"mean J_overall [{level} CI]", _interval),
        ("average compute time per step [s]", lambda s: _seconds(s.compute_time_mean)),
        ("p99 compute time per step [s]", lambda s: _seconds(s.compute_time_p99)),
        ("mean TTC_min [s]", lambda s: _number(s.ttc_min_mean)),
        ("mean t_tot [s]", lambda s: _number(s.total_time_mean)),
        ("mean \\|a_max\\| [m/s^2]", lambda s: _number(s.max_abs_acceleration_mean)),
        ("smallest clearance [m]", lambda s: _number(s.min_clearance)),
        ("collisions", lambda s: f"{s.collisions} / {s.runs}"),
        ("truncations", lambda s: f"{s.truncations} / {s.runs}"),
        ("fallback steps", lambda s: str(s.fallbacks)),
        ("shield overrides [steps] (emergency)",
         lambda s: f"{s.shield_overrides} ({s.shield_emergencies})"),
    ]
    lines = [
        "| | " + " | ".join(result.controllers) + " |",
        "|---|" + "---|" * len(result.controllers),
    ]
    for label, cell in rows:
        lines.append(f"| {label} | " + " | ".join(cell(s) for s in result.summaries) + " |")
    return "\n".join(lines) + "\n"


def paired_table(result: EvaluationResult) -> str:
    """Paired difference of mean J between each pair of controllers, with its interval.

    Empty for fewer than two controllers.
    """
    pairs = paired_differences(result)
    if not pairs:
        return ""
    level = f"{100 * result.config.confidence:g}%"
    lines = [f"| paired difference of J (same episodes) | mean [{level} CI] | excludes 0 |",
             "|---|---|---|"]
    for pair in pairs:
        interval = ("n/a" if math.isnan(pair.ci_low)
                    else f"[{_number(pair.ci_low)}, {_number(pair.ci_high)}]")
        lines.append(f"| {pair.first} - {pair.second} | {_number(pair.mean)} {interval} | "
                     f"{'yes' if pair.excludes_zero else 'no'} |")
    return "\n".join(lines) + "\n"


def table_caption(result: EvaluationResult) -> str:
    """One line saying what the table shows."""
    scenario = result.scenario
    return (
        f"Scenario `{scenario.name}` (pedestrians: `{scenario.pedestrian_model}` "
        f"x{scenario.n_pedestrians}): {result.config.runs} runs per controller, base seed "
        f"{result.config.seed}, the same episodes for every controller."
    )


# -- plots -----------------------------------------------------------------------------------


def _colours(result: EvaluationResult) -> dict[str, str]:
    return {name: f"C{k % 10}" for k, name in enumerate(result.controllers)}


def plot_j_distribution(result: EvaluationResult, path: Path) -> Path:
    """Box plot of J per controller with every run as a dot."""
    figure = Figure(figsize=(1.8 + 1.6 * len(result.controllers), 4.0), layout="constrained")
    axes = figure.subplots()
    data = [[run.j_overall for run in result.runs_of(name)] for name in result.controllers]
    axes.boxplot(data, tick_labels=list(result.controllers), showmeans=True, showfliers=False)
    colours = _colours(result)
    for k, (name, values) in enumerate(zip(result.controllers, data, strict=True), start=1):
        spread = [k + 0.25 * ((i * 0.618_034) % 1.0 - 0.5) for i in range(len(values))]
        axes.scatter(spread, values, s=8, alpha=0.5, color=colours[name], zorder=3)
    axes.set_ylabel("J_overall [-]")
    axes.set_title(f"J per run, {result.scenario.name} ({result.config.runs} runs)")
    axes.grid(axis="y", alpha=0.3)
    figure.savefig(path, dpi=DPI)
    return path


def _trajectory_runs(result: EvaluationResult) -> list[int]:
    return sorted({run.run for run in result.runs if run.trajectory is not None})


def _kept_run(result: EvaluationResult, controller: str, index: int) -> RunResult | None:
    for run in result.runs_of(controller):
        if run.run == index and run.trajectory is not None:
            return run
    return None


def _run_title(result: EvaluationResult, index: int) -> str:
    seed = next(run.seed for run in result.runs if run.run == index)
    return f"run {index} (seed {seed})"


def _empty(path: Path, message: str) -> Path:
    figure = Figure(figsize=(5.0, 2.0))
    figure.text(0.5, 0.5, message, ha="center", va="center")
    figure.savefig(path, dpi=DPI)
    return path


def _trajectory_grid(
    result: EvaluationResult,
    path: Path,
    panels: list[tuple[str, Callable[[Axes, Trajectory, str, str], None]]],
) -> Path:
    """One column per kept run, one row per panel; a cross marks where a collision ended it."""
    indices = _trajectory_runs(result)
    if not indices:
        return _empty(path, "no trajectories kept (trajectory_runs = 0)")
    figure = Figure(figsize=(4.0 * len(indices), 2.8 * len(panels)), layout="constrained")
    grid = figure.subplots(len(panels), len(indices), squeeze=False, sharex="col")
    colours = _colours(result)
    for column, index in enumerate(indices):
        for row, (label, draw) in enumerate(panels):
            axes = grid[row][column]
            for name in result.controllers:
                run = _kept_run(result, name, index)
                if run is None or run.trajectory is None:
                    continue
                draw(axes, run.trajectory, name, colours[name])
                if run.collided:
                    line = axes.get_lines()[-1]
                    axes.plot(line.get_xdata()[-1:], line.get_ydata()[-1:], "x",
                              color=colours[name], markersize=9)
            axes.set_ylabel(label)
            axes.grid(alpha=0.3)
        grid[0][column].set_title(_run_title(result, index))
        grid[-1][column].set_xlabel("t [s]")
    grid[0][0].legend(fontsize="small")
    figure.savefig(path, dpi=DPI)
    return path


def plot_trajectories(result: EvaluationResult, path: Path) -> Path:
    """Vehicle x(t) and pedestrian y(t) of the first runs, one column per run."""
    kerb = result.scenario.zones.road_half_width

    def vehicle_x(axes: Axes, trajectory: Trajectory, name: str, colour: str) -> None:
        axes.plot(trajectory.time, trajectory.vehicle[:, 0], color=colour, label=name)

    def pedestrian_y(axes: Axes, trajectory: Trajectory, name: str, colour: str) -> None:
        axes.axhspan(-kerb, kerb, color="0.85", zorder=0)
        for k in range(trajectory.pedestrians.shape[1]):
            axes.plot(trajectory.time, trajectory.pedestrians[:, k, 1], color=colour,
                      label=name if k == 0 else None)

    return _trajectory_grid(
        result, path, [("vehicle x [m]", vehicle_x), ("pedestrian y [m] (road shaded)",
                                                      pedestrian_y)]
    )


def plot_speed_profiles(result: EvaluationResult, path: Path) -> Path:
    """Vehicle speed and acceleration over time of the first runs, one column per run."""

    def speed(axes: Axes, trajectory: Trajectory, name: str, colour: str) -> None:
        axes.plot(trajectory.time, trajectory.vehicle[:, 1], color=colour, label=name)

    def acceleration(axes: Axes, trajectory: Trajectory, name: str, colour: str) -> None:
        axes.plot(trajectory.time, trajectory.vehicle[:, 2], color=colour, label=name)

    return _trajectory_grid(
        result, path, [("vehicle speed [m/s]", speed), ("vehicle acceleration [m/s^2]",
                                                        acceleration)]
    )


# -- the report ------------------------------------------------------------------------------


def _replay_lines(result: EvaluationResult, runs: list[RunResult]) -> list[str]:
    scenario = result.scenario.name
    return [
        f"- `{run.controller}` run {run.run} ({'collision' if run.collided else 'time limit'}): "
        f"`negotiation run --scenario {scenario} "
        f"--vehicle {run.controller} --seed {run.seed}`"
        for run in runs
    ]


def report_markdown(result: EvaluationResult) -> str:
    """``report.md``: the table, the plots, the data files and how the figures were made."""
    scenario = result.scenario
    config = result.config
    lines = [
        f"# Evaluation: {scenario.name}",
        "",
        scenario.description,
        "",
        table_caption(result),
        "",
        markdown_table(result),
        paired_table(result),
        f"![J per controller]({J_PNG})",
        "",
        f"![Trajectories of the first runs]({TRAJECTORIES_PNG})",
        "",
        f"![Speed profiles of the first runs]({SPEEDS_PNG})",
        "",
        "## Data",
        "",
        f"- [{RUNS_CSV}]({RUNS_CSV}): one row per controller and run.",
        f"- [{SUMMARY_JSON}]({SUMMARY_JSON}): the figures above and the settings.",
        "",
        "## How the figures were made",
        "",
        f"- Seeds: {SEED_CONVENTION}.",
        f"- Interval around mean J ({100 * config.confidence:g}%): {INTERVAL_METHOD}.",
        "- Paired difference: the same interval over the per-episode differences of J of "
        "two controllers (they play the same episode seeds).",
        f"- Compute time: {COMPUTE_TIME_DEFINITION}.",
        f"- Wall time of the evaluation: {result.wall_time:.1f} s.",
    ]
    overrides = {name: scenario.overrides_for(name) for name in result.controllers}
    if any(overrides.values()):
        lines.append(f"- Controller parameters (scenario overrides): `{overrides}`.")
    bad = [
        run
        for name in result.controllers
        for run in [run for run in result.runs_of(name) if run.collided or run.truncated][:5]
    ]
    if bad:
        lines += ["", "## Runs that collided or hit the time limit (up to 5 per controller)", ""]
        lines += _replay_lines(result, bad)
        if any(overrides.values()):
            lines.append("")
            lines.append("(`negotiation run` uses the registered scenario's parameters.)")
    return "\n".join(lines) + "\n"


def write_report(result: EvaluationResult, out_dir: str | Path) -> ReportFiles:
    """Write every output into ``out_dir`` (created if missing)."""
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    table = folder / TABLE_MD
    paired = paired_table(result)
    table.write_text(table_caption(result) + "\n\n" + markdown_table(result)
                     + (f"\n{paired}" if paired else ""))
    report = folder / REPORT_MD
    files = ReportFiles(
        runs_csv=write_runs_csv(result, folder / RUNS_CSV),
        summary_json=write_summary_json(result, folder / SUMMARY_JSON),
        table_md=table,
        j_distribution_png=plot_j_distribution(result, folder / J_PNG),
        trajectories_png=plot_trajectories(result, folder / TRAJECTORIES_PNG),
        speed_profiles_png=plot_speed_profiles(result, folder / SPEEDS_PNG),
        report_md=report,
    )
    report.write_text(report_markdown(result))
    return files
