"""Outputs of an evaluation: per-run CSV, summary JSON, Markdown tables, PNG plots, report.

The Markdown table is laid out like the paper's Tables I and II: one column per controller,
rows ``mean J_overall [95% CI]`` and ``average compute time per step [s]``, then extras.
The plots are drawn by ``negotiation.experiments.plots``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from negotiation.experiments.evaluation import EvaluationResult, paired_differences
from negotiation.experiments.fleet import per_vehicle
from negotiation.experiments.plots import (
    plot_j_distribution,
    plot_speed_profiles,
    plot_trajectories,
)
from negotiation.experiments.result_folder import atomic_path
from negotiation.experiments.results import ControllerSummary, RunResult
from negotiation.scenarios.setup import as_code, plain
from negotiation.seeding import SEED_CONVENTION

RUNS_CSV = "runs.csv"
SUMMARY_JSON = "summary.json"
TABLE_MD = "table.md"
REPORT_MD = "report.md"
J_PNG = "j_distribution.png"
TRAJECTORIES_PNG = "trajectories.png"
SPEEDS_PNG = "speed_profiles.png"

INTERVAL_METHOD = "two-sided Student-t interval: mean ± t(1 - a/2, n - 1) s / sqrt(n)"
COMPUTE_TIME_DEFINITION = (
    "wall time of the vehicle controller's act() per step [s], pooled over every step of "
    "every run of that controller; mean and 99th percentile (linear interpolation) of those. "
    "One-off costs are excluded: each worker task first plays one untimed warm-up act "
    "(numba kernels loaded or compiled, CasADi's first solve)"
)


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
    """One row per controller and run (see ``RunResult.row``), then each vehicle's rows."""
    rows = [run.row() for run in (*result.runs, *result.vehicle_runs)]
    with atomic_path(path) as temporary, temporary.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def summary_document(result: EvaluationResult) -> dict[str, object]:
    """The summary as plain data: settings, definitions and one entry per controller."""
    setup = result.setup
    config = result.config
    return {
        "scenario": setup.name,
        "pedestrian_model": setup.pedestrian_model,
        "n_pedestrians": setup.scenario.n_pedestrians,
        "controllers": list(result.controllers),
        "controller_parameters": {
            name: plain(setup.config_for(name)) for name in result.controllers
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
    } | vehicle_document(result)


def vehicle_document(result: EvaluationResult) -> dict[str, object]:
    """Several vehicles: each vehicle's summary under ``vehicles``; empty with one."""
    if not result.vehicle_summaries:
        return {}
    return {"vehicles": {summary.controller: summary.as_dict()
                         for summary in result.vehicle_summaries}}


def write_summary_json(result: EvaluationResult, path: Path) -> Path:
    """``summary_document`` as indented JSON."""
    _write_text(path, json.dumps(summary_document(result), indent=2) + "\n")
    return path


def _write_text(path: Path, text: str) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(text)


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


def vehicle_table(result: EvaluationResult) -> str:
    """Several vehicles: the table of each vehicle's own figures; empty with one vehicle."""
    vehicles = per_vehicle(result)
    if vehicles is None:
        return ""
    return ("Each vehicle on its own (its TTC, clearance, |a_max|, collisions, time to pass "
            "every pedestrian and J):\n\n" + markdown_table(vehicles))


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
    setup = result.setup
    return (
        f"Scenario `{setup.name}` (pedestrians: `{setup.pedestrian_model}` "
        f"x{setup.scenario.n_pedestrians}): {result.config.runs} runs per controller, base seed "
        f"{result.config.seed}, the same episodes for every controller."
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
        *([vehicle_table(result)] if result.vehicle_summaries else []),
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
        f"- Compute time: {COMPUTE_TIME_DEFINITION}; the longest warm-up act: "
        + ", ".join(f"{s.controller} {_seconds(s.warmup_time_max)} s" for s in result.summaries)
        + ".",
        "- Higher J is better: J = k1 TTC_min - k2 t_tot - k3 |a_max| - penalty x collided.",
        f"- Wall time of the evaluation: {result.wall_time:.1f} s.",
    ]
    configs = {name: result.setup.config_for(name) for name in result.controllers}
    tuned = {name: as_code(config) for name, config in configs.items() if config is not None}
    if tuned:
        lines.append(f"- Controller parameters (the set-up's): `{tuned}`.")
    bad = [
        run
        for name in result.controllers
        for run in [run for run in result.runs_of(name) if run.collided or run.truncated][:5]
    ]
    if bad:
        lines += ["", "## Runs that collided or hit the time limit (up to 5 per controller)", ""]
        lines += _replay_lines(result, bad)
        if tuned:
            lines.append("")
            lines.append("(`negotiation run` uses the registered set-up's parameters.)")
    return "\n".join(lines) + "\n"


def write_report(result: EvaluationResult, out_dir: str | Path) -> ReportFiles:
    """Write every output into ``out_dir`` (created if missing).

    Each file is written under a temporary name and renamed into place when complete
    (``atomic_path``), ``report.md`` last; ``negotiation evaluate`` in addition stages the
    whole folder (``negotiation.experiments.result_folder``).
    """
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    table = folder / TABLE_MD
    paired = paired_table(result)
    vehicles = vehicle_table(result)
    _write_text(table, table_caption(result) + "\n\n" + markdown_table(result)
                + (f"\n{vehicles}" if vehicles else "") + (f"\n{paired}" if paired else ""))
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
    _write_text(report, report_markdown(result))
    return files
