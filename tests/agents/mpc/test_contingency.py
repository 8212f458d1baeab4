"""The contingency branch of the mixed MPC, the comfort bound and the Ipopt reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from negotiation.agents.mpc.backend import Attempt, Guess
from negotiation.agents.mpc.multistart import CLOSED
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.problem import MpcProblem
from negotiation.agents.mpc.reference import reference_problem
from negotiation.agents.mpc.solution import PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.dynamics import PedestrianParams, VehicleParams

PRM = MpcParams()
SPEC = ProblemSpec(PRM, VehicleParams(), PedestrianParams(), dt=0.1)
N = PRM.horizon_steps
TOL = 1e-3


def walker(d_min_c: float, weight: float = 0.5) -> PedestrianInputs:
    # interactive (sigmoid) pedestrian at the kerb; its constant-velocity prediction crosses
    return PedestrianInputs.single(
        0.0, -3.0, 1.4, d_min_contingency=d_min_c, contingency_weight=weight
    )


def branch_distance(sol, x_ped: float, y0: float, vy: float) -> float:  # type: ignore[no-untyped-def]
    t = np.arange(N + 1) * SPEC.dt
    assert sol.contingency_states is not None
    return float(np.hypot(sol.contingency_states[1:, 0] - x_ped, y0 + vy * t[1:]).min())


@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_the_branch_shares_the_first_input_and_keeps_its_distance(kind: str) -> None:
    problem = MpcProblem(SPEC, kind, 1, mixed=True)
    t = np.arange(N + 1) * SPEC.dt
    pred = np.stack([np.zeros(N + 1), -3.0 + 0.2 * t], axis=-1)  # the model: it slows down
    inputs = PedestrianInputs.single(0.0, -3.0, 1.4, predicted=pred if kind == "implicit" else None,
                                     d_min_contingency=SPEC.d_min, contingency_weight=0.3)
    sol = problem.solve(-10.0, 6.0, inputs)
    assert sol.success and not sol.soft, sol.status
    assert sol.contingency_states is not None
    # shared first input: both branches reach the same state after one step
    assert sol.contingency_states[1] == pytest.approx(sol.vehicle_states[1], abs=1e-9)
    assert branch_distance(sol, 0.0, -3.0, 1.4) >= SPEC.d_min - TOL
    assert sol.accelerations.min() >= SPEC.a_min - 1e-6


def test_an_implausible_hypothesis_does_not_constrain_the_plan() -> None:
    problem = MpcProblem(SPEC, "explicit", 1, mixed=True)
    off = problem.solve(-10.0, 6.0, walker(0.0, 0.0))
    problem.reset()
    on = problem.solve(-10.0, 6.0, walker(SPEC.d_min, 0.9))
    assert off.success and on.success
    assert branch_distance(off, 0.0, -3.0, 1.4) < SPEC.d_min  # the branch ignores the walker
    assert branch_distance(on, 0.0, -3.0, 1.4) >= SPEC.d_min - TOL
    # believing the walker more makes the committed first input more cautious
    assert on.accelerations[0] < off.accelerations[0]


def test_the_comfort_bound_holds_unless_only_full_braking_is_clean() -> None:
    problem = MpcProblem(SPEC, "explicit", 1)
    easy = problem.solve(-20.0, 6.0, PedestrianInputs.single(0.0, -3.0, 1.4))
    assert easy.success and easy.accelerations.min() >= SPEC.comfort_bound - 1e-6
    problem.reset()
    # 6 m/s, a pedestrian standing in the lane 7.5 m ahead: 3 m/s^2 stops in 6 m, too late
    hard = problem.solve(-7.5, 6.0, PedestrianInputs.single(0.0, 0.0, 0.0, v_ref=0.05))
    assert hard.success and not hard.soft, hard.status
    assert hard.accelerations.min() < SPEC.comfort_bound - 0.5


def test_comfort_bound_is_capped_by_full_braking() -> None:
    gentle = VehicleParams(min_acceleration=-2.0)
    assert ProblemSpec(PRM, gentle, PedestrianParams(), 0.1).comfort_bound == -2.0
    with pytest.raises(ValueError, match=r"MpcParams.contingency_min_weight must lie in"):
        MpcParams(contingency_min_weight=0.7)


def test_the_contingency_weight_must_be_a_probability() -> None:
    problem = MpcProblem(SPEC, "explicit", 1, mixed=True)
    with pytest.raises(ValueError, match=r"contingency_weight=1.5 is outside the allowed range"):
        problem.solve(-10.0, 6.0, walker(SPEC.d_min, 1.5))


def test_reference_solves_the_same_mixed_problem() -> None:
    fast = MpcProblem(SPEC, "explicit", 1, mixed=True)
    ref = reference_problem(SPEC, "explicit", 1, mixed=True)
    a = fast.solve(-10.0, 6.0, walker(SPEC.d_min, 0.5))
    b = ref.solve(-10.0, 6.0, walker(SPEC.d_min, 0.5))
    assert a.success and b.success
    assert a.cost == pytest.approx(b.cost, rel=0.02)


def test_an_idle_branch_starts_as_a_copy_of_the_nominal_guess() -> None:
    problem = MpcProblem(SPEC, "explicit", 1, mixed=True)
    problem.solve(-10.0, 6.0, walker(0.0, 0.0))  # no plausible non-reactive pedestrian
    u = np.linspace(1.0, -1.0, N)
    guess = problem.multistart.with_contingency(u, 6.0)
    assert guess[N:] == pytest.approx(u[PRM.contingency_shared_steps :])
    problem.solve(-10.0, 6.0, walker(SPEC.d_min, 0.5))  # plausible: the branch brakes
    braking = problem.multistart.with_contingency(u, 6.0)[N:]
    assert braking.max() <= 0.0 and braking.min() < -1.0


def test_an_unlikely_walker_only_needs_an_emergency_stop() -> None:
    prm = MpcParams(contingency_emergency_belief=0.5)
    spec = ProblemSpec(prm, VehicleParams(), PedestrianParams(), 0.1)
    problem = MpcProblem(spec, "explicit", 1, mixed=True)
    unlikely = problem.solve(-10.0, 6.0, walker(SPEC.d_min, 0.2))
    assert unlikely.success and problem.multistart.floors()[N:].min() == spec.a_min
    likely = problem.solve(-10.0, 6.0, walker(SPEC.d_min, 0.9))
    assert likely.success and problem.multistart.floors().min() == spec.comfort_bound
    # the branch's own inputs obey the floor of their belief
    assert likely.accelerations.min() >= spec.comfort_bound - 1e-6


def test_a_warm_branch_that_braked_restarts_as_a_copy_once_it_is_idle() -> None:
    problem = MpcProblem(SPEC, "explicit", 1, mixed=True)
    assert problem.solve(-10.0, 6.0, walker(SPEC.d_min, 0.5)).success  # the branch brakes
    ms = problem.multistart
    warm = ms.warm
    assert warm is not None and warm.lam_x is not None and warm.lam_g is not None
    assert warm.u[N:].min() < -1.0
    # the next solve: the non-reactive hypothesis became implausible
    ms.inputs = dataclasses.replace(ms.inputs, d_min_contingency=np.zeros(1))
    first = ms.guesses(-9.4, 6.0, CLOSED)[0]
    shared = PRM.contingency_shared_steps
    assert first.name == "warm" and first.u[N:] == pytest.approx(first.u[shared:N])
    assert first.u[:N] == pytest.approx(warm.u[:N])
    assert first.lam_x is not None and first.lam_g is not None
    assert not first.lam_x[N:].any() and first.lam_x[:N] == pytest.approx(warm.lam_x[:N])
    rows = first.lam_g[N : N + 2 * N].reshape(N, 2)
    assert not rows[:, 1].any() and not first.lam_g[N + 2 * N :].any()
    assert rows[:, 0] == pytest.approx(warm.lam_g[N : N + 2 * N].reshape(N, 2)[:, 0])


def test_a_failed_warm_start_is_retried_with_a_fresh_braking_branch() -> None:
    problem = MpcProblem(SPEC, "explicit", 1, mixed=True)
    problem.solve(-10.0, 6.0, walker(SPEC.d_min, 0.5))
    ms = problem.multistart
    warm = ms.warm
    assert warm is not None
    soft = Attempt("warm", warm.u, 1e4, True, "Solve_Succeeded", 5, soft=True)
    clean = Attempt("warm", warm.u, 10.0, True, "Solve_Succeeded", 5, soft=False)
    retry = ms.braking_branch(warm, soft, 6.0)
    assert retry is not None and retry.name == "warm-braking" and retry.lam_x is None
    assert retry.u[:N] == pytest.approx(warm.u[:N])
    assert retry.u[N:] == pytest.approx(ms.with_contingency(warm.u[:N], 6.0)[N:])
    assert ms.braking_branch(warm, clean, 6.0) is None  # a clean warm plan is kept
    assert ms.braking_branch(Guess("go", warm.u), soft, 6.0) is None  # only the warm start
    ms.inputs = dataclasses.replace(ms.inputs, d_min_contingency=np.zeros(1))
    assert ms.braking_branch(warm, soft, 6.0) is None  # an idle branch has nothing to brake for
