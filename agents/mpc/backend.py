"""The small protocol every NLP backend of the MPC implements, and what it exchanges.

A backend is built from a :class:`~negotiation.agents.mpc.formulation.Formulation` and
solves it from one initial guess at a time; everything else (guesses, plan selection,
the comfort bound's relaxation, the solution) is the backend-independent part in
``multistart.py`` and ``problem.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from negotiation.agents.mpc.layout import SlackLayout
from negotiation.agents.mpc.solution import FloatArray

if TYPE_CHECKING:
    from negotiation.agents.mpc.formulation import Formulation


@dataclass(slots=True)
class Guess:
    """Initial guess of one attempt: inputs ``(nu,)`` [m/s^2], optional multipliers, name."""

    name: str
    u: FloatArray
    lam_x: FloatArray | None = None
    lam_g: FloatArray | None = None


@dataclass(slots=True)
class Attempt:
    """One NLP solve from one initial guess."""

    name: str  # the guess's name
    w: FloatArray  # decision vector [u; s]
    cost: float
    ok: bool  # the backend accepts the point as a solution
    status: str
    iterations: int
    soft: bool  # a slack is active: the plan violates d_min
    lam_x: FloatArray | None = None
    lam_g: FloatArray | None = None


class Backend(Protocol):
    """Solves the formulation's NLP from a guess; the problem does the rest."""

    primary_mode: SlackLayout  # slack layout of the first solves
    fallback_mode: SlackLayout | None  # layout of the soft fallback, None: no fallback

    def prepare(self, p: FloatArray) -> None:
        """Take the packed parameters of this solve's attempts."""
        ...

    def set_input_floors(self, floors: FloatArray) -> None:
        """Lower bounds ``(nu,)`` [m/s^2] of the inputs in the following attempts."""
        ...

    def run(self, mode: SlackLayout, guess: Guess, p: FloatArray) -> Attempt:
        """One solve from ``guess`` with slack layout ``mode``."""
        ...


BackendFactory = Callable[["Formulation"], Backend]
"""Builds a backend for a formulation (``SqpBackend``, ``IpoptBackend``, a test double)."""
