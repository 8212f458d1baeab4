"""Which side of its path each pedestrian started on, as a vehicle controller remembers it.

A vehicle sees the pedestrians in its own path frame ``(s, d)``: a pedestrian may
start on either side (``d < 0`` crosses towards ``+d``, ``d > 0`` towards ``-d``),
so rules written for today's walker (from ``-d``) apply to the other one mirrored.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class StartSides:
    """Per pedestrian the sign of its first observed ``d``: ``+1`` on the left, ``-1`` else."""

    def __init__(self) -> None:
        self._sides: FloatArray | None = None

    def reset(self) -> None:
        """Forget the sides (a new episode)."""
        self._sides = None

    def sides(self, pedestrians: FloatArray) -> FloatArray:
        """``(N,)`` start sides, latched at the first call (or when N changes)."""
        side = np.where(pedestrians[:, 1] > 0.0, 1.0, -1.0)
        if self._sides is None or self._sides.shape != side.shape:
            self._sides = side
        return self._sides

    def crossing_heading(self, pedestrians: FloatArray) -> FloatArray:
        """``(N,)`` +1 if each pedestrian crosses towards +d, -1 towards -d.

        ``pedestrians`` are ``(N, 4)`` rows ``(s, d, v_s, v_d)`` [m, m/s].

        A walker from ``-d`` crosses towards ``+d`` unless it is on the far side
        (``d > 0``) walking back to the road (``v_d < 0``); a walker from ``+d``
        follows the same rule mirrored, so a mirrored scene gets the mirrored heading.
        """
        mirror = -self.sides(pedestrians)  # +1 for today's walker from -d
        back = (mirror * pedestrians[:, 1] > 0.0) & (mirror * pedestrians[:, 3] < 0.0)
        return mirror * np.where(back, -1.0, 1.0)
