from pathlib import Path

import pytest

import negotiation.experiments.report
from negotiation.apps.cli import main
from negotiation.experiments.result_folder import StagedFolder, atomic_path

EVALUATE = ["evaluate", "--scenario", "crossing", "--controllers", "cruise", "--runs", "2",
            "--jobs", "1", "--trajectories", "1", "--quiet"]


def test_staging_is_beside_the_target_and_commit_moves_it(tmp_path: Path) -> None:
    folder = StagedFolder.open(tmp_path / "out")
    assert folder.staging.parent == tmp_path and folder.staging.name.startswith(".out.staging-")
    (folder.staging / "report.md").write_text("new")
    assert not (tmp_path / "out").exists()
    folder.commit()
    assert (tmp_path / "out" / "report.md").read_text() == "new"
    assert [path.name for path in tmp_path.iterdir()] == ["out"]


def test_forced_commit_replaces_the_whole_earlier_result(tmp_path: Path) -> None:
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "report.md").write_text("old")
    (tmp_path / "out" / "old.rrd").write_text("old recording")
    with pytest.raises(ValueError, match="already holds a result"):
        StagedFolder.open(tmp_path / "out")
    folder = StagedFolder.open(tmp_path / "out", force=True)
    (folder.staging / "report.md").write_text("new")
    folder.commit()
    assert sorted(path.name for path in (tmp_path / "out").iterdir()) == ["report.md"]
    assert (tmp_path / "out" / "report.md").read_text() == "new"
    assert [path.name for path in tmp_path.iterdir()] == ["out"]


def test_an_empty_folder_is_used_without_force(tmp_path: Path) -> None:
    (tmp_path / "out").mkdir()
    folder = StagedFolder.open(tmp_path / "out")
    (folder.staging / "runs.csv").write_text("x")
    folder.commit()
    assert (tmp_path / "out" / "runs.csv").exists()


def test_discard_leaves_the_target_as_it_was(tmp_path: Path) -> None:
    folder = StagedFolder.open(tmp_path / "out")
    (folder.staging / "report.md").write_text("partial")
    folder.discard()
    assert list(tmp_path.iterdir()) == []


def test_atomic_path_replaces_only_on_success(tmp_path: Path) -> None:
    target = tmp_path / "table.md"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as temporary:
        assert temporary.suffix == ".md" and temporary.parent == tmp_path
        temporary.write_text("half")
        raise RuntimeError("disk full")
    assert target.read_text() == "old"
    assert [path.name for path in tmp_path.iterdir()] == ["table.md"]
    with atomic_path(target) as temporary:
        temporary.write_text("new")
    assert target.read_text() == "new"
    assert [path.name for path in tmp_path.iterdir()] == ["table.md"]


def test_a_failure_while_writing_the_report_leaves_no_partial_output(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken_plot(*args: object) -> Path:
        raise RuntimeError("the plot failed")

    # runs.csv, summary.json and table.md are written before the plots
    monkeypatch.setattr(negotiation.experiments.report, "plot_trajectories", broken_plot)
    with pytest.raises(RuntimeError, match="the plot failed"):
        main([*EVALUATE, "--out", str(tmp_path / "results")])
    assert list(tmp_path.iterdir()) == []


def test_an_earlier_result_survives_a_failed_forced_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results"
    assert main([*EVALUATE, "--out", str(out)]) == 0
    before = {path.name: path.read_bytes() for path in out.iterdir()}

    def interrupted(*args: object, **kwargs: object) -> object:
        raise KeyboardInterrupt

    monkeypatch.setattr("negotiation.experiments.evaluation.evaluate", interrupted)
    assert main([*EVALUATE, "--out", str(out), "--force"]) == 130
    assert "nothing written" in capsys.readouterr().err
    assert {path.name: path.read_bytes() for path in out.iterdir()} == before
    assert [path.name for path in tmp_path.iterdir()] == ["results"]
