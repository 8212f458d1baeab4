"""A user's mistakes, run as a user runs them: the command in a subprocess.

Each mistake ends with exit status 2 and one line on stderr naming the value and what is
allowed; no Python traceback and no partial output are left behind.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from negotiation.apps.cli_errors import BROKEN_PIPE, USAGE_ERROR

NO_DISPLAY = {key: value for key, value in os.environ.items()
              if key not in ("DISPLAY", "WAYLAND_DISPLAY")}


def negotiation(*argv: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """``negotiation ARGV`` in ``cwd`` without a display and without standard input."""
    return subprocess.run([sys.executable, "-m", "negotiation.apps.cli", *argv], cwd=cwd,
                          env=NO_DISPLAY, capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def assert_user_error(process: subprocess.CompletedProcess[str], message: str) -> None:
    assert process.returncode == USAGE_ERROR, process.stderr
    assert "Traceback" not in process.stderr
    lines = process.stderr.splitlines()
    assert len(lines) == 1, f"expected one line, got:\n{process.stderr}"
    assert lines[0].startswith("negotiation"), lines[0]
    assert ": error: " in lines[0]
    assert message in lines[0]
    assert process.stdout == ""


def files_in(folder: Path) -> list[str]:
    return sorted(str(path.relative_to(folder)) for path in folder.rglob("*"))


TIMELINE_AS_TABLE = "[timeline]\nt = 0.0\nvelocity = [0.0, 1.4]\nintention = 0.9\n"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--vehicle", "os:getcwd"],
         "'os:getcwd' is not an agent factory: it cannot be called with one argument"),
        (["run", "--pedestrian", "operator:not_"],
         "'operator:not_' built a bool, not an agent: it has no reset() and no act() method"),
        (["run", "--vehicle", "operator:neg"],
         "'operator:neg' is not an agent factory: calling it as factory(seat) failed: bad "
         "operand type for unary -: 'Seat'"),
        (["run", "--pedestrian", "scripted:walk.toml"],
         "walk.toml: 'timeline' must be an array of tables, one [[timeline]] header per "
         "entry; got a single table [timeline]"),
        (["run", "--pedestrian", "scripted:"],
         "'scripted:' names no file; give scripted:PATH"),
        (["run", "--pedestrian", "replay:  "], "'replay:  ' names no file"),
        (["run", "--rrd", "recordings"],
         "--rrd 'recordings' is a folder; give a file path such as 'recordings/out.rrd'"),
        (["run", "--rrd", "walk.toml/out.rrd"], "--rrd 'walk.toml/out.rrd':"),
        (["bench", "env", "--steps", "0"], "argument --steps: must be an integer >= 10, got 0"),
        (["bench", "pedestrians", "--steps", "five"],
         "argument --steps: must be an integer, got 'five'"),
        (["run", "--seed", "-1"], "argument --seed: must be an integer >= 0, got -1"),
        (["evaluate", "--seed", "-1"], "argument --seed: must be an integer >= 0, got -1"),
        (["tune", "--controller", "cruise", "--seed", "-1"],
         "argument --seed: must be an integer >= 0, got -1"),
        (["play", "--controller", "cruise", "--seed", "-1"],
         "argument --seed: must be an integer >= 0, got -1"),
        (["run", "--spawn"],
         "--spawn needs a display for the Rerun viewer, but DISPLAY and WAYLAND_DISPLAY are "
         "unset"),
    ],
)
def test_a_mistake_is_one_line_without_traceback_or_output(
    argv: list[str], message: str, tmp_path: Path
) -> None:
    (tmp_path / "walk.toml").write_text(TIMELINE_AS_TABLE)
    (tmp_path / "recordings").mkdir()
    before = files_in(tmp_path)
    assert_user_error(negotiation(*argv, cwd=tmp_path), message)
    assert files_in(tmp_path) == before, "the command left output behind"


def test_spawn_without_a_display_fails_within_seconds_and_suggests_rrd(tmp_path: Path) -> None:
    started = time.monotonic()
    process = negotiation("run", "--spawn", cwd=tmp_path, timeout=60)
    elapsed = time.monotonic() - started
    assert_user_error(process, "write a recording instead with --rrd out.rrd")
    assert elapsed < 30, f"--spawn took {elapsed:.1f} s to fail"


def test_output_into_a_closed_pipe_ends_quietly(tmp_path: Path) -> None:
    # like `negotiation run | head -n 0`: the reader is gone before anything is written
    process = subprocess.Popen([sys.executable, "-m", "negotiation.apps.cli", "run", "--seed", "0"],
                               cwd=tmp_path, env=NO_DISPLAY, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
    assert process.stdout is not None and process.stderr is not None
    process.stdout.close()
    err = process.stderr.read().decode()
    process.stderr.close()
    assert process.wait(timeout=120) == BROKEN_PIPE
    assert err == "", err


def test_output_piped_into_head(tmp_path: Path) -> None:
    command = f"{sys.executable} -m negotiation.apps.cli bench env --steps 10 | head -n 1"
    process = subprocess.run(["bash", "-c", command], cwd=tmp_path, env=NO_DISPLAY,
                             capture_output=True, text=True, timeout=120)
    assert process.returncode == 0
    assert process.stdout.startswith("env.step without recording")
    assert "Traceback" not in process.stderr and "BrokenPipe" not in process.stderr


EVALUATE = ["evaluate", "--scenario", "crossing", "--controllers", "cruise", "--runs", "2",
            "--jobs", "1", "--trajectories", "1", "--quiet"]


def test_evaluate_refuses_an_unwritable_out_before_playing(tmp_path: Path) -> None:
    (tmp_path / "a-file").write_text("not a folder")
    started = time.monotonic()
    process = negotiation(*EVALUATE, "--runs", "100000", "--out", "a-file/results",
                          cwd=tmp_path)
    assert_user_error(process, "--out 'a-file/results' is not writable")
    assert time.monotonic() - started < 30, "episodes were played before the check"
    assert files_in(tmp_path) == ["a-file"]


def test_evaluate_refuses_an_out_that_is_a_file(tmp_path: Path) -> None:
    (tmp_path / "a-file").write_text("not a folder")
    assert_user_error(negotiation(*EVALUATE, "--out", "a-file", cwd=tmp_path),
                      "--out 'a-file' is a file; give a folder")


def test_evaluate_never_silently_overwrites_an_earlier_result(tmp_path: Path) -> None:
    first = negotiation(*EVALUATE, "--record", "--out", "results", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    report = (tmp_path / "results" / "report.md").read_text()
    assert (tmp_path / "results" / "cruise.rrd").exists()

    again = negotiation(*EVALUATE, "--seed", "7", "--out", "results", cwd=tmp_path)
    assert_user_error(again, "--out 'results' already holds a result; give another folder, "
                             "or --force to replace it")
    assert (tmp_path / "results" / "report.md").read_text() == report

    forced = negotiation(*EVALUATE, "--seed", "7", "--out", "results", "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert "base seed 7" in (tmp_path / "results" / "report.md").read_text()
    # the old recording does not sit beside a report it does not belong to
    assert not (tmp_path / "results" / "cruise.rrd").exists()
    outputs = ["j_distribution.png", "report.md", "runs.csv", "speed_profiles.png",
               "summary.json", "table.md", "trajectories.png"]
    # nothing else: no staging folder, no temporary file, no earlier recording
    assert files_in(tmp_path) == sorted(["results", *(f"results/{name}" for name in outputs)])


def test_evaluate_refuses_a_folder_with_other_content_even_with_force(tmp_path: Path) -> None:
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    process = negotiation(*EVALUATE, "--out", "mine", "--force", cwd=tmp_path)
    assert_user_error(process, "--out 'mine' is a folder with other content, not an earlier "
                               "result")
    assert files_in(tmp_path) == ["mine", "mine/notes.txt"]


def test_evaluate_python_api_rejects_a_string_of_controllers() -> None:
    from negotiation.experiments.evaluation import evaluate
    from negotiation.scenarios import get_scenario
    from negotiation.scenarios.setup import get_setup

    with pytest.raises(TypeError, match=r"controllers must be a list of names, e.g. "
                                        r"\['rule-based'\], not the string 'rule-based'"):
        evaluate(get_setup("crossing"), "rule-based")
    with pytest.raises(TypeError, match=r"setup must be a Setup \(negotiation.scenarios.setup."
                                        r"get_setup\('crossing'\)\), got str 'crossing'"):
        evaluate("crossing", ["cruise"])
    with pytest.raises(TypeError, match=r"setup must be a Setup \(negotiation.scenarios.setup."
                                        r"get_setup\(name\); a Scenario alone is "
                                        r"Setup\(scenario\)\), got Scenario"):
        evaluate(get_scenario("crossing"), ["cruise"])


def _default_sigint() -> None:
    """In the child: SIGINT as a terminal's Ctrl-C finds it.

    A suite started as a background job of a non-interactive shell inherits SIGINT
    ignored, and Python then installs no KeyboardInterrupt handler in the CLI either.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_during_evaluate_leaves_no_partial_output(tmp_path: Path) -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "negotiation.apps.cli", *EVALUATE, "--runs", "100000", "--out",
         "results"], cwd=tmp_path, env=NO_DISPLAY, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
        preexec_fn=_default_sigint)
    try:
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob(".results.staging-*")) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert list(tmp_path.glob(".results.staging-*")), "evaluate made no staging folder"
        time.sleep(1.0)  # episodes are being played
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 130, err
    assert "Traceback" not in err
    assert err.strip() == "negotiation: interrupted; nothing written, 'results' is as it was"
    assert out == ""
    assert files_in(tmp_path) == []


def test_play_that_plays_nothing_leaves_no_folder(tmp_path: Path) -> None:
    env = {**NO_DISPLAY, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
    # the CLI starts paused, so a session with a time limit plays nothing
    process = subprocess.run(
        [sys.executable, "-m", "negotiation.apps.cli", "play", "--controller", "cruise", "--out",
         "runs/mine", "--max-seconds", "0.3", "--speed-factor", "30"], cwd=tmp_path, env=env,
        capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert process.returncode == 0, process.stderr
    assert "nothing played" in process.stdout
    assert "Traceback" not in process.stderr
    assert files_in(tmp_path) == []
