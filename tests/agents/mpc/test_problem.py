"""Tests of the pedestrian MPC solver core (fast SQP and the Ipopt reference)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from negotiation.agents.mpc.model import simulate_pedestrian
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.problem import MpcProblem
from negotiation.agents.mpc.reference import reference_problem, solve_reference
from negotiation.agents.mpc.solution import MpcSolution, PedestrianInputs, shifted
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.agents.mpc.sqp import SqpBackend
from negotiation.dynamics import PedestrianParams, VehicleParams
from tests.agents.mpc.faults import FaultyBackend, failing

PRM = MpcParams()
SPEC = ProblemSpec(PRM, VehicleParams(), PedestrianParams(), dt=0.1)
N = PRM.horizon_steps
TOL = 1e-3


@pytest.fixture(scope="module")
def explicit() -> MpcProblem:
    return MpcProblem(SPEC, "explicit", 1)


@pytest.fixture(scope="module")
def reference() -> MpcProblem:
    return reference_problem(SPEC, "explicit", 1)


def solve_fresh(problem: MpcProblem, x: float, v: float,
                ped: PedestrianInputs | None) -> MpcSolution:
    problem.reset()
    return problem.solve(x, v, ped)


def assert_bounds(sol: MpcSolution, prm: ProblemSpec = SPEC) -> None:
    u = sol.accelerations
    v = sol.vehicle_states[:, 1]
    assert u.shape == (prm.horizon_steps,)
    assert sol.vehicle_states.shape == (prm.horizon_steps + 1, 2)
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(sol.vehicle_states))
    assert u.min() >= prm.a_min - TOL and u.max() <= prm.a_max + TOL
    assert v[1:].min() >= prm.v_min - TOL and v[1:].max() <= prm.v_max + TOL


# --------------------------------------------------------------------- params
def test_params_defaults_and_derived() -> None:
    assert SPEC.horizon_steps == 30 and SPEC.dt == pytest.approx(0.1)
    assert SPEC.horizon_s == pytest.approx(3.0)
    assert SPEC.d_min_sq == pytest.approx(SPEC.d_min**2)
    lo, hi = SPEC.v_init_range
    assert lo < SPEC.v_min and hi > SPEC.v_max


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"horizon_steps": 0}, "horizon_steps"),
        ({"w_acc": 0.0}, "w_acc"),
        ({"d_min": math.nan}, "d_min"),
        ({"d_min_margin": -0.1}, "d_min_margin"),
        ({"max_sqp_iter": 2.5}, "max_sqp_iter"),
        ({"multistart": 1}, "multistart"),
    ],
)
def test_params_validation_names_value(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        MpcParams(**kwargs)


@pytest.mark.parametrize(
    ("params", "vehicle", "dt", "name"),
    [
        (PRM, VehicleParams(), -0.1, r"ProblemSpec.dt"),
        (PRM, VehicleParams(min_acceleration=1.0), 0.1, r"ProblemSpec.a_min"),
        (MpcParams(v_ref=12.0), VehicleParams(), 0.1, r"MpcParams.v_ref"),
    ],
)
def test_spec_validation_names_value(
    params: MpcParams, vehicle: VehicleParams, dt: float, name: str
) -> None:
    # the step and the limits are the scenario's; the problem checks them against its needs
    with pytest.raises(ValueError, match=name):
        ProblemSpec(params, vehicle, PedestrianParams(), dt)


def test_spec_derives_d_min_and_limits_from_the_vehicle_and_the_body() -> None:
    assert SPEC.d_min == 2.5  # L/2 + r + margin: 2.0 + 0.27 + 0.23 m, exactly
    assert SPEC.a_min == VehicleParams().min_acceleration and SPEC.v_max == 10.0
    longer = ProblemSpec(PRM, VehicleParams(length=5.0), PedestrianParams(radius=0.3), 0.1)
    assert longer.d_min == pytest.approx(2.5 + 0.3 + 0.23)
    assert ProblemSpec(MpcParams(d_min=3.0), VehicleParams(), PedestrianParams(), 0.1).d_min == 3.0
    assert ProblemSpec(PRM, VehicleParams(min_acceleration=-2.0), PedestrianParams(),
                       0.1).comfort_bound == -2.0


def test_params_frozen() -> None:
    with pytest.raises(AttributeError):
        PRM.w_acc = 0.2


# ------------------------------------------------------------------- behaviour
def test_bounds_respected(explicit: MpcProblem) -> None:
    for x, v, y, vy in [(-12.5, 6.0, -3.5, 1.4), (-8.0, 6.0, -1.0, 1.4), (-5.0, 0.0, -0.5, 1.0),
                        (-20.0, 9.9, -3.0, 0.5)]:
        sol = solve_fresh(explicit, x, v, PedestrianInputs.single(0.0, y, vy))
        assert sol.success, sol.status
        assert_bounds(sol)
        assert sol.pedestrian_y is not None and sol.pedestrian_y.shape == (1, N + 1)
        assert sol.pedestrian_positions.shape == (1, N + 1, 2)
        assert not sol.accelerations.flags.writeable


def test_brakes_for_crossing_pedestrian_and_keeps_distance(explicit: MpcProblem) -> None:
    sol = solve_fresh(explicit, -8.0, 6.0, PedestrianInputs.single(0.0, -1.0, 1.4))
    assert sol.success, sol.status
    assert sol.accelerations[0] < -2.0
    assert sol.min_distance_m >= SPEC.d_min - TOL
    assert not sol.soft and sol.max_violation_m <= TOL
    # the vehicle stays behind the crossing point during the horizon
    assert sol.vehicle_states[:, 0].max() < 0.0


def test_tracks_v_ref_when_pedestrian_far(explicit: MpcProblem) -> None:
    sol = solve_fresh(explicit, 0.0, 4.0, PedestrianInputs.single(80.0, -3.0, 1.4))
    assert sol.success
    assert not sol.decision_open
    assert sol.accelerations[0] > 0.5
    assert sol.vehicle_states[-1, 1] == pytest.approx(PRM.v_ref, abs=0.3)


@pytest.mark.parametrize(("x", "v"), [(-8.0, 4.0), (-10.0, 6.0)])
def test_intention_lowering_lets_vehicle_pass_waiting_pedestrian(
    explicit: MpcProblem, x: float, v: float
) -> None:
    def plan(intention: float) -> MpcSolution:
        ped = PedestrianInputs.single(0.0, -1.5, 0.0, w3_scale=intention,
                                      d_min=SPEC.d_min * intention)
        return solve_fresh(explicit, x, v, ped)

    full, low = plan(1.0), plan(0.3)
    assert full.success and low.success
    assert full.vehicle_states[-1, 0] < 0.0  # yields: stays before the pedestrian
    assert low.vehicle_states[-1, 0] > 2.0  # lowered w3, d_min: passes
    assert full.min_distance_m >= SPEC.d_min - TOL
    assert low.min_distance_m >= 0.3 * SPEC.d_min - TOL


def test_implicit_waiting_pedestrian_and_lowering() -> None:
    problem = MpcProblem(SPEC, "implicit", 1)
    still = np.tile([0.0, -1.5], (N + 1, 1))

    def plan(intention: float) -> MpcSolution:
        ped = PedestrianInputs.single(0.0, -1.5, 0.0, predicted=still, w3_scale=intention,
                                      d_min=SPEC.d_min * intention)
        return solve_fresh(problem, -8.0, 4.0, ped)

    full, low = plan(1.0), plan(0.3)
    assert full.success and low.success
    assert full.pedestrian_y is None
    assert full.vehicle_states[:, 0].max() < 0.0
    assert full.min_distance_m >= SPEC.d_min - TOL
    assert low.vehicle_states[-1, 0] > 2.0


def test_mixed_and_multi_pedestrian_variants() -> None:
    t = np.arange(N + 1) * SPEC.dt
    pred = np.stack([np.zeros(N + 1), -3.0 + 1.2 * t], axis=-1)
    for kind in ("explicit", "implicit"):
        problem = MpcProblem(SPEC, kind, 1, mixed=True)
        sol = problem.solve(-10.0, 6.0, PedestrianInputs.single(0.0, -3.0, 1.2, predicted=pred))
        assert sol.success, (kind, sol.status)
        assert_bounds(sol)
        assert sol.min_distance_m >= SPEC.d_min - TOL
    two = MpcProblem(SPEC, "explicit", 2)
    peds = PedestrianInputs(x=[0.0, 6.0], y=[-1.5, 2.0], vy=[1.2, -1.0], heading=[1, -1])
    sol = two.solve(-10.0, 6.0, peds)
    assert sol.success and sol.pedestrian_positions.shape == (2, N + 1, 2)
    assert sol.min_distance_m >= SPEC.d_min - TOL
    assert sol.pedestrian_y is not None and sol.pedestrian_y[1, -1] < 2.0  # walks towards -y
    none = MpcProblem(SPEC, "explicit", 0)
    sol = none.solve(0.0, 3.0)
    assert sol.success and sol.accelerations[0] > 0.0


def test_infeasible_start_is_soft_not_a_crash(explicit: MpcProblem) -> None:
    # the pedestrian is already 1.8 m from the vehicle centre (< d_min)
    sol = solve_fresh(explicit, -1.5, 2.0, PedestrianInputs.single(0.0, -1.0, 0.5))
    assert sol.success, sol.status
    assert sol.soft and sol.max_violation_m > 0.5
    assert_bounds(sol)
    assert sol.accelerations[0] < 0.0  # stands still rather than passing close


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    ("x", "v", "ped", "match"),
    [
        (math.nan, 6.0, PedestrianInputs.single(0.0, -3.0), "x_veh"),
        (0.0, math.inf, PedestrianInputs.single(0.0, -3.0), "v_veh"),
        (0.0, 6.0, PedestrianInputs.single(0.0, math.nan), r"pedestrians\.y\[0\]=nan"),
        (0.0, 6.0, PedestrianInputs.single(0.0, -3.0, vy=math.nan), r"pedestrians\.vy\[0\]"),
        (0.0, 6.0, PedestrianInputs.single(0.0, -3.0, d_min=-1.0), r"pedestrians\.d_min\[0\]"),
        (0.0, 6.0, PedestrianInputs(x=[0.0, 1.0], y=[-3.0, -3.0]), "shape"),
        (0.0, 15.0, PedestrianInputs.single(0.0, -3.0), "v_veh"),
        (0.0, 6.0, None, "pedestrians"),
    ],
)
def test_invalid_inputs_raise_naming_value(
    explicit: MpcProblem, x: float, v: float, ped: PedestrianInputs | None, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        explicit.solve(x, v, ped)


def test_implicit_requires_prediction() -> None:
    problem = MpcProblem(SPEC, "implicit", 1)
    with pytest.raises(ValueError, match="predicted"):
        problem.solve(0.0, 6.0, PedestrianInputs.single(0.0, -3.0))
    bad = np.zeros((N + 1, 2))
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"predicted\[\(0, 3, 1\)\]"):
        problem.solve(0.0, 6.0, PedestrianInputs.single(0.0, -3.0, predicted=bad))


def test_bad_construction() -> None:
    with pytest.raises(ValueError, match="kind"):
        MpcProblem(SPEC, "magic", 1)
    with pytest.raises(ValueError, match="n_pedestrians"):
        MpcProblem(SPEC, "explicit", -1)


# -------------------------------------------------------------------- failures
@pytest.mark.parametrize("fault", ["status", "nan"])
def test_forced_failure_is_reported_without_nan(fault: str) -> None:
    problem = MpcProblem(SPEC, "explicit", 1, backend=failing(fault))  # type: ignore[arg-type]
    ped = PedestrianInputs.single(0.0, -1.0, 1.4)
    for _ in range(3):  # repeated failures must not poison the warm start
        sol = problem.solve(-8.0, 6.0, ped)
        assert not sol.success
        assert sol.status in ("Injected_Failure", "no_attempt") or "non-finite" in sol.status
        for arr in (sol.accelerations, sol.vehicle_states, sol.pedestrian_positions):
            assert np.all(np.isfinite(arr))
        warm = problem.multistart.warm
        assert warm is None or np.all(np.isfinite(warm.u))


def test_recovers_after_failure() -> None:
    problem = MpcProblem(SPEC, "explicit", 1, backend=failing(None))
    assert isinstance(problem.backend, FaultyBackend)
    ped = PedestrianInputs.single(0.0, -1.0, 1.4)
    first = problem.solve(-8.0, 6.0, ped)
    problem.backend.fault = "nan"
    assert not problem.solve(-7.4, 5.7, ped).success
    problem.backend.fault = None
    again = problem.solve(-6.9, 5.1, ped)
    assert first.success and again.success


def test_shifted_repeats_last_input(explicit: MpcProblem) -> None:
    sol = solve_fresh(explicit, -8.0, 6.0, PedestrianInputs.single(0.0, -1.0, 1.4))
    sh = shifted(sol)
    assert sh.accelerations.shape == (N,)
    np.testing.assert_allclose(sh.accelerations[:-1], sol.accelerations[1:])
    assert sh.accelerations[-1] == sol.accelerations[-1]
    np.testing.assert_allclose(sh.vehicle_states[:-1], sol.vehicle_states[1:])
    assert sh.vehicle_states[-1, 1] >= 0.0
    assert sh.status.startswith("shifted:") and sh.solve_time_s == 0.0
    assert sh.pedestrian_positions.shape == sol.pedestrian_positions.shape


# ------------------------------------------------------------------- reference
STATES = [
    (-12.5, 6.0, 0.0, -3.5, 1.4),  # paper start: goes first
    (-8.0, 6.0, 0.0, -1.0, 1.4),  # about to cross: yields
    (-10.0, 6.0, 1.8, -2.2, 1.39),
    (-6.0, 3.0, 0.0, -1.5, 0.0),  # waiting at the kerb
]


@pytest.mark.parametrize("state", STATES)
def test_fast_and_reference_agree(
    explicit: MpcProblem, reference: MpcProblem, state: tuple
) -> None:
    x, v, xp, y, vy = state
    ped = PedestrianInputs.single(xp, y, vy)
    fast = solve_fresh(explicit, x, v, ped)
    ref = solve_fresh(reference, x, v, ped)
    assert fast.success and ref.success, (fast.status, ref.status)
    assert fast.cost == pytest.approx(ref.cost, rel=0.02, abs=0.05)
    # both costs evaluated on the same function (no slack term: feasible plans)
    cf = explicit.evaluate_cost(fast.accelerations, x, v, ped)
    cr = explicit.evaluate_cost(ref.accelerations, x, v, ped)
    assert cf == pytest.approx(cr, rel=0.02, abs=0.05)
    np.testing.assert_allclose(fast.accelerations[:3], ref.accelerations[:3], atol=0.3)


def test_one_shot_reference_helper() -> None:
    sol = solve_reference(SPEC, "explicit", -12.5, 6.0, PedestrianInputs.single(0.0, -3.5, 1.4))
    assert sol.success and sol.accelerations.shape == (N,)


def test_closed_loop_short_matches_reference(
    explicit: MpcProblem, reference: MpcProblem
) -> None:
    def run(problem: MpcProblem) -> float:
        problem.reset()
        xv, vv, xp, y, vy, cost = -12.5, 6.0, 0.3, -2.6, 1.3, 0.0
        for _ in range(25):
            sol = problem.solve(xv, vv, PedestrianInputs.single(xp, y, vy))
            assert sol.success, sol.status
            u = float(sol.accelerations[0])
            y, vy = simulate_pedestrian(SPEC, xv, vv, xp, y, vy)
            xv, vv = xv + vv * SPEC.dt + 0.5 * u * SPEC.dt**2, vv + SPEC.dt * u
            cost += PRM.w_acc * u * u + PRM.w_speed * (vv - PRM.v_ref) ** 2
            cost += PRM.w_dist / ((xv - xp) ** 2 + y**2 + PRM.dist_sq_floor) ** 2
            assert math.hypot(xv - xp, y) >= SPEC.d_min - 0.05
        return cost

    assert run(explicit) == pytest.approx(run(reference), rel=0.02)


def test_problem_is_built_once(explicit: MpcProblem) -> None:
    backend = explicit.backend
    assert isinstance(backend, SqpBackend)
    solvers = dict(backend.solvers)
    explicit.solve(-12.5, 6.0, PedestrianInputs.single(0.0, -3.5, 1.4))
    assert all(backend.solvers[k] is v for k, v in solvers.items())
