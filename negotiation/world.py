"""The world: the state of every body and one step of pure dynamics."""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from negotiation.dynamics import (
    VehicleState,
    clearance_of,
    footprint_clearance,
    pedestrian_step,
    vehicle_step,
)
from negotiation.metrics import time_to_collision, time_to_collision_of
from negotiation.scenarios.base import InitialState, Scenario


class WorldState(NamedTuple):
    """Everything that moves (a named tuple, immutable and typed: built on every step).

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
        closest: the smallest of those gaps [m].
        collided: the footprint touches a pedestrian.
        passed: the vehicle's rear is past every pedestrian.
        ttc: ``(N,)`` time-to-collision with each pedestrian [s] (see ``negotiation.metrics``).
        soonest: the smallest of those times [s].

    """

    clearance: NDArray[np.float64]
    closest: float
    collided: bool
    passed: bool
    ttc: NDArray[np.float64]
    soonest: float


@functools.lru_cache(maxsize=16)
def _reach(half_length: float, half_width: float, radius: float) -> NDArray[np.float64]:
    """``(2,)`` half extents of the footprint grown by the body radius [m] (built once)."""
    reach = np.array((half_length + radius, half_width + radius))
    reach.flags.writeable = False
    return reach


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


# up to this many pedestrians the contact is computed in plain floats: numpy's per-call
# overhead (~0.3-1 µs on arrays of a few elements) outweighs its loop below it. Measured
# on the project's machine: 3.8 µs against 18 µs for 1 pedestrian, even at about 14.
SCALAR_CONTACT_MAX = 12


def contact(world: WorldState, scenario: Scenario) -> Contact:
    """Clearances, collision, passing and open conflicts of a world state."""
    if world.positions.shape[0] <= SCALAR_CONTACT_MAX:
        return contact_scalar(world, scenario)
    return contact_vectorised(world, scenario)


def _contact(
    gap: NDArray[np.float64], closest: float, front_offset: float, ttc: NDArray[np.float64],
    soonest: float, scenario: Scenario,
) -> Contact:
    """The verdicts from gaps (less the radius), x offset of the foremost body and TTCs.

    Gaps and offsets in [m], TTCs in [s]; ``closest`` and ``soonest`` are their minima.
    """
    collided = closest <= 0.0
    # every body is behind the rear iff the foremost one is: x + r is monotone in x, so
    # max(x) + r < rear gives the same verdict as testing each pedestrian
    passed = front_offset + scenario.pedestrian.radius < -scenario.vehicle.half_length
    return Contact(
        clearance=np.maximum(gap, 0.0) if collided else gap,
        closest=max(closest, 0.0),
        collided=collided,
        passed=passed,
        ttc=ttc,
        soonest=soonest,
    )


def contact_vectorised(world: WorldState, scenario: Scenario) -> Contact:
    """``contact`` in numpy, for many pedestrians."""
    radius = scenario.pedestrian.radius
    vehicle = scenario.vehicle
    offsets = world.positions - (world.vehicle.x, 0.0)  # in the vehicle's frame
    gap = footprint_clearance(offsets, vehicle)
    gap -= radius  # in place: the clearance array is ours
    ttc = time_to_collision(
        offsets, world.velocities, world.vehicle.speed,
        _reach(vehicle.half_length, vehicle.half_width, radius), scenario.scoring,
    )
    return _contact(
        gap, float(np.minimum.reduce(gap)), float(np.maximum.reduce(offsets[:, 0])), ttc,
        float(np.minimum.reduce(ttc)), scenario,
    )


def contact_scalar(world: WorldState, scenario: Scenario) -> Contact:
    """``contact`` in plain floats, one pedestrian at a time, for a few pedestrians."""
    radius = scenario.pedestrian.radius
    half_length = scenario.vehicle.half_length
    half_width = scenario.vehicle.half_width
    vehicle_x = world.vehicle.x
    speed = world.vehicle.speed
    reach = (half_length + radius, half_width + radius)
    scoring = scenario.scoring
    gaps = []
    ttcs = []
    offsets_x = []
    for (x, y), (_, vy) in zip(world.positions.tolist(), world.velocities.tolist(), strict=True):
        dx = x - vehicle_x
        offsets_x.append(dx)
        gaps.append(clearance_of(dx, y, half_length, half_width) - radius)
        ttcs.append(time_to_collision_of(dx, y, vy, speed, reach, scoring))
    return _contact(
        np.array(gaps), min(gaps), max(offsets_x), np.array(ttcs), min(ttcs), scenario
    )
