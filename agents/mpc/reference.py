"""Reference solver: the MPC's NLP solved by Ipopt, for the benchmark and the corpus."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.problem import Attempt, FloatArray, Guess, ProblemBase
from negotiation.agents.mpc.solution import MpcSolution, PedestrianInputs

__all__ = ["ReferenceIpoptProblem", "ReferenceOptiProblem", "solve_reference_opti"]


class ReferenceIpoptProblem(ProblemBase):
    """Reference solver: the same NLP solved by Ipopt (``casadi.nlpsol``), exact Hessian.

    The same single-shooting SX graph, constraints and cost as :class:`MpcProblem`,
    Ipopt defaults (tol 1e-8), always with one slack per step on the distance
    constraint (same optimum as the hard one when feasible, exact L1 penalty). It
    uses the same initial guesses, comfort-bound relaxation and plan selection as
    :class:`MpcProblem`, with a primal warm start only. (Until issue 11 this was a
    multiple-shooting ``casadi.Opti`` model; the same model through ``Opti`` with MX
    took about 0.5 s per solve, ``nlpsol`` on the SX graph a few ms.)
    """

    def __init__(
        self, params: MpcParams, kind: str = "explicit", n_pedestrians: int = 1, mixed: bool = False
    ) -> None:
        super().__init__(params, kind, n_pedestrians, mixed)
        self._primary_mode = "step"
        self._has_step_fallback = False
        prm = self.params
        ns = self._n_slack["step"]
        u = ca.SX.sym("u", self._nu)
        p = ca.SX.sym("p", self._np)
        sl = ca.SX.sym("s", ns) if ns else None
        g, f = self._constraints_and_cost(self._model(u, p), p, sl, "step")
        w = u if sl is None else ca.vertcat(u, sl)
        self._solver = ca.nlpsol(
            "mpc_ipopt", "ipopt", {"x": w, "p": p, "f": f, "g": g},
            {"print_time": False, "error_on_fail": False,
             "ipopt": {"print_level": 0, "sb": "yes", "max_iter": prm.ref_max_iter}},
        )
        self._lbx, self._ubx, self._lbg, self._ubg = self._bounds("step")
        self._p_now = np.zeros(self._np)
        self._set_input_floor(self._input_floor)

    def _set_input_floor(self, floor: float) -> None:
        """Lower bound of every input [m/s^2] in the following solves."""
        self._input_floor = floor
        if hasattr(self, "_lbx"):
            self._lbx[: self._nu] = self._floors()

    def _run(self, mode: str, guess: Guess, p: FloatArray) -> Attempt:
        """One Ipopt solve from ``guess`` (primal guess only; ``mode`` unused)."""
        x0 = np.zeros(self._lbx.size)
        x0[: self._nu] = guess.u
        out = self._solver(x0=x0, p=self._p_now, lbx=self._lbx, ubx=self._ubx,
                           lbg=self._lbg, ubg=self._ubg)
        st = self._solver.stats()
        w = np.asarray(out["x"], dtype=float).ravel()
        cost = float(out["f"])
        status = str(st.get("return_status", "unknown"))
        ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(w)))
        s = w[self._nu :]
        return Attempt(
            name=guess.name,
            w=w,
            cost=cost,
            ok=ok and math.isfinite(cost),
            status=status,
            iterations=int(st.get("iter_count", 0)),
            soft=bool(np.any(s > self._slack_tol)),
        )

    def _prepare(self, p: FloatArray) -> None:
        """Keep the parameter vector for this solve's attempts."""
        self._p_now = p.copy()


ReferenceOptiProblem = ReferenceIpoptProblem
"""The reference's former name (it was a ``casadi.Opti`` model)."""


def solve_reference_opti(
    params: MpcParams,
    kind: str,
    x_veh: float,
    v_veh: float,
    pedestrians: PedestrianInputs | None,
    n_pedestrians: int | None = None,
    mixed: bool = False,
) -> MpcSolution:
    """One-shot reference solve (builds a :class:`ReferenceOptiProblem`; slow).

    Args:
        params: MPC parameters.
        kind: ``"explicit"`` or ``"implicit"``.
        x_veh: vehicle position [m].
        v_veh: vehicle speed [m/s].
        pedestrians: pedestrian inputs.
        n_pedestrians: K; default ``len(pedestrians.x)``.
        mixed: add the constant-velocity prediction.
    """
    k_n = n_pedestrians
    if k_n is None:
        k_n = 0 if pedestrians is None else len(np.atleast_1d(pedestrians.x))
    return ReferenceOptiProblem(params, kind, k_n, mixed).solve(x_veh, v_veh, pedestrians)

