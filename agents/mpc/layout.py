"""Named layouts of the MPC's vectors: parameters, decision variables, constraint rows.

The NLP takes everything that changes between solves in one parameter vector ``p`` and
decides one vector ``w = [u; u_c; s]``. These small objects name every block and slot,
so the model, the packing of a solve's inputs and the warm start never use raw offsets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, TypeAlias

SlackLayout: TypeAlias = Literal["none", "linf", "step"]
"""Slacks of the distance constraint: none, one per pedestrian, or one per step."""

PEDESTRIAN_SLOTS = ("x", "y", "vy", "v_ref", "w3_scale", "d_min", "d_min_contingency")
"""The per-pedestrian scalars of a parameter block, in order (y, vy in heading coordinates)."""


@dataclass(frozen=True, slots=True)
class ParameterLayout:
    """Where each value sits in the parameter vector ``p``.

    ``p = [x0, v0, block_0, ..., block_{K-1}, (mixed) weight_nominal, weight_contingency]``;
    a pedestrian's block holds :data:`PEDESTRIAN_SLOTS`, then (implicit) the predicted
    positions ``(x, y)`` of steps 1..N, then (mixed) the constant-velocity positions of
    steps 1..N.
    """

    horizon_steps: int
    n_pedestrians: int
    implicit: bool
    mixed: bool

    vehicle_x = 0  # x0 [m]
    vehicle_speed = 1  # v0 [m/s]
    first_block = 2

    @property
    def stride(self) -> int:
        """Length of one pedestrian's block."""
        n = self.horizon_steps
        given = 2 * n if self.implicit else 0
        return len(PEDESTRIAN_SLOTS) + given + (2 * n if self.mixed else 0)

    @property
    def size(self) -> int:
        """Length of ``p``."""
        return self.first_block + self.n_pedestrians * self.stride + (2 if self.mixed else 0)

    @property
    def nominal_weight(self) -> int:
        """Index of the nominal branch's cost weight ``1 - P`` (mixed)."""
        return self.size - 2

    @property
    def contingency_weight(self) -> int:
        """Index of the contingency branch's cost weight ``P`` (mixed)."""
        return self.size - 1

    def block(self, k: int) -> int:
        """Index where pedestrian ``k``'s block starts."""
        return self.first_block + k * self.stride

    def slot(self, k: int, name: str) -> int:
        """Index of pedestrian ``k``'s scalar ``name`` (one of :data:`PEDESTRIAN_SLOTS`)."""
        return self.block(k) + PEDESTRIAN_SLOTS.index(name)

    @property
    def predicted_start(self) -> int:
        """Offset in a block of the given positions of steps 1..N (implicit)."""
        return len(PEDESTRIAN_SLOTS)

    @property
    def cv_start(self) -> int:
        """Offset in a block of the constant-velocity positions of steps 1..N (mixed)."""
        return self.predicted_start + (2 * self.horizon_steps if self.implicit else 0)

    def predicted(self, k: int, i: int) -> tuple[int, int]:
        """Indices of pedestrian ``k``'s given position (x, y) at step ``i + 1`` (implicit)."""
        o = self.block(k) + self.predicted_start + 2 * i
        return o, o + 1

    def cv_predicted(self, k: int, i: int) -> tuple[int, int]:
        """Indices of pedestrian ``k``'s constant-velocity position at step ``i + 1`` (mixed)."""
        o = self.block(k) + self.cv_start + 2 * i
        return o, o + 1


@dataclass(frozen=True, slots=True)
class DecisionLayout:
    """The decision vector ``w = [u(0..N-1); u_c(shared..N-1); s]`` and the rows of ``g``.

    ``u_c`` (mixed only) are the contingency branch's own inputs: it shares the first
    ``shared`` inputs with the nominal plan. ``g = [v(1..N); N blocks of distance rows;
    v_c(shared+1..N); terminal rows; band-stop rows]``, a block holding per pedestrian one
    row per prediction; ``terminal`` rows hold the terminal stop condition, one per
    pedestrian per branch that carries it (without a contingency branch: the one plan);
    ``band_stop`` adds N blocks of one row per pedestrian (the contingency branch's stop
    short of a body in the path band, mixed only).
    """

    horizon_steps: int
    n_pedestrians: int
    mixed: bool
    shared: int  # inputs the contingency branch shares with the nominal plan
    terminal: int = 0  # rows of the terminal stop condition (after the v_c rows)
    band_stop: bool = False  # N blocks of one band-stop row per pedestrian (after those)

    @property
    def n_contingency(self) -> int:
        """Inputs of the contingency branch of its own (0 unless mixed)."""
        return self.horizon_steps - self.shared if self.mixed else 0

    @property
    def n_inputs(self) -> int:
        """Inputs in ``w``: the nominal plan and the contingency branch's own."""
        return self.horizon_steps + self.n_contingency

    @property
    def predictions(self) -> int:
        """Predictions per pedestrian: its model, and (mixed) its constant velocity."""
        return 2 if self.mixed else 1

    @property
    def distance_rows(self) -> int:
        """Distance rows per step: one per prediction per pedestrian."""
        return self.n_pedestrians * self.predictions

    @property
    def n_constraints(self) -> int:
        """Rows of ``g``."""
        n = self.horizon_steps
        return n + n * self.distance_rows + self.n_contingency + self.terminal + self.band_rows

    @property
    def band_rows(self) -> int:
        """Rows of the band-stop condition: one per step per pedestrian, if on."""
        return self.horizon_steps * self.n_pedestrians if self.band_stop else 0

    def n_slacks(self, mode: SlackLayout) -> int:
        """Slacks in ``w`` of slack layout ``mode``."""
        if mode == "linf":
            return self.n_pedestrians
        if mode == "step":
            return self.horizon_steps if self.n_pedestrians else 0
        return 0

    def branch_input(self, i: int) -> int:
        """Index in ``w`` of the contingency branch's input at step ``i``."""
        return i if i < self.shared else self.horizon_steps + i - self.shared
