"""A regression corpus of hard MPC states: logged from closed loops, each with an Ipopt solution.

Hard states are the steps on which the yield/go decision is open and the vehicle is
slow or a pedestrian is close to the kerb (waiting pedestrians, an active yield
branch, a contingency branch): where the fast solver used to fail. Each state
stores the problem (kind, mixed, the weights in force, the vehicle state and the
MPC's pedestrian inputs) and the plan cost (eq. 4-5, no slack term) and
cleanliness of the Ipopt reference solved from cold. :func:`check` solves every
state with the fast solver from cold (reset, the same multistart) and reports
the share of Ipopt-feasible states on which it reaches a clean plan of no higher
cost (within ``cost_tolerance``).

Regenerate the shipped file with ``python -m negotiation.agents.mpc.corpus OUT``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.problem import MpcProblem
from negotiation.agents.mpc.reference import reference_problem
from negotiation.agents.mpc.solution import PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec

_ARRAYS = ("x", "y", "vy", "vx", "w3_scale", "d_min", "predicted", "d_min_contingency")

WEIGHTS = ("w_acc", "w_speed", "w_dist", "a_comfort", "band_stop")
"""The ``MpcParams`` fields a state keeps where its set-up's differ from the defaults: the
tuned weights, the comfort bound and the band-stop rows (which change the NLP)."""


@dataclass(frozen=True, slots=True)
class CorpusConfig:
    """Which closed loops are logged and which of their steps are kept."""

    runs: int = 6  # [-] episodes per (scenario, kind)
    seed: int = 2000  # [-] base seed: disjoint from evaluation (0, 1) and tuning (1000)
    slow_speed: float = 3.0  # [m/s] a step is hard if the vehicle is slower than this ...
    kerb_distance: float = 2.6  # [m] ... or a pedestrian is this close to the vehicle's path
    every: int = 4  # [-] keep every this-many hard steps of an episode
    cost_tolerance: float = 0.01  # [-] relative cost above Ipopt's still counted as the same

    def __post_init__(self) -> None:
        for name in ("runs", "every"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"CorpusConfig.{name} must be an integer >= 1, got {value!r}")
        for name in ("slow_speed", "kerb_distance", "cost_tolerance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"CorpusConfig.{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True, slots=True)
class CorpusResult:
    """The fast solver on a corpus."""

    states: int  # [-] all states
    feasible: int  # [-] states on which Ipopt found a clean plan
    converged: int  # [-] feasible states with a clean fast plan of no higher cost
    worst_gap: float  # [-] largest relative cost gap (fast - Ipopt) / |Ipopt| over feasible ones
    failures: list[int]  # indices of the feasible states the fast solver missed

    @property
    def share(self) -> float:
        """Converged share of the feasible states [-]."""
        return self.converged / self.feasible if self.feasible else 1.0


def _inputs_to_json(inputs: PedestrianInputs) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in _ARRAYS:
        value = getattr(inputs, name)
        if value is not None:
            out[name] = np.asarray(value, dtype=float).tolist()
    if inputs.contingency_weight is not None:
        out["contingency_weight"] = float(inputs.contingency_weight)
    return out


def _inputs_from_json(data: Mapping[str, Any]) -> PedestrianInputs:
    return PedestrianInputs(**{k: (v if k == "contingency_weight" else np.asarray(v))
                               for k, v in data.items()})


def collect(scenario_names: Sequence[str], kinds: Sequence[str],
            config: CorpusConfig | None = None) -> list[dict[str, Any]]:
    """Log hard states of closed loops and solve each with the Ipopt reference from cold."""
    from negotiation.agents.mpc.closed_loop import vehicle_steps
    from negotiation.agents.mpc.config import MpcConfig, build_mpc
    from negotiation.scenarios.setup import get_setup
    from negotiation.seeding import episode_seed

    cfg = config or CorpusConfig()
    states: list[dict[str, Any]] = []
    for scenario_name in scenario_names:
        setup = get_setup(scenario_name)
        scenario = setup.scenario
        for kind in kinds:
            tuned = setup.config_as(f"{kind}-mpc", MpcConfig).params
            vehicle = build_mpc(scenario, kind, setup.config_as(f"{kind}-mpc", MpcConfig))
            weights = {k: getattr(tuned, k) for k in WEIGHTS
                       if getattr(tuned, k) != getattr(MpcParams(), k)}
            reference = reference_problem(
                vehicle.spec, kind, scenario.n_pedestrians, mixed=vehicle.problem.mixed)
            hard_steps = 0
            seed = None
            seeds = [episode_seed(cfg.seed, run) for run in range(cfg.runs)]
            for step in vehicle_steps(setup, vehicle, seeds):
                if step.seed != seed:  # a new episode
                    seed, hard_steps = step.seed, 0
                near = float(np.abs(step.observation["pedestrians"][:, 1]).min())
                solution, inputs = vehicle.last_solution, vehicle.last_inputs
                hard = (
                    solution is not None and inputs is not None and solution.decision_open
                    and (step.speed < cfg.slow_speed or near < cfg.kerb_distance)
                )
                if not hard:
                    continue
                hard_steps += 1
                if hard_steps % cfg.every == 0:
                    reference.reset()
                    v0 = vehicle.spec.start_speed(step.speed)
                    ref = reference.solve(step.x, v0, inputs)
                    states.append({
                        "scenario": scenario_name, "kind": kind,
                        "mixed": vehicle.problem.mixed, "weights": weights,
                        "x": step.x, "v": v0, "inputs": _inputs_to_json(inputs),
                        "ipopt_cost": ref.plan_cost, "ipopt_clean": bool(
                            ref.success and not ref.soft),
                    })
    return states


def check(states: Sequence[Mapping[str, Any]], config: CorpusConfig | None = None
          ) -> CorpusResult:
    """Solve every state with the fast solver from cold; compare with the stored Ipopt cost."""
    from negotiation.scenarios import get_scenario

    cfg = config or CorpusConfig()
    problems: dict[tuple[Any, ...], MpcProblem] = {}
    feasible = converged = 0
    worst = 0.0
    failures: list[int] = []
    for i, state in enumerate(states):
        scenario = get_scenario(str(state["scenario"]))
        key = (state["scenario"], state["kind"], state["mixed"],
               tuple(sorted(state["weights"].items())))
        if key not in problems:
            params = MpcParams(**state["weights"])
            problems[key] = MpcProblem(ProblemSpec.for_scenario(scenario, params),
                                       str(state["kind"]), scenario.n_pedestrians,
                                       mixed=bool(state["mixed"]))
        problem = problems[key]
        if not state["ipopt_clean"]:
            continue
        feasible += 1
        problem.reset()
        sol = problem.solve(float(state["x"]), float(state["v"]),
                            _inputs_from_json(state["inputs"]))
        ref = float(state["ipopt_cost"])
        gap = (sol.plan_cost - ref) / max(abs(ref), 1e-9)
        if sol.success and not sol.soft and gap <= cfg.cost_tolerance:
            converged += 1
            worst = max(worst, gap)
        else:
            failures.append(i)
    return CorpusResult(len(states), feasible, converged, worst, failures)


def save(states: Sequence[Mapping[str, Any]], path: Path) -> None:
    """Write the corpus as JSON."""
    path.write_text(json.dumps({"version": 1, "states": list(states)}, indent=None) + "\n")


def load(path: Path) -> list[dict[str, Any]]:
    """Read a corpus written by :func:`save`."""
    data = json.loads(path.read_text())
    states: list[dict[str, Any]] = data["states"]
    return states


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m negotiation.agents.mpc.corpus OUT``: collect, save, check, print."""
    parser = argparse.ArgumentParser(
        prog="python -m negotiation.agents.mpc.corpus",
        description="Log hard states from closed loops of both MPCs on paper-mixed and "
        "paper-sfm, solve each with Ipopt from cold, save them to OUT and print how the "
        "fast solver does on them (the shipped corpus: tests/data/mpc_hard_states.json).")
    parser.add_argument("out", type=Path, metavar="OUT.json", help="file to write")
    out = parser.parse_args(argv).out
    states = collect(["paper-mixed", "paper-sfm"], ["explicit", "implicit"])
    save(states, out)
    result = check(states)
    print(json.dumps(dataclasses.asdict(result) | {"share": result.share}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
