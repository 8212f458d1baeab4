"""Pure dynamics of the vehicle and the pedestrians.

A vehicle is a double integrator along its path (paper eq. (3), first two rows):
``double_integrator`` is that model, the one function the simulator (``vehicle_step``,
which adds the limits), the MPC's prediction, its shifted-plan fallback and the safety
shield integrate the vehicle with.
Pedestrians are point masses that follow a commanded velocity up to a speed cap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from negotiation.validation import require_ordered, require_positive


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Shape and limits of the automated vehicle."""

    length: float = 4.0  # [m] footprint along x, centred on the vehicle's position
    width: float = 1.8  # [m] footprint along y, centred on the road
    min_speed: float = 0.0  # [m/s] no reversing
    max_speed: float = 10.0  # [m/s] models.md: speed in [0, 10] m/s
    min_acceleration: float = -6.0  # [m/s^2] models.md: acceleration in [-6, 2] m/s^2
    max_acceleration: float = 2.0  # [m/s^2]
    emergency_deceleration: float = 8.0  # [m/s^2] applied when the emergency flag is set

    def __post_init__(self) -> None:
        require_positive("VehicleParams.length", self.length, "m")
        require_positive("VehicleParams.width", self.width, "m")
        require_ordered(
            "VehicleParams.min_speed", self.min_speed, "max_speed", self.max_speed, "m/s"
        )
        if self.min_speed < 0.0:
            raise ValueError(
                f"VehicleParams.min_speed must be >= 0 m/s (no reversing), got {self.min_speed!r}"
            )
        require_ordered(
            "VehicleParams.min_acceleration",
            self.min_acceleration,
            "max_acceleration",
            self.max_acceleration,
            "m/s^2",
        )
        require_positive(
            "VehicleParams.emergency_deceleration", self.emergency_deceleration, "m/s^2"
        )

    @property
    def half_length(self) -> float:
        """Half the footprint length [m]."""
        return 0.5 * self.length

    @property
    def half_width(self) -> float:
        """Half the footprint width [m]."""
        return 0.5 * self.width


@dataclass(frozen=True, slots=True)
class PedestrianParams:
    """Body and limits of a pedestrian."""

    radius: float = 0.27  # [m] Yang et al. 2020
    max_speed: float = 2.5  # [m/s] Yang et al. 2020

    def __post_init__(self) -> None:
        require_positive("PedestrianParams.radius", self.radius, "m")
        require_positive("PedestrianParams.max_speed", self.max_speed, "m/s")


def double_integrator(position: Any, speed: Any, acceleration: Any, dt: float) -> tuple[Any, Any]:
    """The vehicle model of paper eq. (3), rows 1-2, over one step ``dt`` [s].

    Plain arithmetic, so the same function serves floats (simulator, fallback, safety
    check), numpy arrays and CasADi symbols (the MPC's prediction). No clipping: callers
    bound the acceleration and the speed as their problem asks.

    Args:
        position: along the path [m].
        speed: [m/s].
        acceleration: constant over the step [m/s^2].
        dt: step [s].

    Returns:
        position [m] and speed [m/s] after the step.
    """
    return position + speed * dt + 0.5 * acceleration * dt * dt, speed + dt * acceleration


class VehicleState(NamedTuple):
    """State of a vehicle: position along its path [m], speed [m/s], applied acceleration [m/s^2].

    ``x`` is the arc length ``s`` along the vehicle's path (``negotiation.paths``; on today's
    path, the world x). The world keeps the vehicles as rows ``(x, speed, acceleration)`` of
    one ``(M, 3)`` array. A named tuple (immutable, typed): a new one is built on every step.
    """

    x: float
    speed: float
    acceleration: float = 0.0



def single_vehicle(vehicles: NDArray[np.float64]) -> VehicleState:
    """The state of the only row of ``vehicles`` ``(1, 3)``; a ``ValueError`` for several."""
    if vehicles.shape[0] != 1:
        raise ValueError(
            f"this scene has {vehicles.shape[0]} vehicles, so there is no single vehicle: "
            "use the rows of `vehicles` (one per path)"
        )
    x, speed, acceleration = vehicles[0].tolist()
    return VehicleState(x, speed, acceleration)


def vehicle_step(
    state: VehicleState,
    acceleration: float,
    emergency_brake: bool,
    params: VehicleParams,
    dt: float,
) -> VehicleState:
    """Advance the double integrator by ``dt`` [s] (paper eq. (3), rows 1-2).

    The commanded acceleration [m/s^2] is clipped to the bounds; the emergency
    flag replaces it by ``-emergency_deceleration``. The speed stays within
    ``[min_speed, max_speed]``; the applied acceleration is the one that
    realises the clipped speed change.
    """
    if emergency_brake:
        command = -params.emergency_deceleration
    else:
        command = min(max(acceleration, params.min_acceleration), params.max_acceleration)
    _, unclipped = double_integrator(state.x, state.speed, command, dt)
    speed = min(max(unclipped, params.min_speed), params.max_speed)
    applied = (speed - state.speed) / dt
    x, _ = double_integrator(state.x, state.speed, applied, dt)
    return VehicleState(x=x, speed=speed, acceleration=applied)


def pedestrian_step(
    positions: NDArray[np.float64],
    commanded_velocities: NDArray[np.float64],
    params: PedestrianParams,
    dt: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Move pedestrians with their commanded velocities, capped at ``max_speed``.

    Args:
        positions: ``(N, 2)`` positions [m].
        commanded_velocities: ``(N, 2)`` velocities [m/s].
        params: body and limits.
        dt: step [s].

    Returns:
        new positions ``(N, 2)`` [m] and applied velocities ``(N, 2)`` [m/s].

    """
    velocities = commanded_velocities
    speed = np.hypot(velocities[:, 0], velocities[:, 1])
    if np.maximum.reduce(speed) > params.max_speed:  # .max() without its Python wrapper
        # a standing pedestrian beside a fast one: its speed floor keeps the division finite
        velocities = velocities * (params.max_speed / np.maximum(speed, params.max_speed))[:, None]
    return positions + velocities * dt, velocities


def footprint_clearance(
    offsets: NDArray[np.float64], params: VehicleParams
) -> NDArray[np.float64]:
    """Distance from each point to the vehicle's rectangular footprint.

    Args:
        offsets: ``(N, 2)`` points relative to the footprint's centre [m].
        params: vehicle shape.

    Returns:
        ``(N,)`` distances [m], 0 for points inside the footprint.

    """
    outside = np.abs(offsets)
    outside -= (params.half_length, params.half_width)
    np.maximum(outside, 0.0, out=outside)
    return np.hypot(outside[:, 0], outside[:, 1])


def clearance_of(
    offset_x: float, offset_y: float, half_length: float, half_width: float
) -> float:
    """``footprint_clearance`` of one point in plain floats (cheaper for a few) [m].

    Args:
        offset_x: the point relative to the footprint's centre, along x [m].
        offset_y: the same across [m].
        half_length: half the footprint's length [m].
        half_width: half the footprint's width [m].

    """
    along = max(abs(offset_x) - half_length, 0.0)
    across = max(abs(offset_y) - half_width, 0.0)
    return math.hypot(along, across)
