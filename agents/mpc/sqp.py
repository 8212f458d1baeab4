"""The fast backend: CasADi ``sqpmethod`` with ``daqp`` and a Gauss-Newton Hessian.

One solver per slack layout is built once per problem: ``linf`` (one slack per
pedestrian, the primary solve: every QP stays feasible from any guess) and ``step`` (one
slack per step, the soft fallback when d_min is violated); ``none`` without pedestrians.
The Hessian is Gauss-Newton (``hess_lag``): the cost is a sum of squares, ``2 J^T J`` is
positive definite and needs no convexification; mixed, the two branches' constant linear
parts are scaled by their belief weights. Its convergence needs well-conditioned weights
(the tuning spaces bound ``w_speed / w_acc`` to <= 20).

Each attempt writes parameters and the warm start (previous plan and multipliers) into
persistent buffers (``Buffered``), then checks status, finiteness and feasibility. Stops:
``tol_dual * w_acc`` (stationarity, scaled with the cost's least curvature 2 w_acc so the
input error left is the same for any weights), ``min_step`` (a small QP step,
"Search_Direction_Becomes_Too_Small") or ``max_sqp_iter``; with ``accept_feasible_iterate``
an iterate stopped by the cap that satisfies every constraint is used (real-time-iteration
semantics).
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from negotiation.agents.mpc.backend import Attempt, Guess
from negotiation.agents.mpc.buffered import Buffered
from negotiation.agents.mpc.formulation import Formulation
from negotiation.agents.mpc.layout import SlackLayout
from negotiation.agents.mpc.solution import FloatArray

ACCEPTED_STATUS = frozenset(
    {"Solve_Succeeded", "Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small"}
)
"""Statuses accepted as success besides the solver's own flag, if the point is feasible.

sqpmethod stops with "Search_Direction_Becomes_Too_Small" once the QP step is below
``MpcParams.min_step`` (the Gauss-Newton SQP converges linearly and can crawl for many
iterations with steps that change nothing).
"""


class SqpBackend:
    """``sqpmethod`` + ``daqp`` + Gauss-Newton Hessian, built once, solved with parameters."""

    def __init__(self, formulation: Formulation) -> None:
        self.formulation = formulation
        modes: list[SlackLayout] = ["linf", "step"] if formulation.n_pedestrians else ["none"]
        self.primary_mode: SlackLayout = modes[0]
        self.fallback_mode: SlackLayout | None = "step" if "step" in modes else None
        self.solvers = {mode: self._build_solver(mode) for mode in modes}
        self.buffers = {mode: Buffered(fn) for mode, fn in self.solvers.items()}
        for mode, buf in self.buffers.items():
            for i, b in enumerate(formulation.bounds(mode)):
                buf.args[2 + i][:] = b  # lbx, ubx, lbg, ubg (only the input floors change)
        self._n_inputs = formulation.decision.n_inputs
        self._slack_tol = formulation.spec.slack_tolerance

    def prepare(self, p: FloatArray) -> None:
        """Nothing to keep: every attempt writes ``p`` into its buffer."""

    def set_input_floors(self, floors: FloatArray) -> None:
        """Lower bounds of the inputs [m/s^2] in the following attempts."""
        for buf in self.buffers.values():
            buf.args[2][: self._n_inputs] = floors

    def _linear_hessian(self, select: FloatArray, lv: FloatArray) -> FloatArray:
        """Gauss-Newton Hessian 2 (w1 S^T S + w2 (Lv S)^T (Lv S)) of a branch's linear terms."""
        prm = self.formulation.spec.params
        speeds = lv @ select
        return 2.0 * (prm.w_acc * select.T @ select + prm.w_speed * speeds.T @ speeds)

    def _build_solver(self, mode: SlackLayout) -> ca.Function:
        """Create the sqpmethod solver for slack layout ``mode``."""
        form = self.formulation
        spec, dec, lay = form.spec, form.decision, form.parameters
        prm = spec.params
        nu, ns = dec.n_inputs, dec.n_slacks(mode)
        u, s, p = form.symbols(mode)
        m = form.predict(u, p)
        g, f = form.constraints_and_cost(m, p, s, mode)
        w = u if s is None else ca.vertcat(u, s)
        nw = w.numel()
        # Gauss-Newton Hessian of the sum of squares: 2 J^T J (+ 2 w_l2 I on s); the
        # linear residuals' part is constant per branch, scaled by the branch weights (mixed)
        wm = ca.MX.sym("x", nw)
        pm = ca.MX.sym("p", lay.size)
        lf = ca.MX.sym("lam_f")
        lg = ca.MX.sym("lam_g", g.numel())
        n = spec.horizon_steps
        lv = spec.dt * np.tril(np.ones((n, n)))  # v(1..N) - v0 = Lv u
        nominal = np.eye(n, nu)  # selects u(0..N-1) from the inputs
        h_uu: Any = ca.DM(self._linear_hessian(nominal, lv))
        if form.mixed:  # the branches' linear parts, weighted by the belief parameters
            branch = np.zeros((n, nu))
            for i in range(n):
                branch[i, dec.branch_input(i)] = 1.0
            h_uu = pm[lay.nominal_weight] * h_uu + pm[lay.contingency_weight] * ca.DM(
                self._linear_hessian(branch, lv))
        if m.distance:
            jd = ca.Function("mpc_jd", [u, p], [ca.jacobian(ca.vertcat(*m.distance), u)])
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
            # up as a non-success status or non-finite values, checked in run
            "qpsol_options": {"error_on_fail": False},
            "hess_lag": hess,
            "max_iter": prm.soft_max_sqp_iter if mode == "step" else prm.max_sqp_iter,
            "min_step_size": prm.min_step,
            "tol_pr": prm.tol_primal,
            "tol_du": prm.tol_dual * prm.w_acc,  # the same input error for any weights
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "print_time": False,
            "error_on_fail": False,
        }
        name = f"mpc_sqp_{mode}"
        return ca.nlpsol(name, "sqpmethod", {"x": w, "p": p, "f": f, "g": g}, opts)

    def _feasible(self, buf: Buffered, w: FloatArray) -> bool:
        """Do the solver's output x and g satisfy all bounds (tolerance 10 tol_pr)?"""
        tol = self._slack_tol
        _, _, lbx, ubx, lbg, ubg, _, _ = buf.args
        g = buf.res[2]
        return bool(
            np.all(w >= lbx - tol) and np.all(w <= ubx + tol)
            and np.all(g >= lbg - tol) and np.all(g <= ubg + tol)
        )

    def run(self, mode: SlackLayout, guess: Guess, p: FloatArray) -> Attempt:
        """One sqpmethod solve from ``guess`` with slack layout ``mode``."""
        n = self._n_inputs
        buf = self.buffers[mode]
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
        status = str(st.get("return_status", "unknown"))
        ok = bool(st.get("success", False)) or status in ACCEPTED_STATUS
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
            and self.formulation.spec.params.accept_feasible_iterate
            and (slack <= self._slack_tol or mode == "step")
            and self._feasible(buf, w)
        ):
            # real-time-iteration semantics: a feasible iterate is a valid plan
            # (for the per-step fallback: a valid soft plan, ranked by exposure)
            ok = True
            status = "Maximum_Iterations_Exceeded:feasible"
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
