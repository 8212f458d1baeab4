import os
from concurrent.futures import Executor

import pytest

from negotiation.apps.cli import main
from negotiation.experiments.evaluation import EvaluationConfig, EvaluationResult, evaluate
from negotiation.experiments.executors import RayExecutor, open_executor, process_pool
from negotiation.scenarios.setup import get_setup

RAY_ENV = "NEGOTIATION_TEST_RAY_ADDRESS"


def _square(x: int) -> int:
    return x * x


def _outcomes(result: EvaluationResult) -> list[tuple[object, ...]]:
    return [run.outcome() for run in result.runs]


def _evaluate(executor: Executor | None, jobs: int = 1) -> EvaluationResult:
    config = EvaluationConfig(runs=12, seed=3, jobs=jobs, chunk_size=4, progress=False)
    return evaluate(get_setup("paper-sfm"), ["rule-based", "cruise"], config,
                    executor=executor)


@pytest.fixture(scope="module")
def ray_address() -> str:
    address = os.environ.get(RAY_ENV, "")
    if not address:
        message = (f"{RAY_ENV} is unset: start a cluster with "
                   "`eval \"$(bash scripts/ci_ray.sh start)\"`")
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"{message}. CI=true, so the Ray cluster test may not be skipped")
        pytest.skip(message)
    return address


@pytest.fixture(scope="module")
def local_result() -> EvaluationResult:
    return _evaluate(None, jobs=1)


def test_an_evaluation_on_the_ray_cluster_equals_the_local_one(
    ray_address: str, local_result: EvaluationResult
) -> None:
    with RayExecutor(ray_address) as executor:
        nodes = [node for node in executor._ray.nodes() if node["Alive"]]
        assert len(nodes) >= 2, "the CI cluster has a head and a worker node"
        remote = _evaluate(executor)
    assert _outcomes(remote) == _outcomes(local_result)


def test_evaluate_cli_runs_through_the_ray_cluster(
    ray_address: str, local_result: EvaluationResult, tmp_path: object
) -> None:
    out = f"{tmp_path}/ray"
    code = main(["evaluate", "--scenario", "paper-sfm", "--controllers", "rule-based",
                 "--runs", "12", "--seed", "3", "--quiet", "--out", out, "--ray", ray_address])
    assert code == 0
    rows = open(f"{out}/runs.csv").read().splitlines()
    assert len(rows) == 13
    local = [run for run in local_result.runs if run.controller == "rule-based"]
    for line, run in zip(rows[1:], local, strict=True):
        assert line.split(",")[:3] == ["rule-based", str(run.run), str(run.seed)]
        assert float(line.split(",")[10]) == run.j_overall


def test_local_pool_equals_one_process(local_result: EvaluationResult) -> None:
    with process_pool(2, preload=["negotiation.experiments.evaluation"]) as pool:
        assert _outcomes(_evaluate(pool)) == _outcomes(local_result)


def test_ray_local_starts_and_stops_an_in_process_cluster() -> None:
    # the `ray` extra: `make test` installs it; a plain `make install` venv does not
    ray = pytest.importorskip("ray", reason="the ray extra is not installed (make install-ray)")

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    with open_executor(1, ray="local") as executor:
        assert isinstance(executor, RayExecutor)
        assert executor.cpus == 1
        assert [f.result() for f in [executor.submit(_square, k) for k in range(4)]] == [
            0, 1, 4, 9]
    assert not ray.is_initialized()


@pytest.mark.parametrize(("address", "num_cpus", "message"), [
    ("", None, "a Ray address is a non-empty string or 'local', got ''"),
    ("local", 0, "num_cpus must be an integer >= 1 or None, got 0"),
])
def test_bad_ray_arguments_are_rejected(address: str, num_cpus: int | None, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        RayExecutor(address, num_cpus=num_cpus)


def test_bad_job_count_is_rejected() -> None:
    with pytest.raises(ValueError, match="jobs must be an integer >= 1, got 0"):
        with process_pool(0):
            pass
