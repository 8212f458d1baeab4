"""The reference backend: the MPC's NLP solved by Ipopt, for the benchmark and the corpus.

The same single-shooting SX graph, constraints and cost as the fast backend (one
:class:`~negotiation.agents.mpc.formulation.Formulation`), solved by ``casadi.nlpsol``
with Ipopt and the exact Hessian, default tolerance (1e-8), always with one slack per
step on the distance constraint (the same optimum as the hard one when feasible, exact
L1 penalty). The problem around it uses the same guesses, comfort-bound relaxation and
plan selection as the fast one; the warm start is primal only.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from negotiation.agents.mpc.backend import Attempt, Guess
from negotiation.agents.mpc.formulation import Formulation
from negotiation.agents.mpc.layout import SlackLayout
from negotiation.agents.mpc.problem import MpcProblem
from negotiation.agents.mpc.solution import FloatArray, MpcSolution, PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec

__all__ = ["IpoptBackend", "reference_problem", "solve_reference"]


class IpoptBackend:
    """Ipopt (``casadi.nlpsol``) on the per-step-slack NLP; no fallback of its own."""

    def __init__(self, formulation: Formulation) -> None:
        self.formulation = formulation
        self.primary_mode: SlackLayout = "step"
        self.fallback_mode: SlackLayout | None = None
        prm = formulation.spec.params
        u, s, p = formulation.symbols("step")
        g, f = formulation.constraints_and_cost(formulation.predict(u, p), p, s, "step")
        w = u if s is None else ca.vertcat(u, s)
        self.solver = ca.nlpsol(
            "mpc_ipopt", "ipopt", {"x": w, "p": p, "f": f, "g": g},
            {"print_time": False, "error_on_fail": False,
             "ipopt": {"print_level": 0, "sb": "yes", "max_iter": prm.ref_max_iter}},
        )
        self._lbx, self._ubx, self._lbg, self._ubg = formulation.bounds("step")
        self._p = np.zeros(formulation.parameters.size)
        self._n_inputs = formulation.decision.n_inputs
        self._slack_tol = formulation.spec.slack_tolerance

    def prepare(self, p: FloatArray) -> None:
        """Keep the parameter vector for this solve's attempts."""
        self._p = p.copy()

    def set_input_floors(self, floors: FloatArray) -> None:
        """Lower bounds of the inputs [m/s^2] in the following attempts."""
        self._lbx[: self._n_inputs] = floors

    def run(self, mode: SlackLayout, guess: Guess, p: FloatArray) -> Attempt:
        """One Ipopt solve from ``guess`` (primal guess only; ``mode`` is always ``step``)."""
        x0 = np.zeros(self._lbx.size)
        x0[: self._n_inputs] = guess.u
        out = self.solver(x0=x0, p=self._p, lbx=self._lbx, ubx=self._ubx,
                          lbg=self._lbg, ubg=self._ubg)
        st = self.solver.stats()
        w = np.asarray(out["x"], dtype=float).ravel()
        cost = float(out["f"])
        status = str(st.get("return_status", "unknown"))
        ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(w)))
        s = w[self._n_inputs :]
        return Attempt(
            name=guess.name,
            w=w,
            cost=cost,
            ok=ok and math.isfinite(cost),
            status=status,
            iterations=int(st.get("iter_count", 0)),
            soft=bool(np.any(s > self._slack_tol)),
        )


def reference_problem(
    spec: ProblemSpec, kind: str = "explicit", n_pedestrians: int = 1, mixed: bool = False
) -> MpcProblem:
    """The MPC problem solved by the Ipopt backend (slow; the benchmark's reference)."""
    return MpcProblem(spec, kind, n_pedestrians, mixed=mixed, backend=IpoptBackend)


def solve_reference(
    spec: ProblemSpec,
    kind: str,
    x_veh: float,
    v_veh: float,
    pedestrians: PedestrianInputs | None,
    n_pedestrians: int | None = None,
    mixed: bool = False,
) -> MpcSolution:
    """One-shot reference solve (builds a reference problem; slow).

    Args:
        spec: the MPC problem's parameters, vehicle and step.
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
    return reference_problem(spec, kind, k_n, mixed).solve(x_veh, v_veh, pedestrians)
