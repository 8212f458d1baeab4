"""The social force model with several vehicles, each on its own straight path."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from negotiation.agents.social_force import (
    CrossingState,
    SfmState,
    SocialForceParams,
    VehicleSnapshot,
    initial_state,
    predict_positions,
    sfm_step,
    update_states,
    vectorised_step,
    vehicle_repulsion,
    vehicle_rows,
)
from negotiation.dynamics import VehicleParams
from negotiation.paths import StraightPath

DT = 0.1
PARAMS = SocialForceParams()
MINUS_X = (-1.0, 0.0)  # a path heading -x
Stepper = Callable[[SfmState, VehicleSnapshot, SocialForceParams, float], SfmState]


def scene(rng: np.random.Generator, n: int) -> SfmState:
    positions = np.column_stack((rng.uniform(-6, 6, n), rng.uniform(-5, 5, n)))
    velocities = rng.normal(0.0, 1.0, (n, 2))
    states = rng.integers(0, 4, n)
    goals = np.column_stack((rng.uniform(-6, 6, n), rng.choice([-6.0, 6.0], n)))
    return initial_state(
        positions, goals, rng.random(n) < 0.8, rng.uniform(0.8, 2.0, n),
        rng.uniform(1.0, 6.0, n), PARAMS, velocities=velocities, crossing_states=states,
    )


def mirrored_in_x(state: SfmState) -> SfmState:
    flip = np.array([-1.0, 1.0])
    return initial_state(
        state.positions * flip, state.goals * flip, state.intent, state.desired_speeds,
        state.gap_thresholds, PARAMS, velocities=state.velocities * flip,
        crossing_states=state.crossing_states,
    )


def test_snapshot_body_defaults_to_the_vehicle_params() -> None:
    vehicle = VehicleSnapshot(0.0, 5.0)
    assert (vehicle.length, vehicle.width) == (VehicleParams().length, VehicleParams().width)
    assert vehicle.centre == (0.0, 0.0)


def test_snapshot_rejects_a_direction_that_is_not_a_unit_vector() -> None:
    with pytest.raises(ValueError, match=r"VehicleSnapshot.direction must be a unit vector, "
                                         r"got \(1.0, 1.0\)"):
        VehicleSnapshot(0.0, 5.0, direction=(1.0, 1.0))
    with pytest.raises(ValueError, match="VehicleSnapshot.origin must be 2 finite numbers"):
        VehicleSnapshot(0.0, 5.0, origin=(0.0, math.nan))


def test_vehicle_rows_hold_one_row_per_vehicle() -> None:
    path = StraightPath(origin=(0.0, 1.5), heading=math.pi)
    rows = vehicle_rows((VehicleSnapshot(-12.5, 6.0),
                         VehicleSnapshot(-12.5, 5.0, origin=path.origin,
                                         direction=path.direction)))
    assert rows.shape == (2, 8)
    np.testing.assert_array_equal(rows[1], [0.0, 1.5, -1.0, 0.0, -12.5, 5.0, 4.0, 1.8])
    assert VehicleSnapshot(-12.5, 5.0, origin=path.origin,
                           direction=path.direction).centre == (12.5, 1.5)


@pytest.mark.parametrize("stepper", [sfm_step, vectorised_step])
def test_a_vehicle_driving_minus_x_is_the_mirror_image_of_one_driving_plus_x(
    stepper: Stepper,
) -> None:
    rng = np.random.default_rng(3)
    for n in (1, 3, 6):
        state = scene(rng, n)
        plus = VehicleSnapshot(rng.uniform(-15, 5), rng.uniform(0.5, 12.0))
        minus = VehicleSnapshot(plus.x, plus.v, direction=MINUS_X)
        mirror = mirrored_in_x(state)
        for _ in range(5):
            state = stepper(state, plus, PARAMS, DT)
            mirror = stepper(mirror, minus, PARAMS, DT)
            np.testing.assert_allclose(mirror.positions * [-1.0, 1.0], state.positions,
                                       rtol=0, atol=1e-9)
            np.testing.assert_array_equal(mirror.crossing_states, state.crossing_states)


def test_a_far_second_vehicle_changes_nothing() -> None:
    rng = np.random.default_rng(4)
    far = VehicleSnapshot(-1.0e4, 10.0, origin=(0.0, 1.5), direction=MINUS_X)
    for n in (1, 4):
        state = scene(rng, n)
        near = VehicleSnapshot(-6.0, 6.0)
        alone = sfm_step(state, near, PARAMS, DT)
        both = sfm_step(state, (near, far), PARAMS, DT)
        np.testing.assert_array_equal(both.positions, alone.positions)
        np.testing.assert_array_equal(both.crossing_states, alone.crossing_states)


def test_a_waiting_pedestrian_crosses_only_when_every_vehicle_lets_it() -> None:
    waiting = initial_state([[0.0, -3.5]], [[0.0, 6.0]], [True], [1.3], [3.0], PARAMS,
                            crossing_states=[CrossingState.WAIT])
    passed = VehicleSnapshot(10.0, 6.0)  # its rear is beyond the pedestrian
    coming = VehicleSnapshot(-8.0, 6.0, origin=(0.0, 1.5), direction=MINUS_X)  # at x = 8 m
    args = (waiting.positions, waiting.crossing_states, waiting.goals, waiting.gap_thresholds,
            waiting.intent)
    assert update_states(*args, passed, PARAMS)[0] == CrossingState.CROSS
    assert update_states(*args, (passed, coming), PARAMS)[0] == CrossingState.WAIT
    # that vehicle yields to it: the accepted gap shrinks (reacts_to_yield) and it goes
    p = SocialForceParams(reacts_to_yield=True, yield_gap_factor=0.1)
    assert update_states(*args, (passed, coming), p, yield_signal=[[False], [True]])[0] == (
        CrossingState.CROSS)


def test_repulsion_sums_over_the_vehicles() -> None:
    positions = np.array([[0.5, -2.0], [3.0, 2.5]])
    goals = np.array([[0.5, 6.0], [3.0, -6.0]])
    one = VehicleSnapshot(-1.0, 5.0, origin=(0.0, -1.5))
    two = VehicleSnapshot(-2.0, 5.0, origin=(0.0, 1.5), direction=MINUS_X)
    total = vehicle_repulsion(positions, goals, (one, two), PARAMS)
    np.testing.assert_allclose(total, vehicle_repulsion(positions, goals, one, PARAMS)
                               + vehicle_repulsion(positions, goals, two, PARAMS), atol=1e-15)


def test_compiled_step_equals_vectorised_step_with_two_vehicles() -> None:
    rng = np.random.default_rng(11)
    for params in (PARAMS, SocialForceParams(reacts_to_yield=True)):
        for n in (1, 2, 7):
            state = scene(rng, n)
            vehicles = (
                VehicleSnapshot(rng.uniform(-15, 5), rng.uniform(0.5, 12.0), origin=(0.0, -1.5)),
                VehicleSnapshot(rng.uniform(-15, 5), rng.uniform(0.0, 12.0), origin=(0.0, 1.5),
                                direction=MINUS_X),
            )
            yields = rng.random((2, n)) < 0.5
            for _ in range(5):
                compiled = sfm_step(state, vehicles, params, DT, yield_signal=yields)
                state = vectorised_step(state, vehicles, params, DT, yield_signal=yields)
                np.testing.assert_allclose(compiled.positions, state.positions, atol=1e-12)
                np.testing.assert_allclose(compiled.velocities, state.velocities, atol=1e-12)
                np.testing.assert_array_equal(compiled.crossing_states, state.crossing_states)


def test_prediction_moves_every_vehicle_along_its_own_path() -> None:
    rng = np.random.default_rng(12)
    state = scene(rng, 3)
    vehicles = (VehicleSnapshot(-12.5, 6.0, origin=(0.0, -1.5)),
                VehicleSnapshot(-12.5, 5.0, origin=(0.0, 1.5), direction=MINUS_X))
    prediction = predict_positions(state, vehicles, PARAMS, DT, 15)
    for k in range(15):
        moved = tuple(v.moved(v.x + v.v * (k * DT)) for v in vehicles)
        state = vectorised_step(state, moved, PARAMS, DT)
        np.testing.assert_allclose(prediction[k + 1], state.positions, rtol=0, atol=1e-10)
