import csv
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from negotiation.agents.protocol import Seat
from negotiation.agents.simple import CruiseParams, CruiseVehicle
from negotiation.apps.cli import main
from negotiation.experiments.evaluation import (
    EvaluationConfig,
    EvaluationResult,
    episode_seed,
    evaluate,
    paired_differences,
)
from negotiation.experiments.report import markdown_table, paired_table, write_report
from negotiation.experiments.results import RunResult, summarise
from negotiation.experiments.statistics import (
    mean_confidence_interval,
    student_t_cdf,
    student_t_quantile,
)
from negotiation.scenarios.setup import Setup, get_setup

# A second controller for comparisons, reached as module:attribute from the worker processes.
GENTLE = "tests.experiments.test_evaluation:gentle_cruise"


def gentle_cruise(seat: Seat) -> CruiseVehicle:
    return CruiseVehicle(seat.scenario, CruiseParams(target_speed=3.0, gain=2.0))


@pytest.fixture(scope="module")
def crossing() -> Setup:
    return get_setup("crossing")


def test_episode_seeds_are_fixed_and_base_seeds_disjoint() -> None:
    assert [episode_seed(0, i) for i in range(3)] == [episode_seed(0, i) for i in range(3)]
    held_out = {episode_seed(0, i) for i in range(200)}
    training = {episode_seed(1000, i) for i in range(200)}
    assert len(held_out) == 200, "run seeds of one base seed must differ"
    assert not held_out & training, "base seeds 0 and 1000 must not share an episode"


def test_jobs_1_and_jobs_2_play_the_same_episodes(crossing: Setup) -> None:
    config = EvaluationConfig(runs=12, seed=3, chunk_size=5, trajectory_runs=1, progress=False)
    serial = evaluate(crossing, ["cruise", GENTLE], dataclasses.replace(config, jobs=1))
    parallel = evaluate(crossing, ["cruise", GENTLE], dataclasses.replace(config, jobs=2))
    assert [run.outcome() for run in serial.runs] == [run.outcome() for run in parallel.runs]
    assert [(run.controller, run.run) for run in serial.runs] == [
        (name, i) for name in ("cruise", GENTLE) for i in range(12)
    ]
    # paired comparison: both controllers play the same episode seeds
    assert [run.seed for run in serial.runs_of("cruise")] == [
        run.seed for run in serial.runs_of(GENTLE)
    ] == [episode_seed(3, i) for i in range(12)]
    for a, b in zip(serial.summaries, parallel.summaries, strict=True):
        assert (a.j_mean, a.j_ci_low, a.collisions, a.steps) == (
            b.j_mean, b.j_ci_low, b.collisions, b.steps
        )
    kept = [run.run for run in parallel.runs if run.trajectory is not None]
    assert kept == [0, 0], "trajectory_runs=1 keeps run 0 of each controller"


def test_student_t_quantiles_match_the_tables() -> None:
    assert student_t_quantile(0.975, 1) == pytest.approx(12.7062, abs=1e-4)
    assert student_t_quantile(0.975, 4) == pytest.approx(2.7764, abs=1e-4)
    assert student_t_quantile(0.975, 10) == pytest.approx(2.2281, abs=1e-4)
    assert student_t_quantile(0.95, 30) == pytest.approx(1.6973, abs=1e-4)
    assert student_t_quantile(0.975, 99) == pytest.approx(1.9842, abs=1e-4)
    assert student_t_quantile(0.975, 1e6) == pytest.approx(1.95996, abs=1e-4)
    assert student_t_quantile(0.025, 4) == pytest.approx(-2.7764, abs=1e-4)
    assert student_t_cdf(0.0, 7) == pytest.approx(0.5)


def test_confidence_interval_on_known_data() -> None:
    mean, low, high = mean_confidence_interval([1.0, 2.0, 3.0, 4.0, 5.0], 0.95)
    half = 2.776445 * math.sqrt(2.5) / math.sqrt(5)  # t(0.975, 4) s / sqrt(n), s^2 = 2.5
    assert mean == pytest.approx(3.0)
    assert (low, high) == (pytest.approx(3.0 - half, abs=1e-5), pytest.approx(3.0 + half,
                                                                                abs=1e-5))
    assert mean_confidence_interval([4.0, 4.0, 4.0]) == (4.0, 4.0, 4.0)
    single = mean_confidence_interval([2.5])
    assert single[0] == 2.5 and math.isnan(single[1]) and math.isnan(single[2])
    with pytest.raises(ValueError, match="at least one value"):
        mean_confidence_interval([])


def _run(index: int, j: float, step_times: list[float], collided: bool = False) -> RunResult:
    times = np.array(step_times)
    return RunResult(
        controller="c", run=index, seed=index, ttc_min=1.0, total_time=2.0,
        max_abs_acceleration=0.5, min_clearance=0.2 * (index + 1), collided=collided,
        passed=not collided, truncated=False, j_overall=j, fallbacks=index,
        act_time_mean=float(times.mean()), act_time_p99=float(np.percentile(times, 99)),
        step_times=times,
    )


def test_paired_difference_is_the_interval_of_per_episode_differences(
    crossing: Setup,
) -> None:
    # episode difficulty shared by both controllers: a wide spread per controller, a steady
    # difference of 1.0 +- 0.1 between them on the same episodes
    shared = [-1.0, -9.0, -3.0, -15.0, -6.0, -2.0]
    noise = [0.1, -0.1, 0.05, -0.05, 0.0, 0.0]
    a = [dataclasses.replace(_run(i, j, [1e-3]), controller="a") for i, j in enumerate(shared)]
    b = [dataclasses.replace(_run(i, j - 1.0 + e, [1e-3]), controller="b")
         for i, (j, e) in enumerate(zip(shared, noise, strict=True))]
    result = EvaluationResult(
        setup=crossing, controllers=("a", "b"), config=EvaluationConfig(runs=6),
        runs=tuple(a + b), summaries=(summarise("a", a), summarise("b", b)), wall_time=0.0)
    (pair,) = paired_differences(result)
    mean, low, high = mean_confidence_interval(
        [1.0 - e for e in noise], result.config.confidence)
    assert (pair.first, pair.second, pair.runs) == ("a", "b", 6)
    assert (pair.mean, pair.ci_low, pair.ci_high) == pytest.approx((mean, low, high))
    assert pair.excludes_zero
    summary_a, summary_b = result.summaries
    assert summary_a.j_ci_low < summary_b.j_ci_high  # the per-controller intervals overlap
    assert paired_table(result).splitlines()[2].startswith(f"| a - b | {mean:.2f} [")


def test_summary_pools_compute_time_over_all_steps() -> None:
    fast = [1e-3] * 99
    runs = [_run(0, -1.0, fast), _run(1, -3.0, [1e-3] * 98 + [1.0, 1.0], collided=True)]
    summary = summarise("c", runs)
    pooled = np.array(fast + [1e-3] * 98 + [1.0, 1.0])
    assert summary.steps == 199
    assert summary.compute_time_mean == pytest.approx(pooled.mean())
    assert summary.compute_time_p99 == pytest.approx(np.percentile(pooled, 99))
    per_run = np.mean([run.act_time_p99 for run in runs])
    assert summary.compute_time_p99 != pytest.approx(per_run), "p99 is over steps, not runs"
    assert (summary.j_mean, summary.collisions, summary.fallbacks) == (-2.0, 1, 1)
    assert summary.min_clearance == pytest.approx(0.2)


def test_outputs_exist_and_the_table_has_the_paper_layout(
    crossing: Setup, tmp_path: Path
) -> None:
    result = evaluate(crossing, ["cruise", GENTLE],
                      EvaluationConfig(runs=6, jobs=1, trajectory_runs=2, progress=False))
    files = write_report(result, tmp_path / "out")
    for png in (files.j_distribution_png, files.trajectories_png, files.speed_profiles_png):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{png} is not a PNG"
        assert png.stat().st_size > 5_000
    with files.runs_csv.open() as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 12
    assert {"controller", "run", "seed", "ttc_min", "total_time", "max_abs_acceleration",
            "min_clearance", "collided", "passed", "truncated", "j_overall", "fallbacks",
            "act_time_mean", "act_time_p99", "shield_overrides", "shield_emergencies",
            "shield_on_path", "shield_constant_velocity", "shield_worst_case"} == set(rows[0])
    summary = json.loads(files.summary_json.read_text())
    assert summary["scenario"] == "crossing" and summary["runs"] == 6
    assert set(summary["summaries"]) == {"cruise", GENTLE}
    assert {"j_mean", "j_ci_low", "j_ci_high", "compute_time_mean", "compute_time_p99",
            "collisions", "truncations"} <= set(summary["summaries"]["cruise"])
    (pair,) = summary["paired_differences"]
    assert (pair["first"], pair["second"], pair["runs"]) == ("cruise", GENTLE, 6)
    assert paired_table(result) in files.table_md.read_text()
    assert paired_table(result) in files.report_md.read_text()

    table = markdown_table(result).splitlines()
    assert table[0] == f"| | cruise | {GENTLE} |"
    assert table[1] == "|---|---|---|"
    cells = [[cell.strip() for cell in re.split(r"(?<!\\)\|", line)[1:-1]] for line in table]
    labels = [row[0] for row in cells[2:]]
    assert labels[:2] == ["mean J_overall [95% CI]", "average compute time per step [s]"]
    assert {"mean TTC_min [s]", "mean t_tot [s]", "mean \\|a_max\\| [m/s^2]", "collisions",
            "truncations"} <= set(labels)
    cruise = result.summary("cruise")
    assert cells[2][1] == (
        f"{cruise.j_mean:.2f} [{cruise.j_ci_low:.2f}, {cruise.j_ci_high:.2f}]"
    )
    report = files.report_md.read_text()
    for name in ("j_distribution.png", "trajectories.png", "speed_profiles.png", "runs.csv",
                 "summary.json"):
        assert f"({name})" in report, f"report.md does not link {name}"
    assert "\n".join(table) in report


def test_cli_evaluate_prints_the_table_and_writes_the_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results"
    argv = ["evaluate", "--scenario", "crossing", "--controllers", "cruise", "--runs", "4",
            "--seed", "1", "--jobs", "1", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| | cruise |" in printed and "| mean J_overall [95% CI] |" in printed
    assert (out / "report.md").exists() and (out / "runs.csv").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--controllers", "cruise,tank"], "unknown agent 'tank'; known: cruise"),
        (["--scenario", "nowhere"], "unknown scenario 'nowhere'; known scenarios:"),
        (["--runs", "0"], "runs must be an integer >= 1, got 0"),
        (["--runs", "-5"], "runs must be an integer >= 1, got -5"),
        (["--jobs", "0"], "jobs must be an integer >= 1, got 0"),
        (["--controllers", "cruise,cruise"], "controllers given twice: cruise"),
        (["--controllers", ","], "no controllers given"),
    ],
)
def test_bad_evaluate_input_is_a_clear_cli_error(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["evaluate", "--scenario", "crossing", "--controllers", "cruise", "--runs", "2",
            "--out", str(tmp_path), "--quiet"]
    assert main(base + argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("negotiation: error: ")
    assert message in err


def test_record_writes_one_recording_per_controller(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "eval"
    assert main(["evaluate", "--scenario", "crossing", "--controllers", "cruise,rule-based",
                 "--runs", "3", "--jobs", "1", "--quiet", "--out", str(out), "--record"]) == 0
    for controller in ("cruise", "rule-based"):
        assert (out / f"{controller}.rrd").stat().st_size > 1000
    assert "median-J run" in capsys.readouterr().err
