"""The fast solver in closed loop: every step's warm-started plan against Ipopt's from cold.

The corpus (``corpus``) solves logged hard states from cold. In closed loop the fast
solver starts from the previous step's plan and multipliers, and a warm start can end at
a plan far costlier than the problem's optimum, a stall the cold corpus does not see.
:func:`audit` plays episodes with a set-up's shipped MPC and, on every step on which the
fast solver returned a clean plan, solves the same inputs with the Ipopt reference from
cold; a step counts as worse if the fast plan's cost (eq. 4-5, no slack term) exceeds a
clean Ipopt plan's by more than ``cost_tolerance`` (relative) plus ``cost_floor``.

``python -m negotiation.agents.mpc.audit SCENARIO KIND BASE RUNS`` prints the result.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class WorseStep:
    """A step on which the fast plan cost more than Ipopt's."""

    run: int  # [-] run index within the base seed
    time: float  # [s] simulation time of the step
    fast_cost: float  # [-] the fast plan's cost
    ipopt_cost: float  # [-] Ipopt's plan's cost from cold


@dataclass(frozen=True, slots=True)
class AuditResult:
    """The fast solver's closed-loop plans against Ipopt's."""

    steps: int  # [-] steps compared (a clean fast plan and a clean Ipopt plan)
    worse: tuple[WorseStep, ...]


def audit(
    scenario_name: str, kind: str, base_seed: int, runs: Sequence[int],
    cost_tolerance: float = 0.05, cost_floor: float = 0.05,
) -> AuditResult:
    """Play ``runs`` of ``base_seed`` with the set-up's ``kind`` MPC and compare every step.

    Args:
        scenario_name: a set-up (``negotiation.scenarios.setup.get_setup``).
        kind: ``"explicit"`` or ``"implicit"``.
        base_seed: base seed; run i plays ``episode_seed(base_seed, i)``.
        runs: run indices to play.
        cost_tolerance: relative cost excess [-] above Ipopt's that counts as worse.
        cost_floor: absolute cost excess [-] below which a step never counts as worse.
    """
    from negotiation.agents.mpc.closed_loop import vehicle_steps
    from negotiation.agents.mpc.config import MpcConfig, build_mpc
    from negotiation.agents.mpc.reference import reference_problem
    from negotiation.scenarios.setup import get_setup
    from negotiation.seeding import episode_seed

    if not (cost_tolerance >= 0.0 and cost_floor >= 0.0):
        raise ValueError(f"cost_tolerance and cost_floor must be >= 0, got {cost_tolerance!r} "
                         f"and {cost_floor!r}")
    setup = get_setup(scenario_name)
    vehicle = build_mpc(setup.scenario, kind, setup.config_as(f"{kind}-mpc", MpcConfig))
    references = {}
    run_of = {episode_seed(base_seed, run): run for run in runs}
    steps = 0
    worse: list[WorseStep] = []
    for step in vehicle_steps(setup, vehicle, run_of):
        solution, inputs = vehicle.last_solution, vehicle.last_inputs
        if solution is None or inputs is None or not solution.success or solution.soft:
            continue
        count = len(np.asarray(inputs.x))
        if count not in references:
            references[count] = reference_problem(
                vehicle.spec, kind, count, mixed=vehicle.problem.mixed)
        reference = references[count]
        reference.reset()
        ref = reference.solve(step.x, vehicle.spec.start_speed(step.speed), inputs)
        if not ref.success or ref.soft:
            continue
        steps += 1
        if solution.plan_cost - ref.plan_cost > cost_tolerance * abs(ref.plan_cost) + cost_floor:
            worse.append(WorseStep(run_of[step.seed], round(step.time, 6), solution.plan_cost,
                                   ref.plan_cost))
    return AuditResult(steps, tuple(worse))


def _scenario_name(name: str) -> str:
    """``name`` if it names a set-up; else the error naming the known ones."""
    from negotiation.scenarios.setup import get_setup

    try:
        get_setup(name)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return name


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m negotiation.agents.mpc.audit SCENARIO KIND BASE RUNS``: print the result."""
    parser = argparse.ArgumentParser(
        prog="python -m negotiation.agents.mpc.audit",
        description="Play RUNS episodes of base seed BASE with the shipped MPC of KIND on "
        "SCENARIO and solve every step's inputs with Ipopt from cold; print the steps on "
        "which the fast plan costs more than 5 % above Ipopt's.")
    parser.add_argument("scenario", metavar="SCENARIO", type=_scenario_name,
                        help="scenario name, e.g. paper-mixed")
    parser.add_argument("kind", metavar="KIND", choices=("explicit", "implicit"),
                        help="explicit or implicit")
    parser.add_argument("base", metavar="BASE", type=int, help="base seed (integer)")
    parser.add_argument("runs", metavar="RUNS", type=int, help="episodes, >= 1")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"RUNS must be >= 1, got {args.runs}")
    result = audit(args.scenario, args.kind, args.base, range(args.runs))
    print(json.dumps(asdict(result)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
