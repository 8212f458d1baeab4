"""Pedestrian-aware vehicle MPC (paper eq. 1-8): one problem, any backend.

The vehicle drives along +x on the line y = 0; pedestrian k walks along +y
(``heading = -1`` mirrors a pedestrian coming from +y). :class:`MpcProblem` puts the
parts together, each in its own module:

* ``spec.py``: what the problem is built from (``MpcParams``, the scenario's vehicle
  limits, body radius and step; derived ``d_min``, comfort bound);
* ``layout.py``: the named parameter and decision layouts;
* ``inputs.py``: validation and packing of one solve's pedestrian inputs;
* ``formulation.py``: the NLP written once (model of eq. 1-3, cost of eq. 4-5, the soft
  distance constraint of eq. 6c in three slack layouts, bounds);
* ``backend.py``: the backend protocol; ``sqp.py`` (fast: sqpmethod + daqp, Gauss-Newton)
  and ``reference.py`` (Ipopt) implement it;
* ``multistart.py``: the yield-or-go guesses, staged attempts, comfort-bound relaxation
  and plan selection (plain numpy);
* ``solution.py``: the solution type and the shifted-plan fallback.

Distance constraint, eq. (6c), soft-safe
    dx^2 + dy^2 + s_k >= d_min_k^2 with one slack s_k >= 0 per pedestrian
    (L-infinity layout), cost ``slack_l1_weight s + slack_l2_weight s^2``.
    The exact L1 penalty gives the hard-constraint solution whenever one
    exists, and every QP stays feasible from any initial guess.  If no
    attempt is free of violation (pedestrian already closer than d_min), the
    problem is re-solved with one slack per step (shared by all pedestrians,
    so the QP does not grow with K), and the plan with the least speed-weighted
    violation wins. The solution reports ``soft=True`` and ``max_violation_m``;
    it never crashes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any, Literal, TypeAlias

import numpy as np

from negotiation.agents.mpc.backend import Attempt, Backend, BackendFactory, Guess
from negotiation.agents.mpc.buffered import Buffered
from negotiation.agents.mpc.formulation import Formulation
from negotiation.agents.mpc.inputs import SolveInputs, pack
from negotiation.agents.mpc.layout import SlackLayout
from negotiation.agents.mpc.multistart import DecisionContext, Multistart, decision_context
from negotiation.agents.mpc.multistart import speed_weighted_violation as violation
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.solution import (
    FloatArray,
    MpcSolution,
    PedestrianInputs,
    frozen_copy,
    readonly,
)
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.agents.mpc.sqp import SqpBackend

Kind: TypeAlias = Literal["explicit", "implicit"]

__all__ = ["Kind", "MpcProblem"]


class MpcProblem:
    """The MPC of one shape (kind, K, mixed), built once, solved with parameters.

    Args:
        spec: parameters, vehicle limits, body and step (``ProblemSpec.for_scenario``).
        kind: ``"explicit"`` (sigmoid pedestrian inside the optimisation) or
            ``"implicit"`` (given pedestrian predictions).
        n_pedestrians: K, fixed at build time (0..20).
        mixed: add a contingency branch against a constant-velocity prediction.
        backend: builds the NLP backend from the formulation (default the fast SQP;
            ``reference.IpoptBackend`` for the reference).
    """

    def __init__(
        self,
        spec: ProblemSpec,
        kind: str = "explicit",
        n_pedestrians: int = 1,
        mixed: bool = False,
        backend: BackendFactory = SqpBackend,
    ) -> None:
        self.formulation = Formulation(spec, kind, n_pedestrians, mixed)
        self.spec = spec
        self.kind: str = kind
        self.n_pedestrians = n_pedestrians
        self.mixed = bool(mixed)
        self._traj_buf = Buffered(self.formulation.trajectory_function())
        self._plan_cost_fn = self.formulation.plan_cost_function()
        self.backend: Backend = backend(self.formulation)
        self.multistart = Multistart(
            spec, self.formulation.decision, self.backend.primary_mode, self.backend.fallback_mode
        )
        self.backend.set_input_floors(self.multistart.floors())

    @property
    def params(self) -> MpcParams:
        """The MPC's parameters (``spec.params``)."""
        return self.spec.params

    def reset(self) -> None:
        """Forget the warm starts (call at the start of an episode)."""
        self.multistart.reset()

    # ------------------------------------------------------------ solving
    def solve(
        self, x_veh: float, v_veh: float, pedestrians: PedestrianInputs | None = None
    ) -> MpcSolution:
        """Plan N accelerations from the current state.

        Args:
            x_veh: vehicle position along the road [m].
            v_veh: vehicle speed [m/s], within ``spec.v_init_range``.
            pedestrians: K pedestrians (None only if K = 0).

        Returns:
            The chosen plan; ``success=False`` if no attempt succeeded (the
            caller must then fall back, e.g. ``shifted(previous)`` or braking).

        Raises:
            ValueError: on non-finite or out-of-range inputs, naming the value.
        """
        t0 = time.perf_counter()
        form = self.formulation
        p, inputs = pack(self.spec, form.parameters, self.kind, x_veh, v_veh, pedestrians)
        self.multistart.inputs = inputs
        lay = form.parameters
        x0, v0 = float(p[lay.vehicle_x]), float(p[lay.vehicle_speed])
        ctx = decision_context(self.spec, self.kind == "implicit", inputs, x0)
        self.backend.prepare(p)

        def run(mode: SlackLayout, guess: Guess) -> Attempt:
            return self.backend.run(mode, guess, p)

        def exposure(w: FloatArray) -> float:
            return self._exposure(w, p, inputs)

        chosen, attempts = self.multistart.solve(
            run, exposure, self.backend.set_input_floors, x0, v0, ctx
        )
        sol = self._solution(p, inputs, chosen, attempts, t0, ctx)
        self.multistart.after_solve(chosen if sol.success else None, attempts, x0, v0, ctx)
        return sol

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
        p, _ = pack(
            self.spec, self.formulation.parameters, self.kind, x_veh, v_veh, pedestrians
        )
        return float(self._plan_cost_fn(np.asarray(accelerations, dtype=float), p))

    # ------------------------------------------------------------- output
    def _traj(self, u: FloatArray, p: FloatArray) -> tuple[FloatArray, ...]:
        """Evaluate the trajectory: x, v (N+1,), y, vy (K, N+1) heading coords, xc, vc."""
        b = self._traj_buf
        b.args[0][:] = u
        b.args[1][:] = p
        b()
        k_n, n1 = self.n_pedestrians, self.spec.horizon_steps + 1
        # CasADi stores column-major: a (K, N+1) output is N+1 columns of K
        y = b.res[2].reshape(n1, k_n).T.copy()
        vy = b.res[3].reshape(n1, k_n).T.copy()
        return b.res[0].copy(), b.res[1].copy(), y, vy, b.res[4].copy(), b.res[5].copy()

    def _exposure(self, w: FloatArray, p: FloatArray, inputs: SolveInputs) -> float:
        """Speed-weighted d_min violation sum_i v(i) max(0, d_min - d(i)) [m^2/s]."""
        xs, vs, yk, _, xc, vc = self._traj(w[: self.formulation.decision.n_inputs], p)
        if self.kind == "explicit":
            own = np.stack([np.broadcast_to(inputs.x[:, None], yk.shape), yk], axis=-1)
        else:
            assert inputs.predicted is not None
            own = inputs.predicted
        branches = [(own, xs, vs, inputs.d_min)]
        if inputs.cv_predicted is not None:
            branches.append((inputs.cv_predicted, xc, vc, inputs.d_min_contingency))
        return violation(branches)

    def _solution(
        self,
        p: FloatArray,
        inputs: SolveInputs,
        chosen: Attempt | None,
        attempts: Sequence[Attempt],
        t_start: float,
        ctx: DecisionContext,
    ) -> MpcSolution:
        """Assemble the (frozen, NaN-free) solution of one solve call."""
        n, k_n = self.spec.horizon_steps, self.n_pedestrians
        nu = self.formulation.decision.n_inputs
        shown = chosen
        if shown is None:  # report the last finite attempt, else zeros
            finite = [a for a in attempts if np.all(np.isfinite(a.w))]
            shown = finite[-1] if finite else None
        w_u = shown.w[:nu] if shown is not None else np.zeros(nu)
        u = w_u[:n]
        xs, vs, ys, _, xc, vc = self._traj(w_u, p)
        ped = np.zeros((k_n, n + 1, 2))
        py_out: FloatArray | None = None
        if k_n:
            if self.kind == "explicit":
                py_out = ys * inputs.heading[:, None]
                ped[:, :, 0] = inputs.x[:, None]
                ped[:, :, 1] = py_out
            else:
                ped[:] = inputs.predicted
        viol, dmin_all = 0.0, math.inf
        preds = [(ped, xs, inputs.d_min)]
        if self.mixed and k_n:
            assert inputs.cv_predicted is not None
            preds.append((inputs.cv_predicted, xc, inputs.d_min_contingency))  # the branch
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
            dt=self.spec.dt,
            contingency_states=readonly(np.column_stack([xc, vc])) if self.mixed else None,
            plan_cost=float(self._plan_cost_fn(w_u, p)) if shown is not None else math.inf,
        )
