"""The world: the state of every body and one step of pure dynamics."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from negotiation.dynamics import (
    VehicleState,
    footprint_clearance,
    pedestrian_step,
    vehicle_step,
)
from negotiation.metrics import time_to_collision
from negotiation.scenarios.base import InitialState, Scenario


@dataclass(frozen=True, slots=True)
class WorldState:
    """Everything that moves.

    Attributes:
        step: steps since the start.
        time: simulation time [s], ``step * dt`` (no accumulated rounding).
        vehicle: the vehicle's state.
        positions: ``(N, 2)`` pedestrian positions [m].
        velocities: ``(N, 2)`` pedestrian velocities [m/s].
        zones: ``(N,)`` pedestrian zones (``Zone`` codes).

    """

    step: int
    time: float
    vehicle: VehicleState
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    zones: NDArray[np.int64]


class Contact(NamedTuple):
    """How the vehicle and the pedestrians stand relative to each other.

    A named tuple (immutable, typed): it is built on every step.

    Attributes:
        clearance: ``(N,)`` gap between footprint and each pedestrian's body [m].
        collided: the footprint touches a pedestrian.
        passed: the vehicle's rear is past every pedestrian.
        ttc: ``(N,)`` time-to-collision with each pedestrian [s] (see ``negotiation.metrics``).

    """

    clearance: NDArray[np.float64]
    collided: bool
    passed: bool
    ttc: NDArray[np.float64]


def initial_world(initial: InitialState, scenario: Scenario) -> WorldState:
    """The world at time 0."""
    return WorldState(
        step=0,
        time=0.0,
        vehicle=initial.vehicle,
        positions=initial.positions.copy(),
        velocities=initial.velocities.copy(),
        zones=scenario.zones.zones_of(initial.positions[:, 1]),
    )


def world_step(
    world: WorldState,
    acceleration: float,
    emergency_brake: bool,
    pedestrian_velocities: NDArray[np.float64],
    scenario: Scenario,
) -> WorldState:
    """Advance every body by ``scenario.dt``: vehicle, pedestrians, then zones."""
    dt = scenario.dt
    vehicle = vehicle_step(world.vehicle, acceleration, emergency_brake, scenario.vehicle, dt)
    positions, velocities = pedestrian_step(
        world.positions, pedestrian_velocities, scenario.pedestrian, dt
    )
    return WorldState(
        step=world.step + 1,
        time=(world.step + 1) * dt,
        vehicle=vehicle,
        positions=positions,
        velocities=velocities,
        zones=scenario.zones.zones_of(positions[:, 1]),
    )


def contact(world: WorldState, scenario: Scenario) -> Contact:
    """Clearances, collision, passing and open conflicts of a world state."""
    radius = scenario.pedestrian.radius
    vehicle = scenario.vehicle
    half_length = vehicle.half_length
    vehicle_x = world.vehicle.x
    positions = world.positions
    gap = footprint_clearance(vehicle_x, vehicle, positions)
    gap -= radius  # in place: the clearance array is ours
    collided = bool(gap.min() <= 0.0)
    # every body is behind the rear iff the foremost one is: x + r is monotone in x, so
    # max(x) + r < rear gives the same verdict as testing each pedestrian
    passed = bool(positions[:, 0].max() + radius < vehicle_x - half_length)
    return Contact(
        clearance=np.maximum(gap, 0.0) if collided else gap,
        collided=collided,
        passed=passed,
        ttc=time_to_collision(
            vehicle_x, world.vehicle.speed, positions, world.velocities,
            half_length, vehicle.half_width, radius, scenario.scoring,
        ),
    )
