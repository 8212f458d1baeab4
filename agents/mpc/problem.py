"""Pedestrian-aware vehicle MPC (paper eq. 1-8): the fast SQP core (Ipopt reference: reference.py).

The vehicle drives along +x on the line y = 0; pedestrian k walks along +y
(``heading = -1`` mirrors a pedestrian coming from +y).  One builder serves

* ``explicit``: pedestrian k's lateral state (y_k, vy_k) is predicted inside the
  optimisation with the sigmoid model of eq. (1)-(2), so the plan accounts for
  the pedestrian reacting to the vehicle (eq. 3);
* ``implicit``: pedestrian positions over the horizon are parameters (e.g. a
  social-force prediction, eq. 9-10); the dynamics are the vehicle's only;
* ``mixed=True``: a contingency (branch) MPC (Alsterda et al. 2019; Chen et
  al. 2022): a second input sequence shares the first ``contingency_shared_steps``
  inputs with the nominal plan and must keep its own ``d_min`` from each
  pedestrian's constant-velocity prediction (the non-reactive hypothesis; d_min
  0 switches a pedestrian's branch constraint off). The objective is the
  belief-weighted sum ``(1 - P) J_nominal + P J_contingency`` (P floored at
  ``contingency_min_weight``). So the committed input keeps a stop possible
  against a pedestrian who may not react, without planning the whole horizon
  for it.

Comfort bound
    Every solve first bounds the inputs below by ``a_comfort`` (3 m/s^2 by
    default); only if no clean plan (within d_min) exists under it is the
    bound relaxed to ``a_min`` and the staged solve repeated. The contingency
    branch's own inputs may brake fully while its belief weight is below
    ``contingency_emergency_belief``.

Solver (:class:`MpcProblem`)
    Single shooting: the decision variables are the N accelerations (plus
    slacks); vehicle and pedestrian states are explicit functions of them in
    one CasADi SX graph.  ``sqpmethod`` with the dense active-set QP solver
    ``daqp`` and a Gauss-Newton Hessian (``hess_lag``: the cost is a sum of
    squares, J^T J is positive definite, no convexification; mixed: the two
    branches' constant linear parts scaled by their belief weights) is built
    once per problem.  Its convergence needs well-conditioned weights: with
    ``w_speed / w_acc`` ~ 1000 it failed on the yield branch of 98 % of sampled
    fallback states (issue 11), so the tuning spaces bound the ratio to <= 20.
    Each solve writes parameters and the warm start (previous plan and
    multipliers shifted one step) into persistent numpy buffers bound with
    ``Function.buffer()`` (building ``DM`` arguments costs ~17 us each, more
    than a warm SQP iteration), then checks status, finiteness and
    feasibility.  Stops: ``tol_dual``, ``min_step`` (small QP step,
    "Search_Direction_Becomes_Too_Small") or ``max_sqp_iter``; with
    ``accept_feasible_iterate`` an iterate stopped by the cap that satisfies
    every constraint is used (real-time-iteration semantics).  Rejected:
    exact Hessian (+ eigen-clip: 0.7 ms per iteration), regularised exact
    Hessian (10+ iterations), qrqp (very slow on the slacked QP), osqp/proxqp
    (slower), qpOASES (no faster), JIT (gains ~0.08 ms, needs a compiler).

Distance constraint, eq. (6c), soft-safe
    dx^2 + dy^2 + s_k >= d_min_k^2 with one slack s_k >= 0 per pedestrian
    (L-infinity layout), cost ``slack_l1_weight s + slack_l2_weight s^2``.
    The exact L1 penalty gives the hard-constraint solution whenever one
    exists, and every QP stays feasible from any initial guess (with hard
    constraints an infeasible guess made daqp fail and the SQP diverge).  If no
    attempt is free of violation (pedestrian already closer than d_min), the
    problem is re-solved with one slack per step (shared by all pedestrians,
    so the QP does not grow with K), and the plan
    with the least speed-weighted violation sum_i v(i) max(0, d_min - d(i))
    wins (standing close to a pedestrian is safer than passing close).  The
    solution reports ``soft=True`` and ``max_violation_m``; it never crashes.

Nonconvexity (yield vs. go first)
    Warm starting alone can lock the plan into one homotopy class.  While the
    decision is open (a pedestrian has not cleared the lane, the vehicle has
    not passed it, the conflict is within reach of the horizon) a second
    attempt runs from a plan of the other class: the tracked plan of that
    class from the previous step if there is one, else a heuristic (``yield``:
    constant deceleration to stop ``yield_margin`` before d_min of the nearest
    conflict; ``rush``: full acceleration).  If the heuristic converges into
    the warm plan's class, it is retried only after ``alt_retry_steps`` steps.
    The lower-cost successful plan wins; a fresh plan replaces the warm one
    only if it is cheaper by more than ``switch_tolerance`` (relative).  If no
    attempt is clean, the remaining heuristics (``rush``, ``go``, ``yield``)
    are tried before the soft fallback.  Cost: about 0.2-0.5 ms per step when
    the second attempt runs (one step in three without a tracked alternative).

Failure injection (tests)
    ``MpcProblem(..., fault_injection="status")`` marks every SQP attempt as
    failed; ``"nan"`` replaces the solver output with NaN before the checks.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, TypeAlias

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from negotiation.agents.mpc.model import (
    pedestrian_step,
    simulate_pedestrian,
    vehicle_step,
)
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.solution import (
    MpcSolution,
    PedestrianInputs,
    frozen_copy,
    readonly,
    shifted,
)

Kind: TypeAlias = Literal["explicit", "implicit"]
FaultInjection: TypeAlias = Literal["status", "nan"] | None
FloatArray: TypeAlias = NDArray[np.float64]

__all__ = [
    "Attempt",
    "Guess",
    "Kind",
    "MpcParams",
    "MpcProblem",
    "MpcSolution",
    "PedestrianInputs",
    "ProblemBase",
    "shifted",
    "simulate_pedestrian",
]

# Solver statuses accepted as success besides the solver's own success flag,
# provided the returned point satisfies every bound and constraint (checked).
# sqpmethod stops with "Search_Direction_Becomes_Too_Small" once the QP step is
# below ``MpcParams.min_step`` (the Gauss-Newton SQP converges linearly and can
# crawl for many iterations with steps of 0.01 m/s^2 that change nothing).
_ACCEPTED_STATUS = frozenset(
    {"Solve_Succeeded", "Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small"}
)
# per-pedestrian scalars in the parameter vector:
# x, y (heading coords), vy (heading coords), v_ref, w3 scale, d_min, d_min of the contingency
_PED_BASE = 7


@dataclass(slots=True)
class Attempt:
    """One NLP solve from one initial guess (internal)."""

    name: str
    w: FloatArray  # decision vector [u; s]
    cost: float
    ok: bool
    status: str
    iterations: int
    soft: bool
    lam_x: FloatArray | None = None
    lam_g: FloatArray | None = None


@dataclass(slots=True)
class Guess:
    """Initial guess (internal): inputs, optional duals, name."""

    name: str
    u: FloatArray
    lam_x: FloatArray | None = None
    lam_g: FloatArray | None = None


@dataclass(slots=True)
class _Context:
    """Per-solve decision context (internal)."""

    open: bool
    x_conflict: float  # nearest relevant conflict x [m] (nan if none)
    d_min: float  # its d_min [m]


class _Buffered:
    """Zero-copy evaluation of a CasADi Function through ``Function.buffer()``.

    Converting numpy arrays to ``DM`` costs about 17 us per argument, more than a
    warm-started SQP solve; the buffer binds persistent numpy arrays instead.
    Write inputs into ``args[i][:]``, call :meth:`__call__`, read ``res[j]``.
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        buf: Any
        buf, self._eval = fn.buffer()
        self._buf = buf
        self.args: list[FloatArray] = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.res: list[FloatArray] = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        # the buffers keep pointers into these arrays: never rebind them
        for i, a in enumerate(self.args):
            buf.set_arg(i, memoryview(a))  # type: ignore[arg-type]
        for i, r in enumerate(self.res):
            buf.set_res(i, memoryview(r))  # type: ignore[arg-type]

    def __call__(self) -> None:
        """Evaluate with the current contents of ``args`` into ``res``."""
        self._eval()

    def stats(self) -> dict[str, Any]:
        """Solver statistics of the last evaluation."""
        return dict(self._buf.stats())


# ---------------------------------------------------------------------------
# shared problem layout, guesses and selection
# ---------------------------------------------------------------------------
class ProblemBase:
    """Parameter layout, input validation, guesses and plan selection."""

    def __init__(
        self, params: MpcParams, kind: str, n_pedestrians: int, mixed: bool = False
    ) -> None:
        if kind not in ("explicit", "implicit"):
            raise ValueError(f"kind={kind!r} must be 'explicit' or 'implicit'")
        if isinstance(n_pedestrians, bool) or not isinstance(n_pedestrians, int):
            raise ValueError(f"n_pedestrians={n_pedestrians!r} must be an int in [0, 20]")
        if not 0 <= n_pedestrians <= 20:
            raise ValueError(f"n_pedestrians={n_pedestrians} is outside the allowed range [0, 20]")
        self.params = params
        self.kind: str = kind
        self.n_pedestrians = n_pedestrians
        self.mixed = bool(mixed)
        n = params.horizon_steps
        self._n = n
        self._stride = _PED_BASE + (2 * n if kind == "implicit" else 0) + (2 * n if mixed else 0)
        # mixed: a contingency branch against the constant-velocity prediction shares the
        # first ``shared`` inputs with the nominal plan; its own inputs follow u in w
        self._shared = min(params.contingency_shared_steps, n)
        self._nc = n - self._shared if mixed else 0
        self._nu = n + self._nc  # inputs in the decision vector
        # parameters: x0, v0, pedestrian blocks, then (mixed) the two branch weights
        self._np = 2 + n_pedestrians * self._stride + (2 if mixed else 0)
        # rows of the distance block: one per prediction per pedestrian per step
        self._n_pred = 1 + (1 if mixed else 0)
        self._m_dist = n_pedestrians * self._n_pred  # distance rows per step
        # g = [v(1..N); N blocks of distance rows; contingency speeds v_c(shared+1..N)]
        self._ng = n + n * self._m_dist + self._nc
        self._n_slack = {"none": 0, "linf": n_pedestrians, "step": n if n_pedestrians else 0}
        t = np.arange(n + 1) * params.dt
        self._t = t
        # x(N) = x0 + v0 T + sum_i wx_i u_i
        self._wx = params.dt * params.dt * (n - np.arange(n) - 0.5)
        self._primary_mode = "none"
        self._has_step_fallback = False
        self._warm: Guess | None = None  # chosen plan of the last step, shifted
        self._alt: Guess | None = None  # best plan of the other class, shifted
        self._cooldown = 0  # steps until the heuristic opposite guess is retried
        self._soft_streak = False  # the last chosen plan violated d_min
        # a plan whose largest slack exceeds this violates d_min [m^2]
        self._slack_tol = 10.0 * params.tol_primal
        self._last_pack: dict[str, Any] = {}
        self._input_floor = params.comfort_bound  # [m/s^2] lower input bound of this solve
        self._traj_fn = self._build_traj()
        self._traj_buf = _Buffered(self._traj_fn)
        self._plan_cost_fn = self._build_plan_cost()

    # ----------------------------------------------------------- packing
    def _pack(self, x_veh: float, v_veh: float, peds: PedestrianInputs | None) -> FloatArray:
        """Validate inputs and pack the parameter vector (see class docs)."""
        prm = self.params
        x0 = _finite_scalar("x_veh", x_veh)
        v0 = _finite_scalar("v_veh", v_veh)
        lo, hi = prm.v_init_range
        if not lo <= v0 <= hi:
            raise ValueError(
                f"v_veh={v0} is outside the allowed range [{lo:g}, {hi:g}] m/s "
                "(speed bounds infeasible at the first step)"
            )
        k_n, n = self.n_pedestrians, self._n
        p = np.empty(self._np)
        p[0], p[1] = x0, v0
        if k_n == 0:
            self._last_pack = {"x": np.zeros(0), "y": np.zeros(0), "heading": np.zeros(0),
                               "d_min": np.zeros(0), "pred": None, "cv": None,
                               "d_min_c": np.zeros(0)}
            return p
        if peds is None:
            raise ValueError(f"pedestrians is None but the problem has {k_n} pedestrians")

        def vec(name: str, default: float | None, lo_: float, hi_: float) -> FloatArray:
            raw = getattr(peds, name)
            if raw is None:
                if default is None:
                    raise ValueError(f"pedestrians.{name} is required")
                return np.full(k_n, float(default))
            try:
                arr = np.asarray(raw, dtype=float).reshape(-1)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"pedestrians.{name}={raw!r} is not numeric") from exc
            if arr.shape != (k_n,):
                raise ValueError(
                    f"pedestrians.{name} has shape {np.shape(raw)}, expected ({k_n},)"
                )
            bad = ~((arr >= lo_) & (arr <= hi_))  # also catches NaN
            if bad.any():
                j = int(np.argmax(bad))
                what = "is not finite" if not math.isfinite(arr[j]) else (
                    f"is outside the allowed range [{lo_:g}, {hi_:g}]"
                )
                raise ValueError(f"pedestrians.{name}[{j}]={arr[j]} {what}")
            return arr

        big = 1e6
        xs = vec("x", None, -big, big)
        ys = vec("y", None, -big, big)
        vys = vec("vy", 0.0, -10.0, 10.0)
        vrefs = vec("v_ref", prm.ped_v_ref, 0.05, 5.0)
        w3s = vec("w3_scale", 1.0, 0.0, 1e3)
        dmins = vec("d_min", prm.d_min, 0.0, 20.0)
        heads = vec("heading", 1.0, -1.0, 1.0)
        if np.any(np.abs(heads) != 1.0):
            raise ValueError(f"pedestrians.heading={heads.tolist()} must be +1 or -1")
        vxs = vec("vx", 0.0, -10.0, 10.0)
        dmins_c = vec("d_min_contingency", None, 0.0, 20.0) if (
            peds.d_min_contingency is not None) else dmins
        pred = self._traj_array(peds.predicted, "predicted", self.kind == "implicit")
        cv = None
        if self.mixed:
            cv = self._traj_array(peds.cv_predicted, "cv_predicted", False)
            if cv is None:
                cv = np.empty((k_n, n + 1, 2))
                cv[:, :, 0] = xs[:, None] + vxs[:, None] * self._t[None]
                cv[:, :, 1] = ys[:, None] + vys[:, None] * self._t[None]
        if self.mixed:
            weight = 0.5 if peds.contingency_weight is None else _finite_scalar(
                "pedestrians.contingency_weight", peds.contingency_weight)
            if not 0.0 <= weight <= 1.0:
                raise ValueError(
                    f"pedestrians.contingency_weight={weight} is outside the allowed range [0, 1]"
                )
            belief_weight = weight
            weight = min(max(weight, prm.contingency_min_weight), 1.0 - prm.contingency_min_weight)
            p[-2], p[-1] = 1.0 - weight, weight
        block = p[2 : 2 + k_n * self._stride].reshape(k_n, self._stride)  # a view
        block[:, :_PED_BASE] = np.column_stack(
            [xs, heads * ys, heads * vys, vrefs, w3s, dmins, dmins_c]
        )
        o = _PED_BASE
        if self.kind == "implicit":
            assert pred is not None
            block[:, o : o + 2 * n] = pred[:, 1:, :].reshape(k_n, -1)
            o += 2 * n
        if cv is not None:
            block[:, o : o + 2 * n] = cv[:, 1:, :].reshape(k_n, -1)
        self._last_pack = {"x": xs, "y": ys, "heading": heads, "d_min": dmins,
                           "pred": pred, "cv": cv, "v_ref": vrefs, "d_min_c": dmins_c,
                           "weight": belief_weight if self.mixed else 1.0}
        return p

    def _traj_array(self, raw: Any, name: str, required: bool) -> FloatArray | None:
        """Validate a (K, N+1, 2) prediction array."""
        if raw is None:
            if required:
                raise ValueError(f"pedestrians.{name} is required for kind={self.kind!r}")
            return None
        arr = np.asarray(raw, dtype=float)
        shape = (self.n_pedestrians, self._n + 1, 2)
        if arr.shape != shape:
            raise ValueError(f"pedestrians.{name} has shape {arr.shape}, expected {shape}")
        bad = np.argwhere(~np.isfinite(arr))
        if bad.size:
            idx = tuple(int(i) for i in bad[0])
            raise ValueError(f"pedestrians.{name}[{idx}]={arr[idx]} is not finite")
        return arr

    # -------------------------------------------------------- symbolic model
    def _model(self, u: Any, p: Any) -> dict[str, Any]:
        """Build the single-shooting model: states, distances, cost pieces.

        Args:
            u: (nu,) symbolic inputs [m/s^2]: the nominal plan u(0..N-1), then (mixed)
                the contingency branch's own inputs u_c(shared..N-1).
            p: packed parameter vector (SX or MX).

        Returns:
            dict with ``x``, ``v`` (lists, steps 0..N), ``xc``, ``vc`` (the contingency
            branch, equal to ``x``, ``v`` if not mixed), ``y``, ``vy`` (per pedestrian
            lists, explicit), ``d2`` (per step i = 1..N a list of (k, expression,
            d_min slot)), ``r_lin`` (linear residuals), ``r_dist``.
        """
        prm = self.params
        n, dt = self._n, prm.dt
        c, eps = prm.ped_character, prm.ttc_speed_eps
        k_n = self.n_pedestrians
        x, v = p[0], p[1]
        xc, vc = p[0], p[1]
        xs, vs, xcs, vcs = [x], [v], [xc], [vc]
        base = [2 + k * self._stride for k in range(k_n)]
        ys = [[p[b + 1]] for b in base]
        vys = [[p[b + 2]] for b in base]
        d2: list[list[tuple[int, Any, int]]] = []
        r_lin, r_dist = [], []
        sw1, sw2 = math.sqrt(prm.w_acc), math.sqrt(prm.w_speed)
        # belief-weighted branch costs (mixed): (1 - P) J_nominal + P J_contingency
        wn, wc = (ca.sqrt(p[self._np - 2]), ca.sqrt(p[self._np - 1])) if self.mixed else (1, 0)
        for i in range(n):
            if self.kind == "explicit":
                for k, b in enumerate(base):
                    # eq. (1)-(3): pedestrian state update uses the state at i
                    y1, vy1 = pedestrian_step(
                        ys[k][-1], vys[k][-1], x, v, p[b], p[b + 3], c, eps, dt
                    )
                    ys[k].append(y1)
                    vys[k].append(vy1)
            x, v = vehicle_step(x, v, u[i], dt)  # eq. (3): vehicle double integrator
            xs.append(x)
            vs.append(v)
            r_lin.append(wn * sw1 * u[i])  # eq. (5a): w1 u(i)^2, i = 0..N-1
            r_lin.append(wn * sw2 * (v - prm.v_ref))  # eq. (5b): w2 (v(i) - v_ref)^2, i = 1..N
            if self.mixed:
                uc = u[i] if i < self._shared else u[n + i - self._shared]
                xc, vc = vehicle_step(xc, vc, uc, dt)  # the contingency branch
                xcs.append(xc)
                vcs.append(vc)
                r_lin.append(wc * sw1 * uc)
                r_lin.append(wc * sw2 * (vc - prm.v_ref))
            row: list[tuple[int, Any, int]] = []
            for k, b in enumerate(base):
                o = b + _PED_BASE
                if self.kind == "explicit":
                    # eq. (6): dx = x_veh - x_ped, dy = y_veh - y_ped = -y_ped
                    row.append((k, (x - p[b]) ** 2 + ys[k][-1] ** 2, 5))
                else:
                    # eq. (9)-(10): distances to the given prediction
                    px, py = p[o + 2 * i], p[o + 2 * i + 1]
                    row.append((k, (x - px) ** 2 + py**2, 5))
                    o += 2 * n
                if self.mixed:
                    # the contingency branch against the constant-velocity prediction
                    qx, qy = p[o + 2 * i], p[o + 2 * i + 1]
                    row.append((k, (xc - qx) ** 2 + qy**2, 6))
            for k, e, slot in row:
                b = base[k]
                weight = wn if slot == 5 else wc
                # eq. (5c) with eq. (7): w3 * I_ped * (1/(dx^2+dy^2))^2
                r_dist.append(weight * ca.sqrt(prm.w_dist * p[b + 4]) / (e + prm.dist_sq_floor))
            d2.append(row)
        return {"x": xs, "v": vs, "xc": xcs, "vc": vcs, "y": ys, "vy": vys, "d2": d2,
                "r_lin": r_lin, "r_dist": r_dist, "base": base}

    def _traj(self, u: FloatArray, p: FloatArray) -> tuple[FloatArray, ...]:
        """Evaluate the trajectory: x, v (N+1,), y, vy (K, N+1) heading coords, xc, vc."""
        b = self._traj_buf
        b.args[0][:] = u
        b.args[1][:] = p
        b()
        k_n, n1 = self.n_pedestrians, self._n + 1
        # CasADi stores column-major: a (K, N+1) output is N+1 columns of K
        y = b.res[2].reshape(n1, k_n).T.copy()
        vy = b.res[3].reshape(n1, k_n).T.copy()
        return b.res[0].copy(), b.res[1].copy(), y, vy, b.res[4].copy(), b.res[5].copy()

    def _build_plan_cost(self) -> ca.Function:
        """Function (u, p) -> objective of eq. (4)-(5) without slack."""
        u = ca.SX.sym("u", self._nu)
        p = ca.SX.sym("p", self._np)
        _, f = self._constraints_and_cost(self._model(u, p), p, None)
        return ca.Function("mpc_cost", [u, p], [f])

    def _build_traj(self) -> ca.Function:
        """Function (u, p) -> x (N+1), v (N+1), y and vy (K, N+1), heading coords."""
        u = ca.SX.sym("u", self._nu)
        p = ca.SX.sym("p", self._np)
        m = self._model(u, p)
        outs = [ca.vertcat(*m["x"]), ca.vertcat(*m["v"])]
        if self.kind == "explicit" and self.n_pedestrians:
            outs.append(ca.horzcat(*[ca.vertcat(*yk) for yk in m["y"]]).T)
            outs.append(ca.horzcat(*[ca.vertcat(*vk) for vk in m["vy"]]).T)
        else:
            outs.append(ca.SX.zeros(self.n_pedestrians, self._n + 1))
            outs.append(ca.SX.zeros(self.n_pedestrians, self._n + 1))
        outs += [ca.vertcat(*m["xc"]), ca.vertcat(*m["vc"])]
        return ca.Function("mpc_traj", [u, p], [ca.densify(o) for o in outs])

    def _constraints_and_cost(
        self, m: dict[str, Any], p: Any, s: Any | None, mode: str = "none"
    ) -> tuple[Any, Any]:
        """Stack g = [v(1..N); distance rows] and the objective f.

        ``mode`` is the slack layout: ``none``, ``linf`` (one slack per
        pedestrian, shared by all its rows) or ``step`` (one per step, shared
        by all pedestrians).
        """
        prm = self.params
        g_v = m["v"][1:]  # eq. (6d): v_min <= v(i) <= v_max
        g_c = m["vc"][self._shared + 1 :] if self.mixed else []  # the same, contingency
        g_d = []
        for i, row in enumerate(m["d2"]):
            for k, e, slot in row:
                dmin = p[m["base"][k] + slot]
                gi = e - dmin * dmin  # eq. (6c): dx^2 + dy^2 >= d_min^2 (eq. 8 scales d_min)
                if s is not None and mode == "linf":
                    gi = gi + s[k]  # soft eq. (6c): dx^2 + dy^2 + s_k >= d_min^2
                elif s is not None and mode == "step":
                    gi = gi + s[i]  # dx^2 + dy^2 + s_i >= d_min^2
                g_d.append(gi)
        g = ca.vertcat(*g_v, *g_d, *g_c)
        f = ca.sumsqr(ca.vertcat(*m["r_lin"]))
        if m["r_dist"]:
            f = f + ca.sumsqr(ca.vertcat(*m["r_dist"]))
        if s is not None and s.numel():
            f = f + prm.slack_l1_weight * ca.sum1(s) + prm.slack_l2_weight * ca.sumsqr(s)
        return g, f

    def _bounds(self, mode: str) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """lbx, ubx (eq. 6e: a_min <= u <= a_max; s >= 0), lbg, ubg."""
        prm = self.params
        n, nu, nc = self._n, self._nu, self._nc
        ns = self._n_slack[mode]
        lbx = np.concatenate([np.full(nu, prm.a_min), np.zeros(ns)])
        ubx = np.concatenate([np.full(nu, prm.a_max), np.full(ns, np.inf)])
        nd = n * self._m_dist
        lbg = np.concatenate([np.full(n, prm.v_min), np.zeros(nd), np.full(nc, prm.v_min)])
        ubg = np.concatenate([np.full(n, prm.v_max), np.full(nd, np.inf), np.full(nc, prm.v_max)])
        return lbx, ubx, lbg, ubg

    # ------------------------------------------------------------- guesses
    def _simulate_inputs(self, x0: float, v0: float, policy: str, x_stop: float) -> FloatArray:
        """Inputs of a simple policy, respecting input and speed bounds.

        ``go``: u = (v_ref - v)/1 s; ``rush``: full acceleration (pass the
        conflict as early as possible); ``yield``: constant deceleration to stop
        at ``x_stop`` (full braking if already past it).
        """
        prm = self.params
        dt = prm.dt
        u = np.zeros(self._n)
        x, v = x0, v0
        floor = self._input_floor
        a_stop = floor
        if policy == "yield":
            gap = x_stop - x0
            a_stop = floor if gap <= 0.05 else max(floor, -v0 * v0 / (2.0 * gap))
        for i in range(self._n):
            if policy == "go":
                a = (prm.v_ref - v) / 1.0
            elif policy == "rush":
                a = prm.a_max
            else:
                a = a_stop if v > 0.0 else 0.0
            a = min(max(a, floor), prm.a_max)
            a = min(max(a, (prm.v_min - v) / dt), (prm.v_max - v) / dt)
            u[i] = a
            x, v = vehicle_step(x, v, a, dt)
        return u

    def _context(self, x0: float, v0: float) -> _Context:
        """Is the yield/go decision open?  Which conflict is nearest?"""
        prm = self.params
        lp = self._last_pack
        if self.n_pedestrians == 0:
            return _Context(False, math.nan, 0.0)
        best_x, best_d = math.inf, 0.0
        reach = prm.max_reach_m
        for k in range(self.n_pedestrians):
            dmin = float(lp["d_min"][k])
            cands: list[tuple[float, float]] = []  # (x_conflict, min |y| ahead in horizon)
            if self.kind == "explicit":
                y_h = float(lp["heading"][k] * lp["y"][k])
                walk = float(lp["v_ref"][k]) * prm.horizon_s
                if -(walk + dmin) < y_h < dmin:
                    cands.append((float(lp["x"][k]), 0.0))
            else:
                pr = lp["pred"][k]
                j = int(np.argmin(np.abs(pr[:, 1])))
                if abs(pr[j, 1]) < dmin:
                    cands.append((float(pr[j, 0]), abs(pr[j, 1])))
            if lp["cv"] is not None:
                cvk = lp["cv"][k]
                j = int(np.argmin(np.abs(cvk[:, 1])))
                if abs(cvk[j, 1]) < dmin:
                    cands.append((float(cvk[j, 0]), abs(cvk[j, 1])))
            for xc, _ in cands:
                if x0 < xc + dmin and xc - x0 < reach + dmin and xc < best_x:
                    best_x, best_d = xc, dmin
        if not math.isfinite(best_x):
            return _Context(False, math.nan, 0.0)
        return _Context(True, best_x, best_d)

    def _passes(self, u: FloatArray, x0: float, v0: float, ctx: _Context) -> bool:
        """Homotopy class of a plan: does the vehicle pass the nearest conflict?"""
        x_end = x0 + v0 * self.params.horizon_s + float(self._wx @ u[: self._n])
        return x_end > ctx.x_conflict

    def _guesses(self, x0: float, v0: float, ctx: _Context) -> list[Guess]:
        """Initial guesses: warm start, plus one of the opposite class if open.

        The opposite-class guess is the tracked plan of that class from the
        previous step when there is one, else the ``rush``/``yield`` heuristic.
        """
        prm = self.params
        first = self._warm
        if first is None:
            first = self._heuristic("go", x0, v0, ctx)
        out = [first]
        if prm.multistart and ctx.open:
            alt_go = not self._passes(first.u, x0, v0, ctx)
            tracked = self._alt
            if tracked is not None and self._passes(tracked.u, x0, v0, ctx) == alt_go:
                name = "go-tracked" if alt_go else "yield-tracked"
                out.append(Guess(name, tracked.u, tracked.lam_x, tracked.lam_g))
            elif self._cooldown <= 0 or self._warm is None:
                out.append(self._heuristic("rush" if alt_go else "yield", x0, v0, ctx))
            else:
                self._cooldown -= 1
        return out

    def _heuristic(self, policy: str, x0: float, v0: float, ctx: _Context) -> Guess:
        """Named heuristic initial guess (``go``, ``rush`` or ``yield``)."""
        x_stop = ctx.x_conflict - ctx.d_min - self.params.yield_margin if ctx.open else math.inf
        return Guess(policy, self._with_contingency(
            self._simulate_inputs(x0, v0, policy, x_stop), v0))

    def _with_contingency(self, u: FloatArray, v0: float) -> FloatArray:
        """Append the contingency branch's guess: after the shared inputs, stop at the floor.

        With no plausible non-reactive pedestrian (every contingency d_min is 0) the branch
        copies the nominal plan instead (a braking guess then led the SQP into a worse
        local plan on 3 of 90 corpus states).
        """
        if not self.mixed:
            return u
        if not np.any(self._last_pack.get("d_min_c", np.zeros(0)) > 0.0):
            return np.concatenate([u, u[self._shared :]])
        dt = self.params.dt
        v = v0 + dt * float(np.sum(u[: self._shared]))
        uc = np.zeros(self._nc)
        for j in range(self._nc):
            a = max(self._floors()[-1], -max(v, 0.0) / dt)
            uc[j] = a
            v += dt * a
        return np.concatenate([u, uc])

    def _shift_inputs(self, u: FloatArray) -> FloatArray:
        """Shift nominal (and contingency) inputs one step, repeating the last."""
        n = self._n
        out = [u[1:n], u[n - 1 : n]]
        if self._nc:
            out += [u[n + 1 : self._nu], u[self._nu - 1 : self._nu]]
        return np.concatenate(out)

    def _run(self, mode: str, guess: Guess, p: FloatArray) -> Attempt:
        """One NLP solve from ``guess`` (implemented by the backends)."""
        raise NotImplementedError

    def _prepare(self, p: FloatArray) -> None:
        """Backend hook called once per solve with the packed parameters."""

    def _set_input_floor(self, floor: float) -> None:
        """Backend hook: lower bound of every input [m/s^2] in the following solves."""
        self._input_floor = floor

    def _floors(self) -> FloatArray:
        """(nu,) lower input bounds [m/s^2] of the next solves.

        The floor; the contingency branch's own inputs may brake fully (``a_min``)
        while its belief weight is below ``contingency_emergency_belief``.
        """
        out = np.full(self._nu, self._input_floor)
        if self._last_pack.get("weight", 1.0) < self.params.contingency_emergency_belief:
            out[self._n :] = self.params.a_min
        return out

    def _solve_staged(
        self, p: FloatArray, x0: float, v0: float, ctx: _Context
    ) -> tuple[Attempt | None, list[Attempt]]:
        """Run the guesses in stages; return the chosen attempt and all attempts.

        1. warm start (+ opposite-class guess if the decision is open);
        2. if no attempt is a clean success (successful and within d_min), the
           heuristics ``rush``, ``go``, ``yield`` not tried yet (skipped while
           the previous plan already violated d_min: the violation persists);
        3. if still none, the per-step-slack problem from the previous soft
           plan and/or the least exposed successful attempts (or the first
           guess and ``yield``), chosen by speed-weighted violation.
        A violating primary plan is returned if nothing better succeeded.
        """
        guesses = self._guesses(x0, v0, ctx)
        mode = self._primary_mode
        attempts = [self._run(mode, g, p) for g in guesses]
        chosen = self._select([a for a in attempts if not a.soft], p)
        if chosen is not None or self.n_pedestrians == 0:
            return chosen, attempts
        if not self._soft_streak:
            tried = {g.name for g in guesses}
            for policy in ("rush", "go", "yield"):
                if policy not in tried:
                    attempts.append(self._run(mode, self._heuristic(policy, x0, v0, ctx), p))
            chosen = self._select([a for a in attempts if not a.soft], p)
            if chosen is not None:
                return chosen, attempts
        if self.params.soft_fallback and self._has_step_fallback:
            ok = sorted((a for a in attempts if a.ok), key=lambda a: self._exposure(a.w, p))
            seeds = [self._warm] if self._soft_streak and self._warm is not None else []
            seeds += [Guess(a.name, a.w[: self._nu]) for a in ok[: 2 - len(seeds)]]
            if not seeds:
                seeds = [guesses[0], self._heuristic("yield", x0, v0, ctx)]
            step = [self._run("step", g, p) for g in seeds]
            attempts.extend(step)
            chosen = self._select(step, p)
        if chosen is None:  # a violating primary plan is still a valid soft plan
            chosen = self._select(attempts, p)
        return chosen, attempts

    def solve(
        self, x_veh: float, v_veh: float, pedestrians: PedestrianInputs | None = None
    ) -> MpcSolution:
        """Plan N accelerations from the current state.

        Args:
            x_veh: vehicle position along the road [m].
            v_veh: vehicle speed [m/s], within ``params.v_init_range``.
            pedestrians: K pedestrians (None only if K = 0).

        Returns:
            The chosen plan; ``success=False`` if no attempt succeeded (the
            caller must then fall back, e.g. ``shifted(previous)`` or braking).

        Raises:
            ValueError: on non-finite or out-of-range inputs, naming the value.
        """
        t0 = time.perf_counter()
        p = self._pack(x_veh, v_veh, pedestrians)
        x0, v0 = float(p[0]), float(p[1])
        ctx = self._context(x0, v0)
        self._prepare(p)
        comfort = self.params.comfort_bound
        self._set_input_floor(comfort)
        chosen, attempts = self._solve_staged(p, x0, v0, ctx)
        if (chosen is None or chosen.soft) and comfort > self.params.a_min:
            # no clean plan within the comfort bound: relax it to full braking
            self._set_input_floor(self.params.a_min)
            relaxed, more = self._solve_staged(p, x0, v0, ctx)
            attempts = attempts + more
            if relaxed is not None and (chosen is None or not relaxed.soft or (
                    self._exposure(relaxed.w, p) < self._exposure(chosen.w, p))):
                chosen = relaxed
        sol = self._solution(p, chosen, attempts, t0, ctx)
        self._after_solve(chosen if sol.success else None, attempts, x0, v0, ctx)
        return sol

    def _after_solve(
        self, chosen: Attempt | None, attempts: Sequence[Attempt], x0: float, v0: float,
        ctx: _Context,
    ) -> None:
        """Update the warm start and the tracked opposite-class plan."""
        if chosen is None:  # keep the old plans, time-aligned
            self._warm = None if self._warm is None else self._shift_guess(self._warm)
            self._alt = None if self._alt is None else self._shift_guess(self._alt)
            return
        self._warm = self._shift_warm(chosen)
        self._soft_streak = chosen.soft
        self._alt = None
        if not ctx.open:
            self._cooldown = 0
            return
        cls = self._passes(chosen.w[: self._n], x0, v0, ctx)
        others = [
            a for a in attempts
            if a.ok and not a.soft and a is not chosen
            and self._passes(a.w[: self._n], x0, v0, ctx) != cls
        ]
        if others:
            self._alt = self._shift_warm(min(others, key=lambda a: a.cost))
        elif any(a.name in ("rush", "yield") for a in attempts):
            # the heuristic guess found no distinct plan: retry it only after
            # ``alt_retry_steps`` steps (the warm plan's class is re-checked then)
            self._cooldown = self.params.alt_retry_steps

    def _select(self, attempts: Sequence[Attempt], p: FloatArray) -> Attempt | None:
        """Pick the plan among successful attempts.

        Hard attempts: lowest cost; the warm one wins within ``switch_tolerance``.
        Soft attempts (d_min already violated): lowest speed-weighted violation
        ``sum_i v(i) max(0, d_min - d(i))`` first, cost second, because a
        vehicle standing close to a pedestrian is safer than one passing close
        (the slack penalty alone cannot tell the two apart).
        """
        ok = [a for a in attempts if a.ok]
        if not ok:
            return None
        if any(a.soft for a in ok):
            expo = [self._exposure(a.w, p) for a in ok]
            lowest = min(expo)
            ok = [a for a, e in zip(ok, expo, strict=True) if e <= lowest + 0.01]
        best = min(ok, key=lambda a: a.cost)
        warm = next((a for a in ok if a.name == "warm"), None)
        tol = self.params.switch_tolerance
        if warm is not None and best is not warm and best.cost >= warm.cost - tol * abs(warm.cost):
            return warm
        return best

    def _exposure(self, w: FloatArray, p: FloatArray) -> float:
        """Speed-weighted d_min violation sum_i v(i) max(0, d_min - d(i)) [m^2/s]."""
        xs, vs, yk, _, xc, vc = self._traj(w[: self._nu], p)
        lp = self._last_pack
        if self.kind == "explicit":
            own = np.stack([np.broadcast_to(lp["x"][:, None], yk.shape), yk], axis=-1)
        else:
            own = lp["pred"]
        preds = [(own, xs, vs, lp["d_min"])]
        if lp["cv"] is not None:
            preds.append((lp["cv"], xc, vc, lp["d_min_c"]))
        total = 0.0
        for arr, xv, vv, dm in preds:
            d = np.hypot(xv[None, 1:] - arr[:, 1:, 0], arr[:, 1:, 1])
            total += float(np.sum(vv[None, 1:] * np.maximum(dm[:, None] - d, 0.0)))
        return total

    def _shift_warm(self, att: Attempt) -> Guess:
        """Shift an accepted plan (and multipliers) one step for the next solve."""
        n, m, nu = self._n, self._m_dist, self._nu
        u = self._shift_inputs(att.w[:nu])
        lam_x = lam_g = None
        if att.lam_x is not None and att.lam_g is not None:
            lx, lg = att.lam_x, att.lam_g
            lam_x = self._shift_inputs(lx[:nu])
            # g = [v(1..N); N blocks of m distance rows; v_c]: drop step 1, repeat step N
            e = n + n * m
            parts = [lg[1:n], lg[n - 1 : n], lg[n + m : e], lg[e - m : e]]
            if self._nc:
                parts += [lg[e + 1 :], lg[len(lg) - 1 :]]
            lam_g = np.concatenate(parts)
        return Guess("warm", u, lam_x, lam_g)

    def _shift_guess(self, g: Guess) -> Guess:
        """Shift a stored guess one step (inputs only)."""
        return Guess(g.name, self._shift_inputs(g.u))

    def reset(self) -> None:
        """Forget the warm starts (call at the start of an episode)."""
        self._warm = None
        self._alt = None
        self._cooldown = 0
        self._soft_streak = False

    # --------------------------------------------------------------- output
    def _solution(
        self,
        p: FloatArray,
        chosen: Attempt | None,
        attempts: Sequence[Attempt],
        t_start: float,
        ctx: _Context,
    ) -> MpcSolution:
        """Assemble the (frozen, NaN-free) solution of one solve call."""
        n, k_n = self._n, self.n_pedestrians
        shown = chosen
        if shown is None:  # report the last finite attempt, else zeros
            finite = [a for a in attempts if np.all(np.isfinite(a.w))]
            shown = finite[-1] if finite else None
        w_u = shown.w[: self._nu] if shown is not None else np.zeros(self._nu)
        u = w_u[:n]
        xs, vs, ys, _, xc, vc = self._traj(w_u, p)
        lp = self._last_pack
        ped = np.zeros((k_n, n + 1, 2))
        py_out: FloatArray | None = None
        if k_n:
            if self.kind == "explicit":
                py_out = ys * lp["heading"][:, None]
                ped[:, :, 0] = lp["x"][:, None]
                ped[:, :, 1] = py_out
            else:
                ped[:] = lp["pred"]
        viol, dmin_all = 0.0, math.inf
        preds = [(ped, xs, lp["d_min"])]
        if self.mixed and k_n:
            preds.append((lp["cv"], xc, lp["d_min_c"]))  # the contingency branch
        for arr, xv, dm in preds:
            d = np.hypot(xv[None, 1:] - arr[:, 1:, 0], arr[:, 1:, 1])
            if d.size:
                dmin_all = min(dmin_all, float(d.min()))
                viol = max(viol, float(np.max(dm[:, None] - d)))
        status = shown.status if shown is not None else "no_attempt"
        if chosen is None and shown is not None and shown.ok:
            status = "rejected"
        cost = shown.cost if shown is not None and math.isfinite(shown.cost) else math.inf
        values_ok = bool(np.all(np.isfinite(xs)) and np.all(np.isfinite(vs)))
        return MpcSolution(
            accelerations=frozen_copy(u),
            vehicle_states=readonly(np.column_stack([xs, vs])),
            pedestrian_positions=readonly(ped),
            pedestrian_y=None if py_out is None else readonly(py_out),
            cost=float(cost),
            success=chosen is not None and values_ok and math.isfinite(cost),
            status=status,
            iterations=shown.iterations if shown is not None else 0,
            solve_time_s=time.perf_counter() - t_start,
            candidate=shown.name if shown is not None else "none",
            n_solves=len(attempts),
            total_iterations=sum(a.iterations for a in attempts),
            soft=shown.soft if shown is not None else False,
            max_violation_m=max(viol, 0.0),
            min_distance_m=dmin_all,
            decision_open=ctx.open,
            dt=self.params.dt,
            contingency_states=readonly(np.column_stack([xc, vc])) if self.mixed else None,
            plan_cost=float(self._plan_cost_fn(w_u, p)) if shown is not None else math.inf,
        )

    def evaluate_cost(
        self, accelerations: Any, x_veh: float, v_veh: float, pedestrians: PedestrianInputs | None
    ) -> float:
        """Objective of eq. (4)-(5) of a given input sequence (no slack term).

        Args:
            accelerations: (N,) inputs [m/s^2].
            x_veh: initial vehicle position [m].
            v_veh: initial vehicle speed [m/s].
            pedestrians: pedestrian inputs as for ``solve``.
        """
        p_num = self._pack(x_veh, v_veh, pedestrians)
        return float(self._plan_cost_fn(np.asarray(accelerations, dtype=float), p_num))


def _finite_scalar(name: str, value: Any) -> float:
    """Convert to float, raising ValueError naming ``name`` if not finite."""
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}={value!r} is not a real number") from exc
    if not math.isfinite(out):
        raise ValueError(f"{name}={out} is not finite")
    return out


# ---------------------------------------------------------------------------
# fast solver
# ---------------------------------------------------------------------------
class MpcProblem(ProblemBase):
    """Fast MPC: sqpmethod + daqp + Gauss-Newton, built once, solved with params.

    Args:
        params: MPC parameters.
        kind: ``"explicit"`` (sigmoid pedestrian inside the optimisation) or
            ``"implicit"`` (given pedestrian predictions).
        n_pedestrians: K, fixed at build time (0..20).
        mixed: add a constant-velocity prediction per pedestrian.
        fault_injection: ``"status"`` or ``"nan"`` to force failures (tests).
    """

    def __init__(
        self,
        params: MpcParams,
        kind: str = "explicit",
        n_pedestrians: int = 1,
        mixed: bool = False,
        fault_injection: FaultInjection = None,
    ) -> None:
        super().__init__(params, kind, n_pedestrians, mixed)
        if fault_injection not in (None, "status", "nan"):
            raise ValueError(f"fault_injection={fault_injection!r} must be None, 'status' or 'nan'")
        self.fault_injection = fault_injection
        # primary: one slack per pedestrian (QPs stay feasible from any guess);
        # fallback: one slack per step, used when d_min is violated
        modes = ["linf", "step"] if n_pedestrians else ["none"]
        self._primary_mode = modes[0]
        self._has_step_fallback = "step" in modes
        self._solvers = {mode: self._build_solver(mode) for mode in modes}
        self._buffers = {mode: _Buffered(fn) for mode, fn in self._solvers.items()}
        for mode, buf in self._buffers.items():
            for i, b in enumerate(self._bounds(mode)):
                buf.args[2 + i][:] = b  # lbx, ubx, lbg, ubg (only the input floor changes)
        self._set_input_floor(self._input_floor)

    def _linear_hessian(self, select: FloatArray, lv: FloatArray) -> FloatArray:
        """Gauss-Newton Hessian 2 (w1 S^T S + w2 (Lv S)^T (Lv S)) of a branch's linear terms."""
        prm = self.params
        speeds = lv @ select
        return 2.0 * (prm.w_acc * select.T @ select + prm.w_speed * speeds.T @ speeds)

    def _set_input_floor(self, floor: float) -> None:
        """Lower bound of every input [m/s^2] in the following solves."""
        self._input_floor = floor
        for buf in getattr(self, "_buffers", {}).values():
            buf.args[2][: self._nu] = self._floors()

    def _build_solver(self, mode: str) -> ca.Function:
        """Create the sqpmethod solver for slack layout ``mode``."""
        prm = self.params
        nu = self._nu
        ns = self._n_slack[mode]
        u = ca.SX.sym("u", nu)
        s = ca.SX.sym("s", ns) if ns else None
        p = ca.SX.sym("p", self._np)
        m = self._model(u, p)
        g, f = self._constraints_and_cost(m, p, s, mode)
        w = u if s is None else ca.vertcat(u, s)
        nw = w.numel()
        # Gauss-Newton Hessian of the sum of squares: 2 J^T J (+ 2 w_l2 I on s); the
        # linear residuals' part is constant per branch, scaled by the branch weights (mixed)
        wm = ca.MX.sym("x", nw)
        pm = ca.MX.sym("p", self._np)
        lf = ca.MX.sym("lam_f")
        lg = ca.MX.sym("lam_g", g.numel())
        n = self._n
        lv = prm.dt * np.tril(np.ones((n, n)))  # v(1..N) - v0 = Lv u
        nominal = np.eye(n, nu)  # selects u(0..N-1) from the inputs
        h_uu: Any = ca.DM(self._linear_hessian(nominal, lv))
        if self.mixed:  # the branches' linear parts, weighted by the belief parameters
            branch = np.zeros((n, nu))
            for i in range(n):
                branch[i, i if i < self._shared else n + i - self._shared] = 1.0
            h_uu = pm[self._np - 2] * h_uu + pm[self._np - 1] * ca.DM(
                self._linear_hessian(branch, lv))
        if m["r_dist"]:
            jd = ca.Function("mpc_jd", [u, p], [ca.jacobian(ca.vertcat(*m["r_dist"]), u)])
            jdm = jd(wm[:nu], pm)
            h_uu = h_uu + 2.0 * ca.mtimes(jdm.T, jdm)
        h = lf * h_uu
        if s is not None:
            h = ca.diagcat(h, lf * ca.DM(2.0 * prm.slack_l2_weight * np.eye(ns)))
        hess = ca.Function(
            "mpc_hess_gn", [wm, pm, lf, lg], [h], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]
        )
        opts = {
            "qpsol": "daqp",
            # the slacks keep every QP feasible; a numerically failed QP shows
            # up as a non-success status or non-finite values, checked in _run
            "qpsol_options": {"error_on_fail": False},
            "hess_lag": hess,
            "max_iter": prm.soft_max_sqp_iter if mode == "step" else prm.max_sqp_iter,
            "min_step_size": prm.min_step,
            "tol_pr": prm.tol_primal,
            "tol_du": prm.tol_dual,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "print_time": False,
            "error_on_fail": False,
        }
        name = f"mpc_sqp_{mode}"
        return ca.nlpsol(name, "sqpmethod", {"x": w, "p": p, "f": f, "g": g}, opts)

    def _feasible(self, buf: _Buffered, w: FloatArray) -> bool:
        """Do the solver's output x and g satisfy all bounds (tolerance 10 tol_pr)?"""
        tol = 10.0 * self.params.tol_primal
        _, _, lbx, ubx, lbg, ubg, _, _ = buf.args
        g = buf.res[2]
        return bool(
            np.all(w >= lbx - tol) and np.all(w <= ubx + tol)
            and np.all(g >= lbg - tol) and np.all(g <= ubg + tol)
        )

    def _run(self, mode: str, guess: Guess, p: FloatArray) -> Attempt:
        """One sqpmethod solve from ``guess`` with slack layout ``mode``."""
        n = self._nu
        buf = self._buffers[mode]
        x0, _, _, _, _, _, lam_x0, lam_g0 = buf.args
        x0[:n] = guess.u
        x0[n:] = 0.0
        buf.args[1][:] = p
        lam_x0[:] = 0.0
        if guess.lam_x is not None:
            lam_x0[:n] = guess.lam_x
        lam_g0[:] = 0.0 if guess.lam_g is None else guess.lam_g
        buf()
        st = buf.stats()
        w = buf.res[0].copy()
        cost = float(buf.res[1][0])
        if self.fault_injection == "nan":
            w[:] = np.nan
            cost = math.nan
        status = str(st.get("return_status", "unknown"))
        ok = bool(st.get("success", False)) or status in _ACCEPTED_STATUS
        finite = bool(np.all(np.isfinite(w))) and math.isfinite(cost)
        slack = float(np.max(w[n:])) if finite and w.size > n else 0.0
        if not finite:
            ok = False
            status = f"{status}:non-finite"
        elif ok and not self._feasible(buf, w):
            ok = False
            status = f"{status}:infeasible"
        elif (
            not ok
            and status == "Maximum_Iterations_Exceeded"
            and self.params.accept_feasible_iterate
            and (slack <= self._slack_tol or mode == "step")
            and self._feasible(buf, w)
        ):
            # real-time-iteration semantics: a feasible iterate is a valid plan
            # (for the per-step fallback: a valid soft plan, ranked by exposure)
            ok = True
            status = "Maximum_Iterations_Exceeded:feasible"
        if self.fault_injection == "status":
            ok, status = False, "Injected_Failure"
        return Attempt(
            name=guess.name,
            w=w,
            cost=cost,
            ok=ok,
            status=status,
            iterations=int(st.get("iter_count", 0)),
            soft=slack > self._slack_tol,
            lam_x=buf.res[3][:n].copy() if finite else None,
            lam_g=buf.res[4].copy() if finite else None,
        )
