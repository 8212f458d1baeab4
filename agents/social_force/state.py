"""Crossing states, the vehicle as the pedestrians see it, and the pedestrians' state."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from negotiation.validation import (
    require_finite,
    require_positive,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

# Plain-int copies of the CrossingState values: numpy converts IntEnum members slowly.
_APPROACH = 0
_WAIT = 1
_CROSS = 2
_FINISH = 3


class CrossingState(IntEnum):
    """Crossing state of a pedestrian (Yang et al. 2020, Sec. III)."""

    APPROACH = 0
    WAIT = 1
    CROSS = 2
    FINISH = 3


@dataclass(frozen=True, slots=True)
class VehicleSnapshot:
    """The vehicle as the pedestrians see it at one instant.

    Attributes:
        x: position of the footprint's centre along the road [m] (``y = 0``).
        v: speed along +x [m/s].
        length: footprint length along x [m].
        width: footprint width along y [m].

    """

    x: float
    v: float
    length: float = 4.5  # [m] a mid-size passenger car
    width: float = 1.8  # [m]

    def __post_init__(self) -> None:
        require_finite("VehicleSnapshot.x", self.x, "m")
        require_finite("VehicleSnapshot.v", self.v, "m/s")
        require_positive("VehicleSnapshot.length", self.length, "m")
        require_positive("VehicleSnapshot.width", self.width, "m")


@dataclass(frozen=True, slots=True)
class SfmState:
    """State of N pedestrians; treat every array as read-only.

    Build it with ``initial_state`` (which checks shapes); ``sfm_step`` trusts it.

    Attributes:
        positions: ``(N, 2)`` positions ``(x, y)`` [m].
        velocities: ``(N, 2)`` velocities [m/s].
        crossing_states: ``(N,)`` ``CrossingState`` values, int64.
        goals: ``(N, 2)`` goals on the far side of the road [m].
        desired_speeds: ``(N,)`` desired speeds ``v0`` [m/s].
        gap_thresholds: ``(N,)`` accepted time gaps [s].
        intent: ``(N,)`` whether each pedestrian intends to cross, bool.

    """

    positions: FloatArray
    velocities: FloatArray
    crossing_states: IntArray
    goals: FloatArray
    desired_speeds: FloatArray
    gap_thresholds: FloatArray
    intent: BoolArray

    @property
    def n(self) -> int:
        """Number of pedestrians."""
        return int(self.positions.shape[0])
