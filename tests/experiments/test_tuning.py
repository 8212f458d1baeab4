import contextlib
import dataclasses
import os
import re
import subprocess
import sys
import uuid
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from negotiation.agents.mpc.config import MpcConfig
from negotiation.agents.simple import CruiseParams
from negotiation.apps.cli import main
from negotiation.experiments.evaluation import episode_seed
from negotiation.experiments.stress import unshielded
from negotiation.experiments.tuning import (
    AVOIDABLE_CONSTRAINT,
    TuningConfig,
    default_storage,
    finished_trials,
    hide_password,
    open_storage,
    open_study,
    trial_setup,
    tune,
)
from negotiation.scenarios.setup import Setup, get_setup
from tests.postgres_server import PostgresUnavailable, private_server

POSTGRES_ENV = "NEGOTIATION_TEST_POSTGRES_URL"

optuna.logging.set_verbosity(optuna.logging.WARNING)


@pytest.fixture(scope="module")
def crossing() -> Setup:
    return get_setup("crossing")


def small(**changes: object) -> TuningConfig:
    settings: dict[str, object] = {
        "trials": 4, "train_runs": 4, "holdout_runs": 3, "jobs": 1, "progress": False,
        "stress_runs": 0,  # the safety constraint has its own test
    }
    return TuningConfig(**(settings | changes))  # type: ignore[arg-type]


def test_tuning_with_the_default_sqlite_storage(
    crossing: Setup, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = tune(crossing, "cruise", small())
    assert (tmp_path / "results" / "tuning" / "cruise-crossing.db").exists()
    assert result.storage == default_storage("cruise", "crossing")
    assert (result.finished_trials, result.trials_run) == (4, 4)
    assert set(result.best_params) == {"gain"}
    assert 0.1 <= result.best_params["gain"] <= 5.0
    # held-out: base seed 0, disjoint from the training base seed 1000
    assert result.train_seed == 1000
    held_out = [run.seed for run in result.holdout.runs]
    assert held_out == [episode_seed(0, i) for i in range(3)]
    assert not set(held_out) & {episode_seed(1000, i) for i in range(4)}
    tuned = result.holdout.setup.config_as("cruise", CruiseParams)
    assert {"gain": tuned.gain} == result.best_params
    assert dataclasses.replace(tuned, gain=CruiseParams().gain) == CruiseParams()
    snippet = result.configs_snippet()
    assert eval(snippet.removeprefix("configs="), {"CruiseParams": CruiseParams}) == {
        "cruise": tuned
    }
    # the same call again finds the study complete and runs no trial
    again = tune(crossing, "cruise", small())
    assert (again.finished_trials, again.trials_run) == (4, 0)
    assert again.best_params == result.best_params


def test_interrupted_tuning_resumes_without_losing_trials(
    crossing: Setup, tmp_path: Path
) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"

    def interrupt_after_two(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        if finished_trials(study) >= 2:
            raise KeyboardInterrupt

    config = small(trials=5, storage=storage, study_name="resume")
    with pytest.raises(KeyboardInterrupt):
        tune(crossing, "cruise", config, callbacks=[interrupt_after_two])
    study = optuna.load_study(study_name="resume", storage=storage)
    first = [trial.params for trial in study.get_trials(states=(TrialState.COMPLETE,))]
    assert len(first) == 2

    result = tune(crossing, "cruise", config)
    assert (result.finished_trials, result.trials_run) == (5, 3)
    study = optuna.load_study(study_name="resume", storage=storage)
    complete = study.get_trials(states=(TrialState.COMPLETE,))
    assert [trial.params for trial in complete[:2]] == first
    assert len({trial.params["gain"] for trial in complete}) == 5, "resume replayed a trial"


def test_a_trial_with_an_avoidable_stress_collision_is_infeasible(
    crossing: Setup, tmp_path: Path
) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    # without the env's shield the cruise vehicle runs over adversaries it could have spared
    with pytest.raises(ValueError, match="has no feasible trial: every finished trial had "
                                         "avoidable stress collisions"):
        tune(unshielded(crossing), "cruise",
             small(trials=2, storage=storage, study_name="off", stress_runs=1))
    for trial in optuna.load_study(study_name="off", storage=storage).get_trials(
            states=(TrialState.COMPLETE,)):
        avoidable = trial.user_attrs["avoidable_stress_collisions"]
        assert avoidable > 0 and trial.constraints[AVOIDABLE_CONSTRAINT] == avoidable
    result = tune(crossing, "cruise",
                  small(trials=2, storage=storage, study_name="on", stress_runs=1))
    best = optuna.load_study(study_name="on", storage=storage).trials[result.best_trial]
    assert best.constraints[AVOIDABLE_CONSTRAINT] == 0.0
    assert best.user_attrs["stress_collisions"] >= 0


def test_a_study_of_other_training_seeds_is_refused(crossing: Setup, tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    tune(crossing, "cruise", small(trials=1, storage=storage))
    with pytest.raises(ValueError, match="was made with train_seed=1000, not 1001"):
        tune(crossing, "cruise", small(trials=1, storage=storage, seed=1))


def test_a_study_of_another_setup_content_is_refused(crossing: Setup, tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    tune(crossing, "cruise", small(trials=1, storage=storage))
    # the searched parameter's own starting value is not part of the study's identity
    tune(crossing.with_values("cruise", {"gain": 2.0}), "cruise",
         small(trials=1, storage=storage))
    slower = dataclasses.replace(crossing.scenario.initial, vehicle_speed_mean=5.0)
    other_world = dataclasses.replace(
        crossing, scenario=dataclasses.replace(crossing.scenario, initial=slower))
    other_gains = crossing.with_values("cruise", {"target_speed": 5.0})
    for other in (other_world, other_gains):
        assert other.name == crossing.name and other.digest() != crossing.digest()
        with pytest.raises(ValueError, match="was made with setup_digest='[0-9a-f]{16}', not"):
            tune(other, "cruise", small(trials=1, storage=storage))


def test_a_trial_starts_from_the_setups_mpc_config() -> None:
    mixed = get_setup("paper-mixed")
    shipped = mixed.config_as("explicit-mpc", MpcConfig)
    assert shipped.params.comfort_relaxation == (-3.5,)
    weights = {"w_acc": 1.0, "w_speed": 0.1, "w_dist": 50.0}
    for bound, steps in ((-2.0, (-3.5,)), (-3.5, ()), (-4.0, ())):
        trial = trial_setup(mixed, "explicit-mpc", weights | {"a_comfort": bound})
        config = trial.config_as("explicit-mpc", MpcConfig)
        # only the searched fields change, and a relaxation step that relaxes nothing
        assert (config.params.a_comfort, config.params.comfort_relaxation) == (bound, steps)
        assert config == dataclasses.replace(shipped, params=dataclasses.replace(
            shipped.params, a_comfort=bound, comfort_relaxation=steps, **weights))
        assert trial.config_for("implicit-mpc") == mixed.config_for("implicit-mpc")
    # without a comfort bound among the values the set-up's steps stay
    kept = trial_setup(mixed, "explicit-mpc", weights).config_as("explicit-mpc", MpcConfig)
    assert kept.params.comfort_relaxation == (-3.5,) and kept.params.w_dist == 50.0


def test_a_study_of_another_comfort_relaxation_is_refused(tmp_path: Path) -> None:
    # the space's low a_comfort (-4.5) drops every step, its high one (-1.5) keeps them: the
    # study records the set-up at both ends
    mixed = get_setup("paper-mixed")
    config = small(storage=f"sqlite:///{tmp_path / 'study.db'}")
    study, _ = open_study("explicit-mpc", mixed, config)
    assert {"setup_digest", "setup_digest_high"} <= set(study.user_attrs)
    shipped = mixed.config_as("explicit-mpc", MpcConfig)
    params = dataclasses.replace(shipped.params, comfort_relaxation=(-4.0,))
    other = mixed.with_config("explicit-mpc", dataclasses.replace(shipped, params=params))
    with pytest.raises(ValueError, match="was made with setup_digest_high='[0-9a-f]{16}', not"):
        open_study("explicit-mpc", other, config)


def test_cli_tune_prints_the_overrides_and_the_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    storage = f"sqlite:///{tmp_path / 'cli.db'}"
    argv = ["tune", "--controller", "cruise", "--scenario", "crossing", "--trials", "2",
            "--train-runs", "3", "--holdout-runs", "2", "--jobs", "1", "--quiet",
            "--storage", storage]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "2 finished trials (2 by this process)" in out
    assert re.search(r"configs=\{'cruise': CruiseParams\(gain=[0-9.e-]+\)\},", out)
    assert "| mean J_overall [95% CI] |" in out
    assert (f"negotiation tune --controller cruise --scenario crossing --trials 2 --storage "
            f"{storage} --study-name cruise-crossing --train-runs 3 --holdout-runs 2 "
            "--seed 0") in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--trials", "0"], "trials must be an integer >= 1, got 0"),
        (["--train-runs", "-1"], "train_runs must be an integer >= 1, got -1"),
        (["--controller", "tank"], "unknown agent 'tank'; known: cruise"),
        (["--scenario", "nowhere"], "unknown scenario 'nowhere'"),
        (["--controller", "tests.experiments.test_evaluation:gentle_cruise"],
         "controller 'tests.experiments.test_evaluation:gentle_cruise' has no search space in "
         "TUNING_SPACES; controllers with one: "),
        (["--storage", "postgresql://nobody:secret@127.0.0.1:1/none"],
         "cannot open the Optuna storage 'postgresql://nobody:***@127.0.0.1:1/none'"),
        (["--storage", "nosuchdb://here"], "cannot open the Optuna storage 'nosuchdb://here'"),
    ],
)
def test_bad_tune_input_is_a_clear_cli_error(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["tune", "--controller", "cruise", "--scenario", "crossing", "--trials", "1",
            "--train-runs", "1", "--holdout-runs", "1", "--jobs", "1", "--quiet",
            "--storage", f"sqlite:///{tmp_path / 'bad.db'}"]
    assert main(base + argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("negotiation: error: ")
    assert message in err
    assert "secret" not in err, "the storage password leaked into the message"


# -- several processes on one PostgreSQL study ------------------------------------------------


def _unavailable(message: str) -> None:
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"{message}. CI=true, so the PostgreSQL tuning test may not be skipped")
    pytest.skip(message)


@pytest.fixture(scope="module")
def postgres_url() -> Iterator[str]:
    """A server of the test's own (started and stopped here), or the one ``POSTGRES_ENV`` names."""
    url = os.environ.get(POSTGRES_ENV, "")
    with contextlib.ExitStack() as stack:
        if not url:
            try:
                url = stack.enter_context(private_server())
            except PostgresUnavailable as error:
                _unavailable(str(error))
        try:
            open_storage(url).remove_session()
        except ValueError as error:
            _unavailable(f"the PostgreSQL server at {hide_password(url)} is unreachable: {error}")
        yield url


def test_two_processes_share_one_postgres_study(postgres_url: str, tmp_path: Path) -> None:
    study_name = f"test-shared-{uuid.uuid4().hex[:10]}"

    def worker(sampler_seed: int) -> subprocess.Popen[str]:
        argv = [sys.executable, "-m", "negotiation.apps.cli", "tune", "--controller", "cruise",
                "--scenario", "crossing", "--trials", "100000", "--timeout", "3",
                "--train-runs", "4", "--holdout-runs", "2", "--jobs", "1", "--quiet",
                "--storage", postgres_url, "--study-name", study_name,
                "--sampler-seed", str(sampler_seed)]
        return subprocess.Popen(argv, cwd=tmp_path, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)

    workers = [worker(1), worker(2)]
    reported = {}
    try:
        for process in workers:
            out, err = process.communicate(timeout=180)
            assert process.returncode == 0, f"worker {process.pid} failed:\n{err}"
            match = re.search(r"finished trials \((\d+) by this process\)", out)
            assert match, f"worker {process.pid} printed no trial count:\n{out}"
            reported[process.pid] = int(match.group(1))
        storage = open_storage(postgres_url)
        study = optuna.load_study(study_name=study_name, storage=storage)
        trials = study.get_trials()
        by_worker = Counter(trial.user_attrs["worker_pid"] for trial in trials)
        assert all(trial.state == TrialState.COMPLETE for trial in trials)
        assert set(by_worker) == set(reported), "both workers' trials must land in the study"
        assert dict(by_worker) == reported
        assert len(trials) == sum(reported.values())
        assert all(count >= 1 for count in reported.values())
    finally:
        for process in workers:
            if process.poll() is None:
                process.kill()
        try:
            optuna.delete_study(study_name=study_name, storage=open_storage(postgres_url))
        except KeyError:
            pass
