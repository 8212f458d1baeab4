"""The world's contact: the plain-float path for a few pedestrians equals the numpy one."""

import numpy as np
import pytest

from negotiation.dynamics import VehicleState
from negotiation.scenarios import get_scenario
from negotiation.world import (
    WorldState,
    contact_scalar,
    contact_vectorised,
    initial_world,
    vehicle_states,
    world_step,
)
from negotiation.zones import Zone

SCENARIO = get_scenario("crossing")


def world(vehicle_x: float, speed: float, positions: np.ndarray, velocities: np.ndarray
          ) -> WorldState:
    zones = np.full(len(positions), int(Zone.SAFE), dtype=np.int64)
    vehicles = np.array([[vehicle_x, speed, 0.0]])
    return WorldState(0, 0.0, vehicles, positions, velocities, zones, vehicle_states(vehicles))


def assert_same_contact(state: WorldState) -> None:
    vehicle = state.vehicle
    scalar = contact_scalar(vehicle, state.positions, state.velocities, SCENARIO)
    vectorised = contact_vectorised(vehicle, state.positions, state.velocities, SCENARIO)
    assert scalar.collided == vectorised.collided
    assert scalar.passed == vectorised.passed
    assert scalar.closest == pytest.approx(vectorised.closest, abs=1e-12)
    assert scalar.soonest == pytest.approx(vectorised.soonest, abs=1e-12)
    np.testing.assert_allclose(scalar.clearance, vectorised.clearance, rtol=0, atol=1e-12)
    np.testing.assert_allclose(scalar.ttc, vectorised.ttc, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(40))
def test_scalar_contact_equals_the_vectorised_one_on_random_states(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    positions = rng.uniform((-8.0, -5.0), (8.0, 5.0), (n, 2))
    velocities = rng.normal(0.0, 1.0, (n, 2))
    speed = float(rng.choice([0.0, 0.03, rng.uniform(0.0, 10.0)]))
    assert_same_contact(world(float(rng.uniform(-6.0, 6.0)), speed, positions, velocities))


def test_scalar_contact_equals_the_vectorised_one_on_edge_cases() -> None:
    reach_x = SCENARIO.vehicle.half_length + SCENARIO.pedestrian.radius
    reach_y = SCENARIO.vehicle.half_width + SCENARIO.pedestrian.radius
    positions = np.array([
        [0.0, 0.0],  # inside the footprint: a collision
        [reach_x, 0.5], [-reach_x, 0.5],  # on the front and rear edges of the grown slab
        [1.0, reach_y], [1.0, -reach_y],  # on the lateral edges
        [5.0, -3.0], [-5.0, 3.0],
    ])
    velocities = np.array([
        [0.0, 0.0], [0.0, 0.0], [0.0, -0.0], [0.0, 0.0], [0.0, 1.0], [0.0, 1e-300], [0.0, -1.2],
    ])
    for speed in (0.0, 0.05, 0.051, 6.0):
        for k in range(len(positions)):
            assert_same_contact(world(0.0, speed, positions[k:k + 1], velocities[k:k + 1]))
        assert_same_contact(world(0.0, speed, positions, velocities))


def test_the_world_keeps_each_vehicle_row_as_its_vehicle_state() -> None:
    two_way = get_scenario("two-way")
    state = initial_world(two_way.sample(np.random.default_rng(3)), two_way)
    for _ in range(5):
        assert len(state.states) == state.vehicles.shape[0] == two_way.n_vehicles
        assert all(isinstance(row, VehicleState) for row in state.states)
        assert [list(row) for row in state.states] == state.vehicles.tolist()
        m = two_way.n_vehicles
        state = world_step(state, [1.0] * m, [False] * m, np.zeros_like(state.positions), two_way)


def test_with_vehicles_replaces_the_array_and_the_states_together() -> None:
    state = world(0.0, 1.0, np.zeros((1, 2)), np.zeros((1, 2)))
    moved = state.with_vehicles(np.array([[2.5, 3.0, -1.0]]))
    assert moved.states == (VehicleState(2.5, 3.0, -1.0),)
    assert moved.vehicle == VehicleState(2.5, 3.0, -1.0)
    assert moved.positions is state.positions
