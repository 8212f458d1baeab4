"""Inputs and outputs of one MPC solve, and the shifted plan of the caller's fallback."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from negotiation.dynamics import double_integrator

FloatArray: TypeAlias = NDArray[np.float64]

# ---------------------------------------------------------------------------
# inputs and outputs
# ---------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class PedestrianInputs:
    """Per-pedestrian inputs of one solve; every array has length K.

    Attributes:
        x: position along the road [m] (constant over the horizon, explicit).
        y: lateral position [m]; the vehicle path is y = 0.
        vy: lateral speed [m/s] (default 0).
        v_ref: reference walking speed [m/s] (default ``params.ped_v_ref``).
        w3_scale: factor on w3 for this pedestrian [-], eq. (7) (default 1).
        d_min: minimum centre distance [m], eq. (8) (default ``ProblemSpec.d_min``).
        heading: +1 walks towards +y, -1 towards -y (default +1).
        vx: speed along the road [m/s], used by the constant-velocity
            prediction only (default 0).
        predicted: (K, N+1, 2) positions [x, y] [m] at steps 0..N; required
            for ``implicit`` (row 0 is the current position, rows 1..N enter).
        cv_predicted: (K, N+1, 2) constant-velocity positions for ``mixed``;
            default ``(x + vx t, y + vy t)``.
        d_min_contingency: minimum centre distance [m] of the contingency branch
            against the constant-velocity prediction (``mixed``; default ``d_min``;
            0 switches the branch's constraint off for a pedestrian whose
            non-reactive hypothesis is no longer plausible).
        contingency_weight: cost weight in [0, 1] of the contingency branch
            (``mixed``; the belief in the non-reactive hypothesis; default 0.5),
            kept within ``params.contingency_min_weight`` of 0 and 1; the nominal
            branch gets the rest.
    """

    x: ArrayLike
    y: ArrayLike
    vy: ArrayLike | None = None
    v_ref: ArrayLike | None = None
    w3_scale: ArrayLike | None = None
    d_min: ArrayLike | None = None
    heading: ArrayLike | None = None
    vx: ArrayLike | None = None
    predicted: ArrayLike | None = None
    cv_predicted: ArrayLike | None = None
    d_min_contingency: ArrayLike | None = None
    contingency_weight: float | None = None

    @classmethod
    def single(cls, x: float, y: float, vy: float = 0.0, **kwargs: Any) -> PedestrianInputs:
        """Inputs for one pedestrian from scalars (other fields as keyword scalars)."""
        wrapped: dict[str, Any] = {}
        for key, value in kwargs.items():
            if value is None:
                wrapped[key] = None
            elif key in ("predicted", "cv_predicted"):
                wrapped[key] = np.asarray(value, dtype=float)[None]
            elif key == "contingency_weight":
                wrapped[key] = value
            else:
                wrapped[key] = [value]
        return cls(x=[x], y=[y], vy=[vy], **wrapped)


@dataclass(frozen=True, slots=True)
class MpcSolution:
    """Result of one MPC solve.

    Attributes:
        accelerations: (N,) planned inputs u(0..N-1) [m/s^2].
        vehicle_states: (N+1, 2) predicted [x [m], v [m/s]] at steps 0..N.
        pedestrian_positions: (K, N+1, 2) [x, y] [m] the plan was made against
            (explicit: model prediction; implicit: the given prediction).
        pedestrian_y: (K, N+1) predicted y [m] (explicit), else None.
        cost: objective value (eq. 4-5, plus slack penalty if soft) [-].
        success: True only if the solver reported success and every value is
            finite; never use a plan with ``success=False``.
        status: solver status string of the chosen attempt (``rejected`` or
            ``no_attempt`` if none succeeded).
        iterations: SQP (or Ipopt) iterations of the chosen attempt.
        solve_time_s: wall time of the whole ``solve`` call [s].
        candidate: initial guess of the chosen attempt: ``warm``, ``go``,
            ``rush``, ``yield``, ``go-tracked`` or ``yield-tracked``.
        n_solves: NLP solves run in this call.
        total_iterations: iterations summed over all attempts.
        soft: True if the plan violates d_min (a slack is active).
        max_violation_m: largest d_min - distance over the plan [m] (>= 0).
        min_distance_m: smallest predicted centre distance [m] (inf if K = 0).
        decision_open: whether the yield/go multistart was active.
        dt: step [s].
        plan_cost: objective of eq. (4)-(5) of the plan without the slack penalty
            (the belief-weighted sum of both branches if mixed) [-].
        contingency_states: (N+1, 2) [x [m], v [m/s]] of the contingency branch
            (``mixed``: it shares the first ``contingency_shared_steps`` inputs and
            keeps its d_min from the constant-velocity prediction), else None.
    """

    accelerations: FloatArray
    vehicle_states: FloatArray
    pedestrian_positions: FloatArray
    pedestrian_y: FloatArray | None
    cost: float
    success: bool
    status: str
    iterations: int
    solve_time_s: float
    candidate: str = "warm"
    n_solves: int = 1
    total_iterations: int = 0
    soft: bool = False
    max_violation_m: float = 0.0
    min_distance_m: float = math.inf
    decision_open: bool = False
    dt: float = 0.1
    contingency_states: FloatArray | None = None
    plan_cost: float = math.inf


def shifted(previous: MpcSolution) -> MpcSolution:
    """Shift a plan one step ahead for the caller's fallback (repeat last input).

    The vehicle trajectory is extended by one step of the double integrator with the
    last input (stopping within the step rather than reversing); pedestrian rows
    repeat their last position.

    Args:
        previous: the plan computed one step earlier.

    Returns:
        A plan of the same shapes, status ``"shifted:<old status>"``, zero
        solve time and iterations, ``success`` as in ``previous``.
    """
    u = np.append(previous.accelerations[1:], previous.accelerations[-1])
    xs = previous.vehicle_states
    x_n, v_n = xs[-1]
    u_last = float(previous.accelerations[-1])
    _, v_end = double_integrator(x_n, v_n, u_last, previous.dt)
    v_next = max(v_end, 0.0)
    dt_eff = previous.dt
    if v_end < 0.0 and u_last < 0.0:
        dt_eff = -v_n / u_last  # stops within the step
    x_next, _ = double_integrator(x_n, v_n, u_last, dt_eff)
    states = np.vstack([xs[1:], [[x_next, v_next]]])
    ped = previous.pedestrian_positions
    ped_s = np.concatenate([ped[:, 1:], ped[:, -1:]], axis=1) if ped.size else ped.copy()
    py = previous.pedestrian_y
    py_s = None if py is None else np.concatenate([py[:, 1:], py[:, -1:]], axis=1)
    return MpcSolution(
        accelerations=frozen_copy(u),
        vehicle_states=frozen_copy(states),
        pedestrian_positions=frozen_copy(ped_s),
        pedestrian_y=None if py_s is None else frozen_copy(py_s),
        cost=previous.cost,
        success=previous.success,
        status=f"shifted:{previous.status}",
        iterations=0,
        solve_time_s=0.0,
        candidate=previous.candidate,
        n_solves=0,
        total_iterations=0,
        soft=previous.soft,
        max_violation_m=previous.max_violation_m,
        min_distance_m=previous.min_distance_m,
        decision_open=previous.decision_open,
        dt=previous.dt,
        plan_cost=previous.plan_cost,
        contingency_states=None if previous.contingency_states is None else frozen_copy(
            np.vstack([previous.contingency_states[1:], previous.contingency_states[-1:]])),
    )


def frozen_copy(a: Any) -> FloatArray:
    """Return a read-only float64 copy of ``a``."""
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def readonly(a: FloatArray) -> FloatArray:
    """Mark a freshly allocated array read-only and return it (no copy)."""
    a.setflags(write=False)
    return a
