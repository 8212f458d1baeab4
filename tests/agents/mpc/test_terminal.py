"""The terminal stop condition of the mixed MPC."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from negotiation.agents.mpc.formulation import Formulation
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.problem import MpcProblem
from negotiation.agents.mpc.solution import PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.dynamics import PedestrianParams, VehicleParams

TERMINAL = MpcParams(terminal_deceleration=2.5, terminal_margin=0.5)
SPEC = ProblemSpec(TERMINAL, VehicleParams(), PedestrianParams(), dt=0.1)
N = TERMINAL.horizon_steps


def slow_walker() -> PedestrianInputs:
    # 1 m from the path at 0.3 m/s: its constant-velocity prediction is on the path at step N
    return PedestrianInputs.single(0.0, -1.0, 0.3, d_min_contingency=SPEC.d_min,
                                   contingency_weight=0.9)


def test_the_terminal_condition_needs_a_mixed_problem_and_a_known_branch() -> None:
    with pytest.raises(ValueError, match=r"terminal_deceleration=2.5 needs a mixed problem"):
        Formulation(SPEC, "explicit", 1, mixed=False)
    with pytest.raises(ValueError, match=r"MpcParams.terminal_branch='all' must be one of"):
        MpcParams(terminal_branch="all")
    with pytest.raises(ValueError, match=r"MpcParams.terminal_deceleration must lie in"):
        MpcParams(terminal_deceleration=-1.0)


@pytest.mark.parametrize(("branch", "rows"), [("nominal", 2), ("contingency", 2), ("both", 4)])
def test_one_terminal_row_per_pedestrian_and_branch(branch: str, rows: int) -> None:
    spec = dataclasses.replace(SPEC, params=dataclasses.replace(TERMINAL, terminal_branch=branch))
    plain = Formulation(dataclasses.replace(SPEC, params=MpcParams()), "explicit", 2, mixed=True)
    form = Formulation(spec, "explicit", 2, mixed=True)
    assert form.decision.n_constraints == plain.decision.n_constraints + rows
    assert form.bounds("linf")[2].size == form.decision.n_constraints


@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_the_contingency_branch_can_stop_short_of_an_occupied_circle(kind: str) -> None:
    t = np.arange(N + 1) * SPEC.dt
    inputs = slow_walker()
    if kind == "implicit":
        inputs = dataclasses.replace(
            inputs, predicted=np.stack([np.zeros(N + 1), -1.0 + 0.3 * t], axis=-1)[None])
    problem = MpcProblem(SPEC, kind, 1, mixed=True)
    sol = problem.solve(-22.0, 6.0, inputs)
    assert sol.success and not sol.soft, sol.status
    assert sol.contingency_states is not None
    x_n, v_n = sol.contingency_states[-1]
    # the walker is still within d_min of the path at step N: the branch stops 0.5 m short
    stop_line = 0.0 - SPEC.d_min - TERMINAL.terminal_margin
    assert v_n**2 <= 2 * TERMINAL.terminal_deceleration * (stop_line - x_n) + 1e-3


def test_a_passed_or_cleared_pedestrian_adds_no_terminal_stop() -> None:
    problem = MpcProblem(SPEC, "explicit", 1, mixed=True)
    behind = PedestrianInputs.single(-12.0, 0.5, 0.0, v_ref=0.05,
                                     d_min_contingency=SPEC.d_min, contingency_weight=0.9)
    sol = problem.solve(-10.0, 6.0, behind)  # the pedestrian is behind the vehicle
    assert sol.success and not sol.soft, sol.status
    assert sol.vehicle_states[-1, 1] == pytest.approx(6.0, abs=0.1)  # keeps v_ref
