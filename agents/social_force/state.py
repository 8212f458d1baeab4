"""Crossing states, the vehicles as the pedestrians see them, and the pedestrians' state."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from negotiation.dynamics import VehicleParams
from negotiation.validation import (
    require_finite,
    require_positive,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


class CrossingState(IntEnum):
    """Crossing state of a pedestrian (Yang et al. 2020, Sec. III)."""

    APPROACH = 0
    WAIT = 1
    CROSS = 2
    FINISH = 3


# Plain ints of the CrossingState values for array code and the compiled kernel:
# numpy converts IntEnum members slowly.
APPROACH = int(CrossingState.APPROACH)
WAIT = int(CrossingState.WAIT)
CROSS = int(CrossingState.CROSS)
FINISH = int(CrossingState.FINISH)

DEFAULT_VEHICLE = VehicleParams()
"""The vehicle body a ``VehicleSnapshot`` has unless told otherwise."""

# Columns of a row of ``vehicle_rows`` (one row per vehicle, all SI units).
ORIGIN_X = 0  # [m] world point of the vehicle's path where s = 0
ORIGIN_Y = 1  # [m]
DIRECTION_X = 2  # [-] unit heading of the path
DIRECTION_Y = 3  # [-]
POSITION = 4  # [m] s of the footprint's centre along the path
SPEED = 5  # [m/s] along the path
LENGTH = 6  # [m] footprint along the path
WIDTH = 7  # [m] footprint across the path
VEHICLE_COLUMNS = 8


@dataclass(frozen=True, slots=True)
class VehicleSnapshot:
    """A vehicle as the pedestrians see it at one instant, on its straight path.

    The footprint is the rectangle ``[x - L/2, x + L/2] x [-W/2, W/2]`` in the
    path's coordinates ``(s, d)`` (``s`` along ``direction`` from ``origin``,
    ``d`` to its left). The defaults are today's scene: the path through the
    origin heading +x, so ``s`` is the world x and ``d`` the world y.

    Attributes:
        x: position of the footprint's centre along the path, ``s`` [m].
        v: speed along the path [m/s].
        length: footprint length along the path [m].
        width: footprint width across the path [m].
        origin: world point ``(x, y)`` of the path where ``s = 0`` [m].
        direction: unit vector ``(x, y)`` of the path's heading [-].

    """

    x: float
    v: float
    length: float = DEFAULT_VEHICLE.length
    width: float = DEFAULT_VEHICLE.width
    origin: tuple[float, float] = (0.0, 0.0)
    direction: tuple[float, float] = (1.0, 0.0)

    def __post_init__(self) -> None:
        require_finite("VehicleSnapshot.x", self.x, "m")
        require_finite("VehicleSnapshot.v", self.v, "m/s")
        require_positive("VehicleSnapshot.length", self.length, "m")
        require_positive("VehicleSnapshot.width", self.width, "m")
        for name, value in (("origin", self.origin), ("direction", self.direction)):
            if len(value) != 2 or not all(math.isfinite(c) for c in value):
                raise ValueError(f"VehicleSnapshot.{name} must be 2 finite numbers, got {value!r}")
        norm = math.hypot(*self.direction)
        if abs(norm - 1.0) > 1e-9:
            raise ValueError(
                f"VehicleSnapshot.direction must be a unit vector, got {self.direction!r} "
                f"(norm {norm!r})"
            )

    @property
    def centre(self) -> tuple[float, float]:
        """World position ``(x, y)`` of the footprint's centre [m]."""
        (ox, oy), (ux, uy) = self.origin, self.direction
        return ox + self.x * ux, oy + self.x * uy

    def moved(self, s: float) -> VehicleSnapshot:
        """The same vehicle at ``s`` [m] along its path."""
        return VehicleSnapshot(s, self.v, self.length, self.width, self.origin, self.direction)


Vehicles = VehicleSnapshot | Sequence[VehicleSnapshot]
"""One vehicle or several: every SFM function takes either."""


def vehicle_rows(vehicles: Vehicles) -> FloatArray:
    """The vehicles as rows ``(M, VEHICLE_COLUMNS)`` (columns ``ORIGIN_X`` ... ``WIDTH``)."""
    fleet = (vehicles,) if isinstance(vehicles, VehicleSnapshot) else tuple(vehicles)
    rows = np.empty((len(fleet), VEHICLE_COLUMNS))
    for row, vehicle in zip(rows, fleet, strict=True):
        row[ORIGIN_X], row[ORIGIN_Y] = vehicle.origin
        row[DIRECTION_X], row[DIRECTION_Y] = vehicle.direction
        row[POSITION] = vehicle.x
        row[SPEED] = vehicle.v
        row[LENGTH] = vehicle.length
        row[WIDTH] = vehicle.width
    return rows


def path_coordinates(
    px: FloatArray, py: FloatArray, row: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """World points ``(N,)`` in one vehicle row's path frame: ``(s, d)`` [m], each ``(N,)``."""
    ux = row[DIRECTION_X]
    uy = row[DIRECTION_Y]
    rx = px - row[ORIGIN_X]
    ry = py - row[ORIGIN_Y]
    return rx * ux + ry * uy, ry * ux - rx * uy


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
