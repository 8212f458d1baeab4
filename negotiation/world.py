"""The world: the state of every body and one step of pure dynamics.

Vehicles are the rows ``(s, speed, acceleration)`` of one ``(M, 3)`` array, row ``m``
along the scenario's ``paths[m]``; pedestrians are in the world frame. Contact is computed
per vehicle in its own path frame (the pedestrians transformed into it), so the
vehicle-frame functions below apply to a vehicle on any straight path.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from negotiation.dynamics import (
    VehicleState,
    clearance_of,
    footprint_clearance,
    pedestrian_step,
    single_vehicle,
    vehicle_step,
)
from negotiation.metrics import time_to_collision, time_to_collision_of
from negotiation.scenarios.base import InitialState, Scenario


class WorldState(NamedTuple):
    """Everything that moves (a named tuple, immutable and typed: built on every step).

    Attributes:
        step: steps since the start.
        time: simulation time [s], ``step * dt`` (no accumulated rounding).
        vehicles: ``(M, 3)`` rows ``(s [m], speed [m/s], applied acceleration [m/s^2])``,
            each along its own path.
        positions: ``(N, 2)`` pedestrian positions [m] (world frame).
        velocities: ``(N, 2)`` pedestrian velocities [m/s] (world frame).
        zones: ``(N,)`` pedestrian zones (``Zone`` codes) on the zone map.
        states: the rows of ``vehicles`` as ``VehicleState``s, one per vehicle (the same
            numbers, kept beside the array so no stage rebuilds them; ``initial_world`` and
            ``world_step`` build both, ``with_vehicles`` replaces both).

    """

    step: int
    time: float
    vehicles: NDArray[np.float64]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    zones: NDArray[np.int64]
    states: tuple[VehicleState, ...]

    @property
    def vehicle(self) -> VehicleState:
        """The single vehicle's state (a ``ValueError`` in a scene with several)."""
        if len(self.states) == 1:
            return self.states[0]
        return single_vehicle(self.vehicles)

    def with_vehicles(self, vehicles: NDArray[np.float64]) -> WorldState:
        """This world with the vehicle rows ``(M, 3)`` replaced (array and states together)."""
        return self._replace(vehicles=vehicles, states=vehicle_states(vehicles))


def vehicle_states(vehicles: NDArray[np.float64]) -> tuple[VehicleState, ...]:
    """The rows ``(s, speed, acceleration)`` of ``vehicles`` ``(M, 3)`` as ``VehicleState``s."""
    return tuple([VehicleState._make(row) for row in vehicles.tolist()])


class Contact(NamedTuple):
    """How a vehicle (or every vehicle, see ``combined``) and the pedestrians stand.

    A named tuple (immutable, typed): it is built on every step.

    Attributes:
        clearance: ``(N,)`` gap between footprint and each pedestrian's body [m].
        closest: the smallest of those gaps [m].
        collided: the footprint touches a pedestrian.
        passed: the vehicle's rear is past every pedestrian (every vehicle's, combined).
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
    vehicles = initial.vehicles.copy()
    return WorldState(
        step=0,
        time=0.0,
        vehicles=vehicles,
        positions=initial.positions.copy(),
        velocities=initial.velocities.copy(),
        zones=scenario.zones.zones_at(initial.positions),
        states=vehicle_states(vehicles),
    )


def world_step(
    world: WorldState,
    accelerations: Sequence[float],
    emergency_brakes: Sequence[bool],
    pedestrian_velocities: NDArray[np.float64],
    scenario: Scenario,
) -> WorldState:
    """Advance every body by ``scenario.dt``: vehicles, pedestrians, then zones.

    Args:
        world: the state before the step.
        accelerations: ``M`` commanded accelerations [m/s^2], one per vehicle.
        emergency_brakes: ``M`` emergency flags.
        pedestrian_velocities: ``(N, 2)`` commanded velocities [m/s].
        scenario: limits, step and zone map.

    """
    dt = scenario.dt
    params = scenario.vehicle
    moved = []  # a loop, not a comprehension: no frame of its own per step
    for state, acceleration, emergency in zip(
        world.states, accelerations, emergency_brakes, strict=True
    ):
        moved.append(vehicle_step(state, acceleration, emergency, params, dt))
    states = tuple(moved)
    positions, velocities = pedestrian_step(
        world.positions, pedestrian_velocities, scenario.pedestrian, dt
    )
    return WorldState(
        step=world.step + 1,
        time=(world.step + 1) * dt,
        vehicles=np.array(states, dtype=np.float64),
        positions=positions,
        velocities=velocities,
        zones=scenario.zones.zones_at(positions),
        states=states,
    )


# up to this many pedestrians the contact is computed in plain floats: numpy's fixed cost
# per call outweighs a Python loop on arrays of a few elements (README, Benchmarks)
SCALAR_CONTACT_MAX = 12


def contact(world: WorldState, scenario: Scenario) -> Contact:
    """Clearances, collision, passing and open conflicts of every vehicle at once."""
    return combined(contacts(world, scenario))


def contacts(world: WorldState, scenario: Scenario) -> tuple[Contact, ...]:
    """Each vehicle's contact with the pedestrians, in its own path frame (one per vehicle)."""
    positions, velocities = world.positions, world.velocities
    of = contact_scalar if positions.shape[0] <= SCALAR_CONTACT_MAX else contact_vectorised
    each = []  # a loop, not a comprehension: no frame of its own per step
    for path, state in zip(scenario.paths, world.states, strict=True):
        each.append(
            of(state, positions, velocities, scenario) if path.is_identity
            else of(state, path.local_coordinates(positions),
                    path.local_velocities(velocities), scenario)
        )
    return tuple(each)


def combined(per_vehicle: Sequence[Contact]) -> Contact:
    """The contact of every vehicle at once: any collision, every vehicle passed.

    Clearances and TTCs ``(N,)`` are each pedestrian's smallest over the vehicles.
    """
    if len(per_vehicle) == 1:
        return per_vehicle[0]
    clearance = np.minimum.reduce([touch.clearance for touch in per_vehicle])
    ttc = np.minimum.reduce([touch.ttc for touch in per_vehicle])
    return Contact(
        clearance=clearance,
        closest=min(touch.closest for touch in per_vehicle),
        collided=any(touch.collided for touch in per_vehicle),
        passed=all(touch.passed for touch in per_vehicle),
        ttc=ttc,
        soonest=min(touch.soonest for touch in per_vehicle),
    )


def vehicle_contact(
    vehicle: VehicleState,
    positions: NDArray[np.float64],
    velocities: NDArray[np.float64],
    scenario: Scenario,
) -> Contact:
    """Clearances, collision, passing and open conflicts of one vehicle.

    Args:
        vehicle: its state along its path.
        positions: ``(N, 2)`` pedestrian positions ``(s, d)`` in its path frame [m].
        velocities: ``(N, 2)`` pedestrian velocities ``(v_s, v_d)`` in that frame [m/s].
        scenario: bodies and metric constants.

    """
    if positions.shape[0] <= SCALAR_CONTACT_MAX:
        return contact_scalar(vehicle, positions, velocities, scenario)
    return contact_vectorised(vehicle, positions, velocities, scenario)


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


def contact_vectorised(
    vehicle: VehicleState,
    positions: NDArray[np.float64],
    velocities: NDArray[np.float64],
    scenario: Scenario,
) -> Contact:
    """``vehicle_contact`` in numpy, for many pedestrians (same arguments)."""
    radius = scenario.pedestrian.radius
    body = scenario.vehicle
    offsets = positions - (vehicle.x, 0.0)  # relative to the footprint's centre
    gap = footprint_clearance(offsets, body)
    gap -= radius  # in place: the clearance array is ours
    ttc = time_to_collision(
        offsets, velocities, vehicle.speed,
        _reach(body.half_length, body.half_width, radius), scenario.scoring,
    )
    return _contact(
        gap, float(np.minimum.reduce(gap)), float(np.maximum.reduce(offsets[:, 0])), ttc,
        float(np.minimum.reduce(ttc)), scenario,
    )


def contact_scalar(
    vehicle: VehicleState,
    positions: NDArray[np.float64],
    velocities: NDArray[np.float64],
    scenario: Scenario,
) -> Contact:
    """``vehicle_contact`` in plain floats, one pedestrian at a time (same arguments)."""
    radius = scenario.pedestrian.radius
    half_length = scenario.vehicle.half_length
    half_width = scenario.vehicle.half_width
    vehicle_x = vehicle.x
    speed = vehicle.speed
    reach = (half_length + radius, half_width + radius)
    scoring = scenario.scoring
    gaps = []
    ttcs = []
    offsets_x = []
    for (x, y), (_, vy) in zip(positions.tolist(), velocities.tolist(), strict=True):
        dx = x - vehicle_x
        offsets_x.append(dx)
        gaps.append(clearance_of(dx, y, half_length, half_width) - radius)
        ttcs.append(time_to_collision_of(dx, y, vy, speed, reach, scoring))
    return _contact(
        np.array(gaps), min(gaps), max(offsets_x), np.array(ttcs), min(ttcs), scenario
    )
