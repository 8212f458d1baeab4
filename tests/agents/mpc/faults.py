"""A test double of the MPC backend that forces solver failures."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Literal, TypeAlias

import numpy as np

from negotiation.agents.mpc.backend import Attempt, Backend, Guess
from negotiation.agents.mpc.formulation import Formulation
from negotiation.agents.mpc.layout import SlackLayout
from negotiation.agents.mpc.solution import FloatArray
from negotiation.agents.mpc.sqp import SqpBackend

Fault: TypeAlias = Literal["status", "nan"] | None


class FaultyBackend:
    """Wraps a backend; ``fault`` marks every attempt failed (``"status"``) or NaN (``"nan"``).

    ``"status"``: the attempt keeps its point but reports ``Injected_Failure``;
    ``"nan"``: the solver's output is replaced by NaN before the checks, as a numerically
    failed solve would return it. ``None`` passes attempts through.
    """

    def __init__(self, inner: Backend, fault: Fault) -> None:
        if fault not in (None, "status", "nan"):
            raise ValueError(f"fault={fault!r} must be None, 'status' or 'nan'")
        self.inner = inner
        self.fault = fault
        self.primary_mode = inner.primary_mode
        self.fallback_mode = inner.fallback_mode

    def prepare(self, p: FloatArray) -> None:
        self.inner.prepare(p)

    def set_input_floors(self, floors: FloatArray) -> None:
        self.inner.set_input_floors(floors)

    def run(self, mode: SlackLayout, guess: Guess, p: FloatArray) -> Attempt:
        attempt = self.inner.run(mode, guess, p)
        if self.fault == "status":
            return replace(attempt, ok=False, status="Injected_Failure")
        if self.fault == "nan":
            raw = attempt.status.split(":")[0]
            return replace(attempt, w=np.full_like(attempt.w, np.nan), cost=math.nan, ok=False,
                           status=f"{raw}:non-finite", soft=False, lam_x=None, lam_g=None)
        return attempt


def failing(fault: Fault) -> Callable[[Formulation], FaultyBackend]:
    """A backend factory: the fast SQP backend with ``fault`` injected."""

    def build(formulation: Formulation) -> FaultyBackend:
        return FaultyBackend(SqpBackend(formulation), fault)

    return build
