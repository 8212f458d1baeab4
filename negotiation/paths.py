"""Paths the vehicles follow, with local coordinates ``(s, d)``.

A path (a lane) gives every world point its local coordinates: ``s`` along the direction of
travel and ``d`` to its left (HighwayEnv's ``AbstractLane.local_coordinates`` is the model).
A vehicle's state is ``(s, speed, acceleration)`` along its path; the core transforms the
pedestrians into each vehicle's frame, so the vehicle-frame functions (contact, TTC, shield)
and the controllers apply to a vehicle on any path. Today's crossing is one path through
``(0, 0)`` heading +x, whose local coordinates are the world's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from negotiation.validation import require_finite


def _exact(value: float) -> float:
    """``value`` with the rounding of ``cos`` / ``sin`` at multiples of pi/2 removed."""
    for exact in (-1.0, 0.0, 1.0):
        if abs(value - exact) < 1e-15:
            return exact
    return value


@dataclass(frozen=True, slots=True)
class StraightPath:
    """A straight path through ``origin`` heading ``heading``.

    Attributes:
        origin: world point where ``s = 0`` and ``d = 0`` [m].
        heading: direction of travel, counter-clockwise from +x [rad].

    """

    origin: tuple[float, float] = (0.0, 0.0)  # [m]
    heading: float = 0.0  # [rad]
    # derived once in __post_init__: the transforms run several times per env step
    _direction: tuple[float, float] = field(init=False, repr=False, compare=False)
    _identity: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.origin, tuple) and len(self.origin) == 2):
            raise ValueError(
                f"StraightPath.origin must be a tuple (x, y) [m], got {self.origin!r}"
            )
        require_finite("StraightPath.origin[0]", self.origin[0], "m")
        require_finite("StraightPath.origin[1]", self.origin[1], "m")
        require_finite("StraightPath.heading", self.heading, "rad")
        direction = (_exact(math.cos(self.heading)), _exact(math.sin(self.heading)))
        object.__setattr__(self, "_direction", direction)
        object.__setattr__(self, "_identity",
                           self.origin == (0.0, 0.0) and direction == (1.0, 0.0))

    @property
    def direction(self) -> tuple[float, float]:
        """Unit vector of travel ``(cos, sin)`` [-], exact at multiples of pi/2."""
        return self._direction

    @property
    def is_identity(self) -> bool:
        """The local coordinates are the world's (origin ``(0, 0)``, heading +x)."""
        return self._identity

    def local_coordinates(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(K, 2)`` world points [m] as ``(s, d)`` [m]: along the path, and to its left.

        On an identity path the input itself is returned (no copy).
        """
        if self.is_identity:
            return points
        c, s = self.direction
        return _rotated(points - self.origin, c, -s)

    def local_velocities(self, velocities: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(K, 2)`` world velocities [m/s] as ``(v_s, v_d)`` [m/s]."""
        if self.is_identity:
            return velocities
        c, s = self.direction
        return _rotated(velocities, c, -s)

    def world_coordinates(self, local: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(K, 2)`` local points ``(s, d)`` [m] as world points [m]."""
        if self.is_identity:
            return local
        c, s = self.direction
        return _rotated(local, c, s) + self.origin

    def world_velocities(self, local: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(K, 2)`` local velocities ``(v_s, v_d)`` [m/s] as world velocities [m/s]."""
        if self.is_identity:
            return local
        c, s = self.direction
        return _rotated(local, c, s)

    def position(self, s: float) -> tuple[float, float]:
        """World point [m] at arc length ``s`` [m] on the path."""
        c, sin = self.direction
        return self.origin[0] + c * s, self.origin[1] + sin * s

    def local_states(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(K, 4)`` world rows ``(x, y, vx, vy)`` as ``(s, d, v_s, v_d)`` [m, m/s]."""
        if self.is_identity:
            return states
        return np.concatenate(
            (self.local_coordinates(states[:, :2]), self.local_velocities(states[:, 2:])),
            axis=1,
        )


def _rotated(vectors: NDArray[np.float64], cos: float, sin: float) -> NDArray[np.float64]:
    """``(..., 2)`` vectors turned counter-clockwise by the angle of ``(cos, sin)``."""
    x = vectors[..., 0]
    y = vectors[..., 1]
    return np.stack((cos * x - sin * y, sin * x + cos * y), axis=-1)


def vehicle_poses(
    states: NDArray[np.float64], paths: Sequence[StraightPath]
) -> NDArray[np.float64]:
    """World rows of the vehicles from their path states.

    Args:
        states: ``(M, 3)`` rows ``(s [m], speed [m/s], acceleration [m/s^2])``, row ``m``
            along ``paths[m]``.
        paths: the M paths.

    Returns:
        ``(M, 5)`` rows ``(x [m], y [m], heading [rad], speed [m/s], acceleration [m/s^2])``.

    """
    if len(paths) != states.shape[0]:
        raise ValueError(
            f"vehicle_poses needs one path per vehicle: {states.shape[0]} states, "
            f"{len(paths)} paths"
        )
    rows = [
        (*path.position(s), path.heading, speed, acceleration)
        for path, (s, speed, acceleration) in zip(paths, states.tolist(), strict=True)
    ]
    return np.array(rows, dtype=np.float64).reshape(len(paths), 5)


def observed_vehicles(
    observation: Mapping[str, Any], paths: Sequence[StraightPath]
) -> NDArray[np.float64]:
    """``(M, 5)`` world rows ``(x, y, heading, speed, acceleration)`` of a pedestrian's view.

    A pedestrian observation carries ``vehicles`` (``(M, 5)``) when there are several
    vehicles and ``vehicle`` (``(3,)``: ``s``, speed, acceleration) when there is one.
    """
    if "vehicles" in observation:
        return np.asarray(observation["vehicles"], dtype=np.float64)
    single = np.asarray(observation["vehicle"], dtype=np.float64).reshape(1, 3)
    return vehicle_poses(single, paths[:1])
