import json
from pathlib import Path

import pytest

from negotiation.apps.cli import main


def test_help_lists_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "run" in out and "bench" in out


def test_run_prints_the_episode_metrics(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--scenario", "crossing", "--seed", "0", "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert {"ttc_min", "total_time", "max_abs_acceleration", "j_overall", "collided"} <= set(
        metrics
    )


def test_run_writes_a_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "out.rrd"
    assert main(["run", "--seed", "1", "--rrd", str(path)]) == 0
    assert path.stat().st_size > 1000
    assert f"recording written to {path}" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--scenario", "nowhere"], "unknown scenario 'nowhere'; known scenarios:"),
        (["run", "--vehicle", "tank"], "unknown agent 'tank'; known: cruise"),
        (["run", "--pedestrian", "no_such_module:Policy"],
         "cannot import module 'no_such_module' of 'no_such_module:Policy'"),
        (["run", "--pedestrian", "json:NoSuchPolicy"], "module 'json' has no attribute"),
        (["run", "--pedestrians", "0"], "n_pedestrians must be an integer >= 1, got 0"),
    ],
)
def test_bad_input_is_a_clear_cli_error(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("negotiation: error: ")
    assert message in err


def test_bench_env_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "env", "--steps", "200", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [row["n_pedestrians"] for row in rows] == [1, 20]
    assert all(row["median_us"] > 0 for row in rows)


def test_bench_pedestrians_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "pedestrians", "--steps", "200", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [(row["what"], row["n_pedestrians"], row["target_us"]) for row in rows] == [
        ("sfm_step", 1, None),
        ("sfm_step", 50, 100.0),
        ("vectorised_step (numpy)", 50, None),
        ("predict_positions (30 steps)", 1, 100.0),
    ]
    assert all(row["median_us"] > 0 for row in rows)
