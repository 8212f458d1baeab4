"""The play session without a window: attempts, saving and replay, and no pygame import."""

import json
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path

import pytest

from negotiation.agents.scripted import load_script
from negotiation.apps.cli import main
from negotiation.apps.play_session import PlaySession
from negotiation.levels.signals import PedestrianDecision

CONTROLLER = "tests.apps.test_play:BrakingVehicle"


def assert_replays(
    argv: list[str], metrics: Mapping[str, object], capsys: pytest.CaptureFixture[str]
) -> None:
    """``negotiation`` with ``argv`` prints ``metrics`` (the compute times aside)."""
    capsys.readouterr()
    assert main(argv) == 0
    replayed = json.loads(capsys.readouterr().out)
    recorded = dict(metrics)
    for run in (replayed, recorded):
        run.pop("compute_time")
    assert replayed == recorded


def test_the_session_module_does_not_import_pygame() -> None:
    code = ("import sys, negotiation.apps.play_session; "
            "print('pygame' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "False"


def test_a_session_plays_saves_and_replays_without_a_window(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    session = PlaySession(CONTROLLER, seed=4, out=tmp_path / "run")
    for key in ("9", "up", "up", "up", "up", "up", "up", "up", "c"):
        session.pedestrian.press(key)
    assert session.pedestrian.decision is PedestrianDecision.CROSS
    while not session.attempt.over:
        session.step()
    saved = session.saved[-1]
    assert saved.finished and saved.metrics is not None
    assert saved.folder == tmp_path / "run"
    assert load_script(saved.inputs).times.shape[0] == len(session.attempt.records)
    assert session.trace().time.shape == (len(session.attempt.records),)
    argv = saved.replay_command.split()[1:]
    assert argv[:4] == ["run", "--scenario", "crossing", "--seed"] and argv[4] == "4"
    assert_replays(argv, saved.metrics, capsys)


def test_restart_numbers_attempts_and_close_saves_the_last(tmp_path: Path) -> None:
    session = PlaySession(CONTROLLER, out=tmp_path / "run")
    session.step()
    session.restart()
    assert session.attempt.number == 2 and session.attempt.env.world.time == 0.0
    session.restart()  # an attempt without a step is not saved and keeps its number
    assert session.attempt.number == 2
    session.step()
    session.step()
    session.close()
    assert [(s.folder.name, s.finished) for s in session.saved] == [
        ("run", False), ("attempt-2", False)]
    assert load_script(session.saved[1].inputs).times.shape[0] == 2


def test_nothing_played_leaves_no_folder(tmp_path: Path) -> None:
    session = PlaySession(CONTROLLER, out=tmp_path / "a" / "run")
    assert (tmp_path / "a" / "run").is_dir()
    session.close()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="no step played yet: nothing to plot"):
        session.trace()
