"""Parameters of the pedestrian-aware MPC (paper eq. 1-8), in one frozen object.

Every value the paper leaves open is chosen here, with its unit and the reason.
Validation happens in ``__post_init__``; a bad value raises :class:`ValueError`
naming the field, the value and the allowed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from negotiation.validation import require_interval

# field name -> (lower, upper, lower inclusive, upper inclusive)
_RANGES: dict[str, tuple[float, float, bool, bool]] = {
    "horizon_steps": (1, 200, True, True),
    "w_acc": (0.0, 1e6, False, True),
    "w_speed": (0.0, 1e6, True, True),
    "w_dist": (0.0, 1e8, True, True),
    "v_ref": (0.0, 30.0, True, True),
    "d_min_margin": (0.0, 10.0, True, True),
    "d_min": (0.0, 20.0, True, True),
    "ped_character": (-10.0, 10.0, True, True),
    "ped_v_ref": (0.0, 5.0, False, True),
    "ttc_speed_eps": (0.0, 5.0, False, True),
    "dist_sq_floor": (0.0, 10.0, False, True),
    "slack_l1_weight": (0.0, 1e9, False, True),
    "slack_l2_weight": (0.0, 1e9, False, True),
    "max_sqp_iter": (0, 1000, True, True),
    "soft_max_sqp_iter": (0, 1000, True, True),
    "tol_primal": (0.0, 1.0, False, True),
    "tol_dual": (0.0, 10.0, False, True),
    "min_step": (0.0, 1.0, True, True),
    "switch_tolerance": (0.0, 1.0, True, True),
    "yield_margin": (0.0, 10.0, True, True),
    "ref_max_iter": (1, 10000, True, True),
    "alt_retry_steps": (0, 1000, True, True),
    "a_comfort": (-15.0, 0.0, True, False),
    "contingency_shared_steps": (1, 200, True, True),
    "contingency_min_weight": (0.0, 0.5, True, True),
    "contingency_emergency_belief": (0.0, 1.0, True, True),
    "terminal_deceleration": (0.0, 15.0, True, True),
    "terminal_margin": (0.0, 10.0, True, True),
    "band_lateral_margin": (0.0, 10.0, True, True),
    "band_stop_margin": (0.0, 10.0, True, True),
}

TERMINAL_BRANCHES = ("nominal", "contingency", "both")
"""The branches of a mixed problem that carry the terminal stop condition."""

_INT_FIELDS = frozenset(
    {"horizon_steps", "max_sqp_iter", "soft_max_sqp_iter", "ref_max_iter", "alt_retry_steps",
     "contingency_shared_steps"}
)


@dataclass(frozen=True, slots=True)
class MpcParams:
    """Parameters of the explicit/implicit pedestrian MPC.

    Defaults (untuned; the Optuna tuning of ``w_acc, w_speed, w_dist`` is done
    elsewhere) make the vehicle cruise at ``v_ref`` and yield to a pedestrian
    whose predicted path comes within ``d_min`` of the vehicle's path.
    """

    # --- horizon -------------------------------------------------------
    horizon_steps: int = 30  # N [-]: prediction steps (brief: N = 30; 3 s at dt = 0.1 s)
    # --- cost weights, eq. (4)-(5) -------------------------------------
    w_acc: float = 1.0  # w1 [1/(m/s^2)^2]: on u(i)^2, i = 0..N-1
    w_speed: float = 1.0  # w2 [1/(m/s)^2]: on (v(i) - v_ref)^2, i = 1..N
    # w3 [m^4]: on (1/d^2)^2, i = 1..N.  At d = d_min = 2.5 m one step costs
    # 300/39 = 7.7, about the speed cost of running 2.8 m/s slow for one step,
    # so passing close is discouraged but the hard d_min decides yielding.
    w_dist: float = 300.0
    # --- vehicle -------------------------------------------------------
    # [m/s]: equals the paper's mean initial speed 6.0 m/s (21.6 km/h, a
    # shared-space speed), so an undisturbed vehicle holds its start speed.
    # (The speed and acceleration limits and the step are the scenario's
    # ``VehicleParams`` and ``dt``: ``ProblemSpec`` takes them at build time.)
    v_ref: float = 6.0
    # [m]: clearance of the minimum centre distance of eq. (6c) ahead of the bumper:
    # d_min = L/2 + r + d_min_margin (``ProblemSpec.d_min``; 4 m vehicle, 0.27 m body:
    # 2.5 m). Beside the car it is conservative (W/2 + r = 1.17 m needed): a pedestrian
    # waiting at the kerb (|y| = 1.5 m) blocks the vehicle unless intention lowering,
    # eq. (8), scales d_min below 1.5 m, which is the paper's deadlock remedy.
    d_min_margin: float = 0.23
    # [m]: d_min itself, set to override the derived one (the sweep's d_min knob); None:
    # derived from the vehicle's length and the body radius as above
    d_min: float | None = None
    # --- explicit pedestrian model, eq. (1)-(2) ------------------------
    # c [s]: the pedestrian walks at half of v_ref when the vehicle arrives
    # 1 s after them (TTC = 1 s); c > 0 is a cautious character.
    ped_character: float = 1.0
    ped_v_ref: float = 1.4  # [m/s]: default pedestrian reference speed
    # [m/s]: TTC divides by sqrt(v^2 + eps^2) instead of v, so v -> 0 is smooth
    # (error at 6 m/s: 0.014 %; at standstill the vehicle "arrives" after
    # distance/eps, i.e. practically never).
    ttc_speed_eps: float = 0.1
    # [m^2]: added to dx^2 + dy^2 in the eq. (5c) denominator so the cost stays
    # finite when an (infeasible) plan reaches zero distance.
    dist_sq_floor: float = 0.01
    # --- soft distance constraint, dx^2 + dy^2 + s >= d_min^2, s >= 0 -----
    # (one slack per pedestrian in the primary problem, one per step in the
    # fallback).  [1/m^2]: exact L1 penalty; in closed loops the multipliers of
    # the distance rows of feasible plans sum to <= ~1e3, so 1e5 leaves margin.
    slack_l1_weight: float = 1e5
    slack_l2_weight: float = 1e3  # [1/m^4]: quadratic penalty, penalises depth
    # --- solver --------------------------------------------------------
    max_sqp_iter: int = 15  # SQP iteration cap of the fast solver per attempt
    # SQP iteration cap of the per-step-slack fallback (its QPs are larger;
    # d_min is violated anyway, the plan is ranked by speed-weighted violation)
    soft_max_sqp_iter: int = 6
    # Real-time-iteration semantics: an attempt stopped by the iteration cap
    # counts as successful (status "Maximum_Iterations_Exceeded:feasible") if
    # its plan satisfies every constraint with zero slack.  A converged plan
    # that violates d_min is never preferred over such a feasible plan.
    accept_feasible_iterate: bool = True
    tol_primal: float = 1e-4  # [m^2 | m/s]: SQP primal infeasibility tolerance
    # [m/s^2]: SQP stationarity tolerance per unit of w_acc: the solver stops once the
    # Lagrangian gradient is below tol_dual * w_acc, so the input error it leaves, about
    # tol_dual / 2 (the cost's least curvature is 2 w_acc), is the same whatever the
    # weights (the Gauss-Newton SQP converges linearly; the hard-state corpus test
    # checks the plans against Ipopt at tol 1e-8)
    tol_dual: float = 0.2
    # [m/s^2]: SQP stops ("Search_Direction_Becomes_Too_Small", accepted if the
    # point is feasible) when the QP step's largest input change is below this
    min_step: float = 0.02
    multistart: bool = True  # also solve from the opposite (yield/go) guess
    # re-solve with one slack per step if no attempt is free of d_min violation
    soft_fallback: bool = True
    # [-]: a candidate from a fresh guess replaces the warm-started plan only if
    # its cost is lower by more than this fraction (avoids plan chattering).
    switch_tolerance: float = 0.01
    yield_margin: float = 0.5  # [m]: the yield guess stops this far before d_min
    # [steps]: after the heuristic opposite-class guess converged to the warm
    # plan's class (no distinct alternative), skip it for this many steps
    alt_retry_steps: int = 2
    ref_max_iter: int = 3000  # Ipopt iteration cap of the reference
    # --- comfort bound and contingency branch ---------------------------
    # [m/s^2]: lower input bound of every solve; relaxed to a_min only when no clean plan
    # (within d_min) exists under it. |a_max| enters J one to one, and a 3 m/s^2 stop from
    # 6 m/s takes 6 m: enough for every pedestrian seen in time (bounded below by a_min).
    a_comfort: float = -3.0
    # [m/s^2]: intermediate lower input bounds, strictly decreasing and below a_comfort,
    # tried in turn before a_min when no clean plan exists under a_comfort (each stage:
    # the first guesses only, no heuristics, so at most 3 solves per step): a belief that
    # crosses contingency_emergency_belief in one step otherwise sends the plan straight to
    # full braking. Bounds at or below a_min are skipped. (): relax straight to a_min
    comfort_relaxation: tuple[float, ...] = ()
    # [steps]: inputs the contingency branch shares with the nominal plan (mixed problems:
    # only these are committed before the branch must be able to keep d_min on its own;
    # capped at horizon_steps)
    contingency_shared_steps: int = 1
    # [-]: least cost weight of the contingency branch, so its inputs stay well conditioned
    # when the non-reactive hypothesis is unlikely (the branch's weight is its belief)
    contingency_min_weight: float = 0.1
    # [-]: while the contingency branch's belief weight is below this, its own inputs may
    # brake fully (a_min: an emergency stop option for an unlikely non-reactive pedestrian,
    # binding late); at or above it they obey the comfort bound (a likely one gets a
    # comfortable stop). 0: always the comfort bound
    contingency_emergency_belief: float = 0.0
    # --- terminal condition -------------------------------------------------
    # [m/s^2]: at the horizon's end a branch must be able to stop, braking at this, short of
    # the d_min circle (``terminal_margin`` before it) of every pedestrian still within d_min
    # of its path, unless it has passed the pedestrian: the horizon (3 s) is shorter than a
    # walker's 3.6 s through the circle, so a plan may end at speed against an occupied
    # circle. 0: off (the paper has no terminal condition)
    terminal_deceleration: float = 0.0
    terminal_margin: float = 0.5  # [m]: the terminal stop line lies this far before the circle
    # which branches carry it: "nominal", "contingency" or "both" (mixed problems; without a
    # contingency branch the one plan carries it)
    terminal_branch: str = "contingency"
    # --- stop short of a body in the path band ---------------------------------
    # mixed problems: at every step at which a pedestrian the contingency branch is kept for
    # has its body in the path band (|y| <= W/2 + r + band_lateral_margin; observed at the
    # first step, then its constant-velocity prediction), the branch's front can stop,
    # braking fully (a_min), band_stop_margin short of the body, unless it has passed it
    # (``Formulation.band_stop_rows``). The on-path check (``agents/safety.py``) asks this of
    # every executed command: without the rows a plan that keeps d_min from a walker crossing
    # ahead can come so close that the check brakes fully, |a_max| 6 m/s^2 in J. False: off
    # (the paper has only d_min)
    band_stop: bool = False
    band_lateral_margin: float = 0.3  # [m]: at least the on-path check's (0.3 m)
    # [m]: the on-path check's 0.2 m plus 0.05 m: a row the solver meets to its tolerance
    # would otherwise fail the exact check by less than a millimetre, and it brakes fully
    band_stop_margin: float = 0.25

    def __post_init__(self) -> None:
        """Check every field's type and range; raise ValueError on a bad one."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("multistart", "soft_fallback", "accept_feasible_iterate", "band_stop"):
                if not isinstance(value, bool):
                    raise ValueError(f"MpcParams.{f.name}={value!r} must be a bool")
                continue
            if f.name == "d_min" and value is None:
                continue
            if f.name == "comfort_relaxation":
                self._check_comfort_relaxation(value)
                continue
            if f.name == "terminal_branch":
                if value not in TERMINAL_BRANCHES:
                    raise ValueError(
                        f"MpcParams.terminal_branch={value!r} must be one of {TERMINAL_BRANCHES}"
                    )
                continue
            if f.name in _INT_FIELDS:
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ValueError(f"MpcParams.{f.name}={value!r} must be an int")
            elif isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"MpcParams.{f.name}={value!r} must be a real number")
            lo, hi, lo_inc, hi_inc = _RANGES[f.name]
            require_interval(
                f"MpcParams.{f.name}", value, lo, hi, low_open=not lo_inc, high_open=not hi_inc
            )

    def _check_comfort_relaxation(self, value: object) -> None:
        """The relaxation bounds: a tuple of reals, strictly decreasing, below a_comfort."""
        allowed = "a tuple of finite reals in [-15, a_comfort), strictly decreasing"
        if not isinstance(value, tuple) or any(
                isinstance(b, bool) or not isinstance(b, (int, float)) for b in value):
            raise ValueError(f"MpcParams.comfort_relaxation={value!r} must be {allowed}")
        bounds = [float(self.a_comfort), *(float(b) for b in value)]
        if any(not math.isfinite(b) or b < -15.0 for b in bounds[1:]) or any(
                lo >= hi for hi, lo in zip(bounds, bounds[1:], strict=False)):
            raise ValueError(f"MpcParams.comfort_relaxation={value!r} must be {allowed}")
