"""Tune a vehicle controller's parameters with Optuna on training seeds; report on held-out seeds.

- Search space: ``TUNING_SPACES[controller]``, parameter -> (low, high, log scale); a trial's
  values replace fields of the controller's parameters in the set-up
  (``Setup.with_values``: ``RuleParams``, ``CruiseParams``, an ``MpcConfig``'s ``MpcParams``).
- Objective: mean ``J_overall`` (maximised) over ``train_runs`` Monte-Carlo runs of base seed
  ``seed + 1000``; every trial plays the same training episodes (paired comparison).
- Constraint (safety cannot buy score): each trial also plays ``stress_runs`` episodes of
  every stress case (``negotiation.experiments.stress``, base seed ``seed + 1000``); a trial
  with any avoidable stress collision is infeasible (``Trial.set_constraint``, Optuna's constraint
  mechanism; its older ``constraints_func`` is deprecated since Optuna 5), and the best trial
  is the best feasible one. ``stress_runs=0`` switches the constraint off.
- Held-out: the best parameters are evaluated on ``holdout_runs`` runs of base seed ``seed``,
  the base seed ``negotiation evaluate --seed`` uses, so the reported figures never come from
  tuning episodes (``episode_seed`` of different base seeds are independent draws).
- Trial set-up: ``trial_setup``; a step of the set-up's comfort-bound relaxation
  (``MpcParams.comfort_relaxation``) at or above a trial's comfort bound relaxes nothing
  and is dropped for that trial, so the whole ``a_comfort`` range stays searchable.
- Identity: a study records its controller, set-up name, training seeds and run counts, the
  search space and digests of the set-up's contents (scenario, pedestrian model, every
  agent's parameters but the searched ones) with the searched values at the space's low and
  at its high end; a run with any of them changed is refused.
- Storage: an embedded SQLite file ``results/tuning/<controller>-<scenario>.db`` by default,
  or any Optuna storage URL (``postgresql://user:password@host/db``) so that processes on
  several machines share one study. Every finished trial is committed at once, so an
  interrupted study loses only the trials that were running.
- Trial count: ``trials`` is the number of finished trials the study should reach; a process
  stops when the study has them, counting those of earlier sessions and of other workers.
  Running the same command again resumes an interrupted study up to that count.
- Sampler: ``TPESampler`` (constant liar on, for parallel workers) seeded with a seed derived
  from ``sampler_seed`` (default ``seed``) and the number of trials already in the study: a
  fresh study is reproducible, and a resumed one does not replay its first random trials.
  Workers started at the same time on one study should get different ``sampler_seed``.
"""

from __future__ import annotations

import importlib.util
import math
import os
import re
import shlex
import socket
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from contextlib import nullcontext
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import optuna
from optuna.study import MaxTrialsCallback
from optuna.trial import FrozenTrial, TrialState

from negotiation.agents.mpc.config import MpcConfig
from negotiation.agents.registry import TUNING_SPACES
from negotiation.experiments.evaluation import (
    EvaluationConfig,
    EvaluationResult,
    check_controllers,
    evaluate,
    worker_pool,
)
from negotiation.experiments.stress import StressConfig, stress
from negotiation.scenarios.setup import Setup, as_code
from negotiation.seeding import sampler_seed, training_base_seed

AVOIDABLE_CONSTRAINT = "avoidable_stress_collisions"
"""Name of the trial constraint: the avoidable stress collisions (feasible when 0)."""

DEFAULT_STORAGE_FOLDER = Path("results") / "tuning"
"""Where the default SQLite studies live, relative to the working directory."""

POSTGRES_CONNECT_TIMEOUT = 10  # [s] before an unreachable PostgreSQL server is an error

StudyCallback = Callable[[optuna.Study, FrozenTrial], None]


@dataclass(frozen=True, slots=True)
class TuningConfig:
    """How long to search, on which seeds, where the study lives."""

    trials: int = 50  # [-] finished trials the study should reach
    train_runs: int = 50  # [-] episodes per trial
    holdout_runs: int = 100  # [-] episodes of the held-out evaluation of the best trial
    seed: int = 0  # [-] held-out base seed; training base seed is seed + 1000
    sampler_seed: int | None = None  # [-] TPE seed; None: seed
    storage: str | None = None  # Optuna storage URL; None: SQLite file in results/tuning/
    study_name: str | None = None  # None: "<controller>-<scenario>"
    timeout: float | None = None  # [s] stop starting new trials after this long; None: never
    jobs: int | None = None  # [-] worker processes per evaluation; None: os.cpu_count()
    progress: bool = True  # progress bar of the held-out evaluation
    stress_runs: int = 2  # [-] episodes per stress case per trial; 0: no safety constraint

    def __post_init__(self) -> None:
        for name in ("trials", "train_runs", "holdout_runs"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.sampler_seed is not None and (
            not isinstance(self.sampler_seed, int) or self.sampler_seed < 0
        ):
            raise ValueError(f"sampler_seed must be an integer >= 0, got {self.sampler_seed!r}")
        if self.timeout is not None and not (math.isfinite(self.timeout) and self.timeout > 0):
            raise ValueError(f"timeout must be a finite number > 0 [s], got {self.timeout!r}")
        if self.jobs is not None and (not isinstance(self.jobs, int) or self.jobs < 1):
            raise ValueError(f"jobs must be an integer >= 1, got {self.jobs!r}")
        if not isinstance(self.stress_runs, int) or self.stress_runs < 0:
            raise ValueError(f"stress_runs must be an integer >= 0, got {self.stress_runs!r}")
        if self.study_name is not None and not self.study_name.strip():
            raise ValueError("study_name must not be empty")

    @property
    def train_seed(self) -> int:
        """Base seed of the training episodes."""
        return training_base_seed(self.seed)

    @property
    def workers(self) -> int:
        """Worker processes per evaluation."""
        return self.jobs if self.jobs is not None else (os.cpu_count() or 1)


@dataclass(frozen=True, slots=True)
class TuningResult:
    """The best trial of a study and its held-out evaluation."""

    controller: str
    scenario: str
    study_name: str
    storage: str  # URL with the password hidden
    finished_trials: int  # [-] complete trials in the study
    trials_run: int  # [-] trials this call finished
    best_trial: int  # [-] number of the best trial
    best_params: dict[str, float]
    best_train_j: float  # mean J of the best trial on the training runs
    train_seed: int  # [-] base seed of the training runs
    train_runs: int  # [-]
    holdout: EvaluationResult  # best parameters on the held-out runs

    def configs_snippet(self) -> str:
        """The best parameters as a ``Setup(configs=...)`` argument (Python source)."""
        config = self.holdout.setup.config_for(self.controller)
        return f"configs={{{self.controller!r}: {as_code(config)}}}"


def _safe_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text)


def default_study_name(controller: str, scenario: str) -> str:
    """``<controller>-<scenario>`` with characters unsafe in file names replaced."""
    return _safe_name(f"{controller}-{scenario}")


def default_storage(controller: str, scenario: str) -> str:
    """SQLite URL of the default study file ``results/tuning/<controller>-<scenario>.db``."""
    path = DEFAULT_STORAGE_FOLDER / f"{default_study_name(controller, scenario)}.db"
    return f"sqlite:///{path.as_posix()}"


def hide_password(url: str) -> str:
    """``url`` with its password replaced by ``***`` (unparsable URLs are returned as given)."""
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        return make_url(url).render_as_string(hide_password=True)
    except ArgumentError:
        return url


def search_space(controller: str) -> dict[str, tuple[float, float, bool]]:
    """``TUNING_SPACES[controller]``, or a ``ValueError`` naming the controllers that have one."""
    try:
        space = TUNING_SPACES[controller]
    except KeyError:
        known = ", ".join(sorted(TUNING_SPACES))
        raise ValueError(
            f"controller {controller!r} has no search space in TUNING_SPACES; "
            f"controllers with one: {known}"
        ) from None
    if not space:
        raise ValueError(f"the search space of controller {controller!r} is empty")
    return dict(space)


def trial_setup(setup: Setup, controller: str, values: Mapping[str, float]) -> Setup:
    """``setup`` with a trial's ``values`` replacing fields of ``controller``'s parameters.

    An ``MpcConfig`` keeps its comfort-bound relaxation steps that lie below the trial's
    ``a_comfort``; the others relax nothing and are dropped (``MpcParams`` accepts only steps
    below the comfort bound).
    """
    config = setup.config_for(controller)
    if isinstance(config, MpcConfig) and "a_comfort" in values:
        bound = values["a_comfort"]
        steps = tuple(step for step in config.params.comfort_relaxation if step < bound)
        params = replace(config.params, a_comfort=bound, comfort_relaxation=steps)
        setup = setup.with_config(controller, replace(config, params=params))
    return setup.with_values(controller, values)


def open_storage(url: str) -> optuna.storages.RDBStorage:
    """The Optuna storage at ``url``, or a ``ValueError`` naming the URL (password hidden).

    A bare ``postgresql://`` URL gets the installed driver (psycopg2, else psycopg 3), and
    the folder of an SQLite file is created.
    """
    from sqlalchemy.engine import make_url

    engine: dict[str, Any] = {}
    try:
        parsed = make_url(url)
    except Exception as error:
        raise ValueError(f"cannot open the Optuna storage {url!r}: {error}") from None
    if parsed.get_backend_name() == "postgresql":
        if parsed.drivername == "postgresql":
            # SQLAlchemy 2.0 defaults to psycopg2, 2.1 to psycopg 3: take the installed one.
            for module, driver in (("psycopg2", "psycopg2"), ("psycopg", "psycopg")):
                if importlib.util.find_spec(module) is not None:
                    parsed = parsed.set(drivername=f"postgresql+{driver}")
                    break
        engine["connect_args"] = {"connect_timeout": POSTGRES_CONNECT_TIMEOUT}
        engine["pool_pre_ping"] = True
    if parsed.get_backend_name() == "sqlite" and parsed.database:
        Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
    try:
        return optuna.storages.RDBStorage(
            parsed.render_as_string(hide_password=False), engine_kwargs=engine
        )
    except Exception as error:
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ValueError(
            f"cannot open the Optuna storage {hide_password(url)!r}: {reason}"
        ) from None


def _sampler(seed: int, existing_trials: int) -> optuna.samplers.TPESampler:
    return optuna.samplers.TPESampler(seed=sampler_seed(seed, existing_trials),
                                      constant_liar=True)


def open_study(
    controller: str, setup: Setup, config: TuningConfig
) -> tuple[optuna.Study, str]:
    """Create or load the study; check it was made for the same controller and seeds.

    Returns:
        The study (its sampler seeded as the module docstring says) and the storage URL.

    """
    url = config.storage or default_storage(controller, setup.name)
    name = config.study_name or default_study_name(controller, setup.name)
    storage = open_storage(url)
    study = optuna.create_study(
        storage=storage, study_name=name, direction="maximize", load_if_exists=True
    )
    if study.direction != optuna.study.StudyDirection.MAXIMIZE:
        raise ValueError(f"study {name!r} in {hide_password(url)!r} minimises; J is maximised")
    space = search_space(controller)
    # the searched values are the trials' own: the digests cover everything else, at both ends
    # of the space (a relaxation step dropped at one end is kept at the other)
    lowest = trial_setup(setup, controller, {key: low for key, (low, _, _) in space.items()})
    highest = trial_setup(setup, controller, {key: high for key, (_, high, _) in space.items()})
    identity: dict[str, Any] = {
        "controller": controller,
        "scenario": setup.name,
        "setup_digest": lowest.digest(),
        "setup_digest_high": highest.digest(),
        "train_seed": config.train_seed,
        "train_runs": config.train_runs,
        "stress_runs": config.stress_runs,
        "search_space": {key: list(value) for key, value in space.items()},
    }
    recorded = study.user_attrs
    for key, value in identity.items():
        if key not in recorded:
            study.set_user_attr(key, value)
        elif recorded[key] != value:
            raise ValueError(
                f"study {name!r} in {hide_password(url)!r} was made with {key}="
                f"{recorded[key]!r}, not {value!r}; use another --study-name or the same "
                "settings"
            )
    sampler_seed = config.seed if config.sampler_seed is None else config.sampler_seed
    study.sampler = _sampler(sampler_seed, len(study.trials))
    return study, url


def finished_trials(study: optuna.Study) -> int:
    """Complete trials in the study (failed and still-running ones do not count)."""
    return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))


def tune(
    setup: Setup,
    controller: str,
    config: TuningConfig | None = None,
    *,
    callbacks: Sequence[StudyCallback] = (),
    executor: Executor | None = None,
) -> TuningResult:
    """Search the controller's parameters, then evaluate the best on the held-out seeds.

    Args:
        setup: the set-up to tune on; every other agent's parameters stay as they are.
        controller: vehicle controller name with an entry in ``TUNING_SPACES``.
        config: trials, seeds, storage.
        callbacks: Optuna callbacks called after each finished trial (an exception they
            raise, ``KeyboardInterrupt`` too, ends the search; finished trials are kept).
        executor: a worker pool to reuse; ``None`` starts one for this call when
            ``config.workers`` > 1.

    Returns:
        The best trial and its held-out evaluation.

    """
    config = config or TuningConfig()
    check_controllers([controller])
    space = search_space(controller)
    study, url = open_study(controller, setup, config)
    pool_context = (
        worker_pool(config.workers)
        if executor is None and config.workers > 1
        else nullcontext(executor)
    )
    ran: list[int] = []
    with pool_context as pool:

        def objective(trial: optuna.Trial) -> float:
            params = {
                name: trial.suggest_float(name, low, high, log=log)
                for name, (low, high, log) in space.items()
            }
            trial.set_user_attr("worker_pid", os.getpid())
            trial.set_user_attr("worker_host", socket.gethostname())
            result = evaluate(
                trial_setup(setup, controller, params),
                [controller],
                EvaluationConfig(runs=config.train_runs, seed=config.train_seed,
                                 jobs=config.workers, trajectory_runs=0, progress=False),
                executor=pool,
            )
            summary = result.summaries[0]
            trial.set_user_attr("collisions", summary.collisions)
            trial.set_user_attr("truncations", summary.truncations)
            trial.set_user_attr("j_ci", [summary.j_ci_low, summary.j_ci_high])
            if config.stress_runs:
                avoidable, total = stress(
                    trial_setup(setup, controller, params), [controller],
                    StressConfig(runs=config.stress_runs, seed=config.train_seed,
                                 jobs=config.workers, progress=False),
                    executor=pool,
                ).collisions(controller)
                trial.set_user_attr("stress_collisions", total)
                trial.set_user_attr("avoidable_stress_collisions", avoidable)
                trial.set_constraint(AVOIDABLE_CONSTRAINT, float(avoidable))  # > 0: infeasible
            ran.append(trial.number)
            return summary.j_mean

        remaining = config.trials - finished_trials(study)
        if remaining > 0:
            study.optimize(
                objective,
                n_trials=remaining,
                timeout=config.timeout,
                callbacks=[
                    MaxTrialsCallback(config.trials, states=(TrialState.COMPLETE,)),
                    *callbacks,
                ],
            )
        if finished_trials(study) == 0:
            raise ValueError(f"study {study.study_name!r} has no finished trial to report")
        try:
            best = study.best_trial  # the best feasible one in a constrained study
        except ValueError:
            raise ValueError(
                f"study {study.study_name!r} has no feasible trial: every finished trial had "
                "avoidable stress collisions"
            ) from None
        holdout = evaluate(
            trial_setup(setup, controller, best.params),
            [controller],
            EvaluationConfig(runs=config.holdout_runs, seed=config.seed, jobs=config.workers,
                             progress=config.progress),
            executor=pool,
        )
    assert best.value is not None  # a complete trial has a value
    return TuningResult(
        controller=controller,
        scenario=setup.name,
        study_name=study.study_name,
        storage=hide_password(url),
        finished_trials=finished_trials(study),
        trials_run=len(ran),
        best_trial=best.number,
        best_params={name: float(value) for name, value in best.params.items()},
        best_train_j=float(best.value),
        train_seed=config.train_seed,
        train_runs=config.train_runs,
        holdout=holdout,
    )


def tune_command(controller: str, scenario: str, config: TuningConfig) -> str:
    """The ``negotiation tune`` command line that continues (or repeats) this study."""
    argv = [
        "negotiation", "tune",
        "--controller", controller,
        "--scenario", scenario,
        "--trials", str(config.trials),
        "--storage", config.storage or default_storage(controller, scenario),
        "--study-name", config.study_name or default_study_name(controller, scenario),
        "--train-runs", str(config.train_runs),
        "--holdout-runs", str(config.holdout_runs),
        "--seed", str(config.seed),
        "--stress-runs", str(config.stress_runs),
    ]
    if config.sampler_seed is not None:
        argv += ["--sampler-seed", str(config.sampler_seed)]
    if config.timeout is not None:
        argv += ["--timeout", f"{config.timeout:g}"]
    return shlex.join(argv)
