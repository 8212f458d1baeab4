"""Evaluations of a scene with several vehicles report every vehicle's own figures."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from negotiation.apps.cli import main
from negotiation.experiments.evaluation import EvaluationConfig, evaluate
from negotiation.experiments.fleet import per_vehicle, vehicle_label
from negotiation.experiments.report import vehicle_table, write_report
from negotiation.experiments.stress import StressConfig, stress
from negotiation.scenarios.setup import get_setup

VEHICLES = ("vehicle_0", "vehicle_1")


def test_a_two_vehicle_evaluation_has_the_episodes_and_each_vehicles_runs(
    tmp_path: Path,
) -> None:
    result = evaluate(get_setup("two-way"), ["cruise", "rule-based"],
                      EvaluationConfig(runs=3, jobs=1, chunk_size=2, progress=False))
    assert result.controllers == ("cruise", "rule-based")
    assert [(run.controller, run.run) for run in result.runs] == [
        (name, i) for name in ("cruise", "rule-based") for i in range(3)]
    labels = [vehicle_label(name, vehicle) for name in ("cruise", "rule-based")
              for vehicle in VEHICLES]
    assert labels[0] == "cruise [vehicle_0]"
    assert [summary.controller for summary in result.vehicle_summaries] == labels
    assert [(run.controller, run.run) for run in result.vehicle_runs] == [
        (label, i) for label in labels for i in range(3)]
    for name in ("cruise", "rule-based"):
        episodes = result.runs_of(name)
        for vehicle in VEHICLES:
            own = [run for run in result.vehicle_runs
                   if run.controller == vehicle_label(name, vehicle)]
            assert [run.seed for run in own] == [run.seed for run in episodes]
            # the episode collides if a vehicle does; its TTC is the least of the vehicles'
            for episode, part in zip(episodes, own, strict=True):
                assert part.ttc_min >= episode.ttc_min
                assert not part.collided or episode.collided
    view = per_vehicle(result)
    assert view is not None and view.controllers == tuple(labels)

    files = write_report(result, tmp_path / "out")
    with files.runs_csv.open() as stream:
        rows = list(csv.DictReader(stream))
    assert [row["controller"] for row in rows] == (
        ["cruise"] * 3 + ["rule-based"] * 3 + [label for label in labels for _ in range(3)])
    summary = json.loads(files.summary_json.read_text())
    assert set(summary["summaries"]) == {"cruise", "rule-based"}
    assert set(summary["vehicles"]) == set(labels)
    table = vehicle_table(result)
    assert table.startswith("Each vehicle on its own")
    assert f"| | {' | '.join(labels)} |" in table
    assert table in files.report_md.read_text() and table in files.table_md.read_text()


def test_one_vehicle_has_no_vehicle_rows(tmp_path: Path) -> None:
    result = evaluate(get_setup("crossing"), ["cruise"],
                      EvaluationConfig(runs=2, jobs=1, progress=False))
    assert result.vehicle_runs == () and result.vehicle_summaries == ()
    assert per_vehicle(result) is None and vehicle_table(result) == ""
    files = write_report(result, tmp_path / "out")
    assert "vehicles" not in json.loads(files.summary_json.read_text())
    assert "Each vehicle on its own" not in files.report_md.read_text()


def test_cli_evaluate_two_way_reports_both_vehicles_and_no_collision(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "two-way"
    assert main(["evaluate", "--scenario", "two-way", "--controllers", "explicit-mpc",
                 "--runs", "3", "--jobs", "1", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "| | explicit-mpc [vehicle_0] | explicit-mpc [vehicle_1] |" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["summaries"]["explicit-mpc"]["collisions"] == 0
    for vehicle in VEHICLES:
        assert summary["vehicles"][f"explicit-mpc [{vehicle}]"]["collisions"] == 0


def test_stress_refuses_a_scene_with_several_vehicles() -> None:
    with pytest.raises(ValueError, match="the stress walkers attack one vehicle; scenario "
                                         "'two-way' has 2 vehicles"):
        stress(get_setup("two-way"), ["cruise"], StressConfig(runs=1, jobs=1))
