"""The MPC's NLP, written once: single-shooting model, cost terms, constraints, bounds.

Both backends (``sqp.py``, ``reference.py``) build their solvers from one
:class:`Formulation`; the problem evaluates trajectories and the plan cost with it.

Decision variables are the inputs (and slacks, see ``layout.DecisionLayout``); vehicle and
pedestrian states are explicit functions of them in one CasADi SX graph:

* vehicle: the double integrator of eq. (3) (``negotiation.dynamics.double_integrator``);
* ``explicit``: pedestrian k's lateral state follows the sigmoid of eq. (1)-(2), in heading
  coordinates (``heading = -1`` mirrors a pedestrian coming from +y);
* ``implicit``: pedestrian positions over the horizon are parameters (eq. 9-10);
* ``mixed``: a contingency branch against each pedestrian's constant-velocity prediction
  shares the first ``contingency_shared_steps`` inputs; the cost is the belief-weighted sum
  ``(1 - P) J_nominal + P J_contingency``, the branch's distance cost counting only the
  pedestrians it is kept for (contingency d_min > 0);
* terminal condition (``MpcParams.terminal_deceleration > 0``): at step N a branch (the
  one plan without a contingency branch) can stop short of the d_min circle of every
  pedestrian still within d_min of its path, unless it has passed it
  (``Formulation.terminal_rows``);
* band stop (``MpcParams.band_stop``, mixed): at every step at which a pedestrian's body is
  in the path band, the contingency branch can stop short of it braking fully, as the
  on-path check asks of every executed command (``Formulation.band_stop_rows``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from negotiation.agents.mpc.layout import DecisionLayout, ParameterLayout, SlackLayout
from negotiation.agents.mpc.model import pedestrian_step
from negotiation.agents.mpc.solution import FloatArray
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.dynamics import double_integrator


class DistanceRow(NamedTuple):
    """One distance of step i: pedestrian ``k``'s squared centre distance to a branch."""

    pedestrian: int
    squared: Any  # dx^2 + dy^2 [m^2], symbolic
    contingency: bool  # against the constant-velocity prediction (mixed)


@dataclass(slots=True)
class Prediction:
    """The symbolic single-shooting model over the horizon (lists over steps 0..N).

    ``xc``, ``vc`` are the contingency branch (equal to ``x``, ``v`` if not mixed);
    ``y``, ``vy`` per pedestrian lists (explicit, heading coordinates); ``rows[i]`` the
    distances of step i + 1; ``linear`` and ``distance`` the residuals whose squares sum
    to the cost of eq. (4)-(5).
    """

    x: list[Any]
    v: list[Any]
    xc: list[Any]
    vc: list[Any]
    y: list[list[Any]]
    vy: list[list[Any]]
    rows: list[list[DistanceRow]]
    linear: list[Any]
    distance: list[Any]


def softened(row: Any, s: Any | None, mode: SlackLayout, pedestrian: int, step: int) -> Any:
    """``row`` (``>= 0``) plus its slack: pedestrian's (``linf``), step's (``step``) or none."""
    if s is not None and mode == "linf":
        return row + s[pedestrian]
    if s is not None and mode == "step":
        return row + s[step]
    return row


class Formulation:
    """The NLP of one problem shape (kind, K, mixed), shared by every backend."""

    def __init__(self, spec: ProblemSpec, kind: str, n_pedestrians: int, mixed: bool) -> None:
        if kind not in ("explicit", "implicit"):
            raise ValueError(f"kind={kind!r} must be 'explicit' or 'implicit'")
        if isinstance(n_pedestrians, bool) or not isinstance(n_pedestrians, int):
            raise ValueError(f"n_pedestrians={n_pedestrians!r} must be an int in [0, 20]")
        if not 0 <= n_pedestrians <= 20:
            raise ValueError(f"n_pedestrians={n_pedestrians} is outside the allowed range [0, 20]")
        self.spec = spec
        self.kind = kind
        self.n_pedestrians = n_pedestrians
        self.mixed = bool(mixed)
        n = spec.horizon_steps
        prm = spec.params
        self.parameters = ParameterLayout(n, n_pedestrians, kind == "implicit", self.mixed)
        # branches carrying the terminal stop condition: False nominal, True contingency;
        # without a contingency branch the one plan carries it, whatever terminal_branch says
        self.terminal_branches: tuple[bool, ...] = (
            () if prm.terminal_deceleration <= 0.0 else
            {"nominal": (False,), "contingency": (True,), "both": (False, True)}[
                prm.terminal_branch] if self.mixed else (False,)
        )
        self.decision = DecisionLayout(
            n, n_pedestrians, self.mixed, min(prm.contingency_shared_steps, n),
            terminal=n_pedestrians * len(self.terminal_branches),
            band_stop=self.mixed and prm.band_stop,
        )

    # ------------------------------------------------------------ model
    def predict(self, u: Any, p: Any) -> Prediction:
        """Build the single-shooting model of inputs ``u`` and parameters ``p`` (SX or MX).

        Args:
            u: (nu,) symbolic inputs [m/s^2]: the nominal plan u(0..N-1), then (mixed)
                the contingency branch's own inputs u_c(shared..N-1).
            p: packed parameter vector (``layout.ParameterLayout``).
        """
        spec, lay, dec = self.spec, self.parameters, self.decision
        prm = spec.params
        n, dt = spec.horizon_steps, spec.dt
        c, eps = prm.ped_character, prm.ttc_speed_eps
        peds = range(self.n_pedestrians)
        explicit = self.kind == "explicit"
        x, v = p[lay.vehicle_x], p[lay.vehicle_speed]
        xc, vc = p[lay.vehicle_x], p[lay.vehicle_speed]
        xs, vs, xcs, vcs = [x], [v], [xc], [vc]
        ys = [[p[lay.slot(k, "y")]] for k in peds]
        vys = [[p[lay.slot(k, "vy")]] for k in peds]
        rows: list[list[DistanceRow]] = []
        r_lin, r_dist = [], []
        sw1, sw2 = math.sqrt(prm.w_acc), math.sqrt(prm.w_speed)
        # belief-weighted branch costs (mixed): (1 - P) J_nominal + P J_contingency
        wn, wc = (
            (ca.sqrt(p[lay.nominal_weight]), ca.sqrt(p[lay.contingency_weight]))
            if self.mixed else (1, 0)
        )
        # the branch keeps its distance cost only from the pedestrians it is kept for (a
        # contingency d_min > 0: plausibly non-reactive); from the others it has none
        kept = [ca.if_else(p[lay.slot(k, "d_min_contingency")] > 0.0, 1.0, 0.0) for k in peds]
        for i in range(n):
            if explicit:
                for k in peds:
                    # eq. (1)-(3): pedestrian state update uses the state at i
                    y1, vy1 = pedestrian_step(
                        ys[k][-1], vys[k][-1], x, v, p[lay.slot(k, "x")],
                        p[lay.slot(k, "v_ref")], c, eps, dt,
                    )
                    ys[k].append(y1)
                    vys[k].append(vy1)
            x, v = double_integrator(x, v, u[i], dt)  # eq. (3): vehicle double integrator
            xs.append(x)
            vs.append(v)
            r_lin.append(wn * sw1 * u[i])  # eq. (5a): w1 u(i)^2, i = 0..N-1
            r_lin.append(wn * sw2 * (v - prm.v_ref))  # eq. (5b): w2 (v(i) - v_ref)^2, i = 1..N
            if self.mixed:
                uc = u[dec.branch_input(i)]
                xc, vc = double_integrator(xc, vc, uc, dt)  # the contingency branch
                xcs.append(xc)
                vcs.append(vc)
                r_lin.append(wc * sw1 * uc)
                r_lin.append(wc * sw2 * (vc - prm.v_ref))
            row: list[DistanceRow] = []
            for k in peds:
                if explicit:
                    # eq. (6): dx = x_veh - x_ped, dy = y_veh - y_ped = -y_ped
                    row.append(DistanceRow(k, (x - p[lay.slot(k, "x")]) ** 2 + ys[k][-1] ** 2,
                                           False))
                else:
                    # eq. (9)-(10): distances to the given prediction
                    ix, iy = lay.predicted(k, i)
                    row.append(DistanceRow(k, (x - p[ix]) ** 2 + p[iy] ** 2, False))
                if self.mixed:
                    # the contingency branch against the constant-velocity prediction
                    ix, iy = lay.cv_predicted(k, i)
                    row.append(DistanceRow(k, (xc - p[ix]) ** 2 + p[iy] ** 2, True))
            for k, e, contingency in row:
                weight = wc * kept[k] if contingency else wn
                # eq. (5c) with eq. (7): w3 * I_ped * (1/(dx^2+dy^2))^2
                r_dist.append(weight * ca.sqrt(prm.w_dist * p[lay.slot(k, "w3_scale")])
                              / (e + prm.dist_sq_floor))
            rows.append(row)
        return Prediction(xs, vs, xcs, vcs, ys, vys, rows, r_lin, r_dist)

    def constraints_and_cost(
        self, m: Prediction, p: Any, s: Any | None, mode: SlackLayout = "none"
    ) -> tuple[Any, Any]:
        """Stack g = [v(1..N); distance rows; v_c; terminal rows; band-stop rows] and f.

        ``mode`` is the slack layout: ``none``, ``linf`` (one slack per
        pedestrian, shared by all its rows) or ``step`` (one per step, shared
        by all pedestrians).
        """
        prm = self.spec.params
        lay = self.parameters
        g_v = m.v[1:]  # eq. (6d): v_min <= v(i) <= v_max
        g_c = m.vc[self.decision.shared + 1 :] if self.mixed else []  # the same, contingency
        n = self.spec.horizon_steps
        g_d = []
        for i, row in enumerate(m.rows):
            for k, e, contingency in row:
                dmin = p[lay.slot(k, "d_min_contingency" if contingency else "d_min")]
                # eq. (6c): dx^2 + dy^2 >= d_min^2 (eq. 8 scales d_min), softened by s
                g_d.append(softened(e - dmin * dmin, s, mode, k, i))
        g_t = [softened(row, s, mode, k, n - 1) for k, row in self.terminal_rows(m, p)]
        g_t += [softened(row, s, mode, k, i) for i, k, row in self.band_stop_rows(m, p)]
        g = ca.vertcat(*g_v, *g_d, *g_c, *g_t)
        f = ca.sumsqr(ca.vertcat(*m.linear))
        if m.distance:
            f = f + ca.sumsqr(ca.vertcat(*m.distance))
        if s is not None and s.numel():
            f = f + prm.slack_l1_weight * ca.sum1(s) + prm.slack_l2_weight * ca.sumsqr(s)
        return g, f

    def terminal_rows(self, m: Prediction, p: Any) -> list[tuple[int, Any]]:
        """The terminal stop condition, ``(k, row)`` with ``row >= 0``, per branch and pedestrian.

        With pedestrian k at ``(x_k, y_k)`` at step N (the branch's prediction), the
        branch's ``x_N, v_N``, its ``d_k`` and ``a = terminal_deceleration``::

            max(2a (x_k - d_k - margin - x_N) - v_N^2,   # can stop short of the circle
                2a (x_N - x_k),                          # or has passed the pedestrian
                2a (|y_k| - d_k)) >= 0                   # or the circle is off its path
        """
        prm, lay, n = self.spec.params, self.parameters, self.spec.horizon_steps
        a = prm.terminal_deceleration
        rows = []
        for contingency in self.terminal_branches:
            x_n, v_n = (m.xc[-1], m.vc[-1]) if contingency else (m.x[-1], m.v[-1])
            for k in range(self.n_pedestrians):
                if contingency:
                    ix, iy = lay.cv_predicted(k, n - 1)
                    x_k, y_k = p[ix], p[iy]
                elif self.kind == "explicit":
                    x_k, y_k = p[lay.slot(k, "x")], m.y[k][-1]
                else:
                    ix, iy = lay.predicted(k, n - 1)
                    x_k, y_k = p[ix], p[iy]
                d_k = p[lay.slot(k, "d_min_contingency" if contingency else "d_min")]
                stop = 2.0 * a * (x_k - d_k - prm.terminal_margin - x_n) - v_n * v_n
                passed = 2.0 * a * (x_n - x_k)
                off_path = 2.0 * a * (ca.fabs(y_k) - d_k)
                rows.append((k, ca.fmax(ca.fmax(stop, passed), off_path)))
        return rows

    def band_stop_rows(self, m: Prediction, p: Any) -> list[tuple[int, int, Any]]:
        """The contingency branch's stop short of a body in the band, ``(i, k, row >= 0)``.

        With pedestrian k at ``(x_k, y_k)`` at the start of step i (observed at i = 0, then
        its constant-velocity prediction), the branch's ``x, v`` at its end (step i + 1),
        full braking ``b = -a_min``, ``L/2`` and ``r``::

            max(2b (x_k - r - band_stop_margin - L/2 - x) - v^2,   # can stop short
                2b (x + L/2 - x_k - r))                             # or its front has passed
                >= 0   if |y_k| <= W/2 + r + band_lateral_margin and the branch is kept

        and no row (1 >= 0) otherwise, the on-path check's test of each step's command
        (``agents/safety.py``) along the prediction. The gate is a parameter, so the row
        stays smooth in the inputs wherever it applies.
        """
        if not self.decision.band_stop:
            return []
        spec, lay = self.spec, self.parameters
        prm, vehicle, radius = spec.params, spec.vehicle, spec.pedestrian.radius
        b = -spec.a_min
        band = vehicle.half_width + radius + prm.band_lateral_margin
        reach = radius + prm.band_stop_margin + vehicle.half_length
        rows = []
        for i in range(spec.horizon_steps):
            x, v = m.xc[i + 1], m.vc[i + 1]
            for k in range(self.n_pedestrians):
                ix, iy = (lay.slot(k, "x"), lay.slot(k, "y")) if i == 0 else lay.cv_predicted(
                    k, i - 1)
                x_k, y_k = p[ix], p[iy]
                stop = 2.0 * b * (x_k - reach - x) - v * v
                passed = 2.0 * b * (x + vehicle.half_length - x_k - radius)
                applies = ca.logic_and(ca.fabs(y_k) <= band,
                                       p[lay.slot(k, "d_min_contingency")] > 0.0)
                rows.append((i, k, ca.if_else(applies, ca.fmax(stop, passed), 1.0)))
        return rows

    def bounds(self, mode: SlackLayout) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """lbx, ubx (eq. 6e: a_min <= u <= a_max; s >= 0), lbg, ubg."""
        spec, dec = self.spec, self.decision
        n, nu, nc = spec.horizon_steps, dec.n_inputs, dec.n_contingency
        ns = dec.n_slacks(mode)
        lbx = np.concatenate([np.full(nu, spec.a_min), np.zeros(ns)])
        ubx = np.concatenate([np.full(nu, spec.a_max), np.full(ns, np.inf)])
        nd, nt = n * dec.distance_rows, dec.terminal + dec.band_rows
        lbg = np.concatenate([np.full(n, spec.v_min), np.zeros(nd), np.full(nc, spec.v_min),
                              np.zeros(nt)])
        ubg = np.concatenate([np.full(n, spec.v_max), np.full(nd, np.inf), np.full(nc, spec.v_max),
                              np.full(nt, np.inf)])
        return lbx, ubx, lbg, ubg

    def symbols(self, mode: SlackLayout) -> tuple[Any, Any | None, Any]:
        """SX symbols of the inputs, the slacks of ``mode`` (None if none) and ``p``."""
        ns = self.decision.n_slacks(mode)
        u = ca.SX.sym("u", self.decision.n_inputs)
        s = ca.SX.sym("s", ns) if ns else None
        p = ca.SX.sym("p", self.parameters.size)
        return u, s, p

    # ------------------------------------------------------- functions
    def plan_cost_function(self) -> ca.Function:
        """Function (u, p) -> objective of eq. (4)-(5) without slack."""
        u = ca.SX.sym("u", self.decision.n_inputs)
        p = ca.SX.sym("p", self.parameters.size)
        _, f = self.constraints_and_cost(self.predict(u, p), p, None)
        return ca.Function("mpc_cost", [u, p], [f])

    def trajectory_function(self) -> ca.Function:
        """Function (u, p) -> x, v (N+1), y and vy (K, N+1) heading coords, xc, vc (N+1)."""
        u = ca.SX.sym("u", self.decision.n_inputs)
        p = ca.SX.sym("p", self.parameters.size)
        m = self.predict(u, p)
        k_n, n1 = self.n_pedestrians, self.spec.horizon_steps + 1
        outs = [ca.vertcat(*m.x), ca.vertcat(*m.v)]
        if self.kind == "explicit" and k_n:
            outs.append(ca.horzcat(*[ca.vertcat(*yk) for yk in m.y]).T)
            outs.append(ca.horzcat(*[ca.vertcat(*vk) for vk in m.vy]).T)
        else:
            outs.append(ca.SX.zeros(k_n, n1))
            outs.append(ca.SX.zeros(k_n, n1))
        outs += [ca.vertcat(*m.xc), ca.vertcat(*m.vc)]
        return ca.Function("mpc_traj", [u, p], [ca.densify(o) for o in outs])
