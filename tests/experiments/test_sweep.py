"""The sensitivity sweep: knobs really change the setup, outputs are written, bad input fails."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from negotiation.agents.mpc.config import MpcConfig
from negotiation.agents.mpc.params import MpcParams
from negotiation.apps.cli import main
from negotiation.env import SharedSpaceEnv
from negotiation.experiments.executors import RayExecutor
from negotiation.experiments.sweep import KNOBS, SweepConfig, knob, parse_knob, sweep, write_sweep
from negotiation.scenarios import InitialStateDistribution, get_scenario
from negotiation.scenarios.setup import Setup, get_setup
from tests.experiments.test_executors import ray_address  # noqa: F401  (the CI cluster's address)


def with_intention_noise(std: float) -> SharedSpaceEnv:
    scenario = get_scenario("crossing")
    initial = dataclasses.replace(scenario.initial, intention_noise_std=std)
    return SharedSpaceEnv(dataclasses.replace(scenario, initial=initial))


def test_intention_noise_changes_only_the_signalled_intention() -> None:
    clean, noisy = with_intention_noise(0.0), with_intention_noise(0.05)
    differences = []
    for seed in range(400):
        clean.reset(seed=seed)
        noisy.reset(seed=seed)
        a, b = clean.initial_state, noisy.initial_state
        assert np.array_equal(a.positions, b.positions)
        assert np.array_equal(a.crossing_intent, b.crossing_intent)
        assert np.array_equal(a.constant_speed, b.constant_speed)
        assert 0.0 <= b.intentions[0] <= 1.0
        differences.append(b.intentions[0] - a.intentions[0])
    spread = np.array(differences)
    assert np.count_nonzero(spread) > 350  # nearly every episode's signal moved
    assert 0.04 < spread.std() < 0.055  # about the std (clipping at 0 and 1 trims a little)


def test_intention_noise_off_by_default_and_seeded() -> None:
    assert InitialStateDistribution().intention_noise_std == 0.0
    first, second = with_intention_noise(0.2), with_intention_noise(0.2)
    first.reset(seed=7)
    second.reset(seed=7)
    assert np.array_equal(first.initial_state.intentions, second.initial_state.intentions)


def test_bad_intention_noise_is_rejected() -> None:
    with pytest.raises(ValueError, match="intention_noise_std"):
        InitialStateDistribution(intention_noise_std=-0.1)
    with pytest.raises(ValueError, match="intention_noise_std"):
        InitialStateDistribution(intention_noise_std=1.5)


def test_knobs_change_the_side_they_name() -> None:
    base = get_setup("paper-sfm")

    def mpc(setup: Setup, name: str) -> MpcParams:
        return setup.config_as(name, MpcConfig).params

    speed = knob("v_ped_ref").apply(base, 1.8)
    assert speed.scenario.initial.pedestrian_speed_mean == 1.8  # the simulated walkers
    assert mpc(speed, "explicit-mpc").ped_v_ref == 1.8  # and the MPCs' model
    assert mpc(speed, "implicit-mpc").w_acc == mpc(base, "implicit-mpc").w_acc  # tuned weights kept
    character = knob("ped_character").apply(base, 3.0)
    assert character.scenario.initial == base.scenario.initial
    assert character.pedestrian_model == base.pedestrian_model
    assert mpc(character, "implicit-mpc").ped_character == 3.0
    share = knob("constant_speed_share").apply(base, 0.5)
    assert share.pedestrian_model == "mixed"
    assert share.scenario.initial.constant_speed_probability == 0.5
    assert share.configs == base.configs  # the world only
    noise = knob("observation_noise").apply(base, 0.1).scenario
    assert noise.observation_noise.position_std == noise.observation_noise.velocity_std == 0.1
    assert [item.base_value(base) in item.levels for item in KNOBS] == [True] * len(KNOBS)


def test_small_sweep_writes_its_outputs_and_a_point_changes_the_episodes(tmp_path: Path) -> None:
    knobs = [knob("constant_speed_share", [0.0, 1.0]), knob("d_min", [2.5, 4.0])]
    result = sweep(get_setup("paper-sfm"), ["rule-based"], knobs,
                   SweepConfig(runs=4, jobs=1, progress=False))
    assert result.evaluations == 3  # the base point is shared by both knobs
    base, walkers = result.of("constant_speed_share")
    assert base.is_base and not walkers.is_base
    assert walkers.result.setup.pedestrian_model == "mixed"
    outcomes = [[run.outcome() for run in point.result.runs] for point in (base, walkers)]
    assert outcomes[0] != outcomes[1]  # constant-speed walkers change the episodes
    near, far = result.of("d_min")  # an MPC-only knob leaves the rule-based controller alone
    assert [r.outcome() for r in near.result.runs] == [r.outcome() for r in far.result.runs]
    files = write_sweep(result, tmp_path, "negotiation sweep ...")
    with files.points_csv.open() as handle:
        rows = list(csv.DictReader(handle))
    assert [(row["knob"], row["value"]) for row in rows] == [
        ("constant_speed_share", "0.0"), ("constant_speed_share", "1.0"),
        ("d_min", "2.5"), ("d_min", "4.0")]
    assert rows[0]["j_mean"] == rows[2]["j_mean"] and rows[0]["is_base"] == "True"
    report = files.report_md.read_text()
    assert "## d_min [m] — changes: controllers' model" in report
    assert "negotiation sweep ..." in report
    assert [path.name for path in files.pngs] == [
        "sweep-overview.png", "sweep-constant_speed_share.png", "sweep-d_min.png"]
    assert all(path.stat().st_size > 1000 for path in files.pngs)


def test_sweep_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sweep"
    code = main(["sweep", "--controllers", "rule-based,explicit-mpc", "--runs", "2",
                 "--jobs", "1", "--knob", "intention_noise=0,0.5", "--out", str(out),
                 "--quiet"])
    assert code == 0
    assert "sweep on paper-sfm: 2 points x 2 controllers x 2 runs" in capsys.readouterr().out
    names = {path.name for path in out.iterdir()}
    assert {"points.csv", "paired.csv", "report.md", "sweep-overview.png",
            "sweep-intention_noise.png"} <= names
    assert "sweep-advantage.png" not in names  # it needs both MPCs
    assert "--knob intention_noise=0,0.5 --runs 2" in (out / "report.md").read_text()


def test_bad_knobs_are_rejected(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError, match="unknown sweep knob 'speed'; known: ped_character"):
        parse_knob("speed")
    with pytest.raises(ValueError, match="levels must be numbers"):
        parse_knob("d_min=2,wide")
    with pytest.raises(ValueError, match="levels given twice"):
        parse_knob("d_min=2,2")
    with pytest.raises(SystemExit):
        main(["sweep", "--runs", "1"])
    assert "argument --runs: must be an integer >= 2, got 1" in capsys.readouterr().err


def test_a_sweep_on_the_ray_cluster_equals_the_local_one(request: pytest.FixtureRequest) -> None:
    address = request.getfixturevalue("ray_address")  # skipped without a cluster, fails on CI
    knobs = [knob("intention_noise", [0.0, 0.5])]
    config = SweepConfig(runs=4, jobs=1, progress=False)
    local = sweep(get_setup("paper-sfm"), ["rule-based"], knobs, config)
    with RayExecutor(address) as executor:
        remote = sweep(get_setup("paper-sfm"), ["rule-based"], knobs, config,
                       executor=executor)
    assert [[run.outcome() for run in point.result.runs] for point in remote.points] == [
        [run.outcome() for run in point.result.runs] for point in local.points]
