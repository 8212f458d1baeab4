import warnings

import casadi as ca
import numpy as np
import pytest

from negotiation.dynamics import (
    PedestrianParams,
    VehicleParams,
    VehicleState,
    double_integrator,
    footprint_clearance,
    pedestrian_step,
    vehicle_step,
)


def test_the_double_integrator_of_eq_3() -> None:
    assert double_integrator(1.0, 2.0, 1.0, 0.5) == (1.0 + 1.0 + 0.125, 2.5)
    x, v = double_integrator(np.zeros(2), np.array([1.0, 2.0]), np.array([0.0, -2.0]), 1.0)
    assert x.tolist() == [1.0, 1.0] and v.tolist() == [1.0, 0.0]


def test_the_double_integrator_is_the_same_for_casadi_symbols() -> None:
    x, v, u = ca.SX.sym("x"), ca.SX.sym("v"), ca.SX.sym("u")
    step = ca.Function("step", [x, v, u], list(double_integrator(x, v, u, 0.1)))
    symbolic = [float(out) for out in step(-12.5, 6.0, -1.3)]
    assert symbolic == list(double_integrator(-12.5, 6.0, -1.3, 0.1))


def test_the_simulator_step_is_the_model_within_the_limits() -> None:
    state = VehicleState(x=-12.5, speed=6.0)
    for u in (-1.3, 0.7, 2.0, -6.0):
        after = vehicle_step(state, u, False, VehicleParams(), 0.1)
        assert (after.x, after.speed) == pytest.approx(double_integrator(state.x, state.speed, u,
                                                                         0.1), abs=1e-12)
        state = after


def test_two_seconds_at_six_metres_per_second_cover_twelve_metres() -> None:
    state = VehicleState(x=-12.5, speed=6.0)
    for _ in range(20):
        state = vehicle_step(state, 0.0, False, VehicleParams(), 0.1)
    assert state.x == pytest.approx(-0.5)
    assert state.speed == pytest.approx(6.0)


def test_constant_acceleration_follows_the_double_integrator() -> None:
    state = VehicleState(x=0.0, speed=2.0)
    for _ in range(10):
        state = vehicle_step(state, 1.0, False, VehicleParams(), 0.1)
    assert state.speed == pytest.approx(3.0)
    assert state.x == pytest.approx(2.0 * 1.0 + 0.5 * 1.0 * 1.0**2)


def test_speed_and_acceleration_stay_within_bounds() -> None:
    params = VehicleParams()
    state = VehicleState(x=0.0, speed=0.3)
    state = vehicle_step(state, -100.0, False, params, 0.1)
    assert state.speed == 0.0  # no reversing
    assert state.acceleration == pytest.approx(-3.0)  # the speed change actually realised
    state = vehicle_step(VehicleState(0.0, 9.95), 100.0, False, params, 0.1)
    assert state.speed == params.max_speed


def test_emergency_brake_overrides_the_command() -> None:
    params = VehicleParams()
    state = vehicle_step(VehicleState(0.0, 6.0), 2.0, True, params, 0.1)
    assert state.acceleration == pytest.approx(-params.emergency_deceleration)


def test_pedestrian_speed_is_capped() -> None:
    params = PedestrianParams(max_speed=2.0)
    positions, velocities = pedestrian_step(
        np.zeros((2, 2)), np.array([[3.0, 4.0], [0.0, 1.0]]), params, 0.5
    )
    assert np.linalg.norm(velocities, axis=1) == pytest.approx([2.0, 1.0])
    assert positions[1] == pytest.approx([0.0, 0.5])


def test_footprint_clearance() -> None:
    params = VehicleParams(length=4.0, width=2.0)
    offsets = np.array([[0.0, 0.0], [5.0, 0.0], [2.0, 4.0], [-5.0, -5.0]])  # from the centre
    assert footprint_clearance(offsets, params) == pytest.approx([0.0, 3.0, 3.0, 5.0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"length": 0.0}, "VehicleParams.length must be a finite number > 0"),
        ({"min_acceleration": 3.0}, "min_acceleration must be below max_acceleration"),
        ({"min_speed": -1.0}, "min_speed must be >= 0 m/s"),
    ],
)
def test_bad_vehicle_params_are_rejected(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        VehicleParams(**kwargs)


def test_speed_cap_with_a_standing_pedestrian_warns_nothing() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, velocities = pedestrian_step(
            np.zeros((2, 2)), np.array([[0.0, 0.0], [3.0, 0.0]]), PedestrianParams(), 0.1
        )
    assert velocities.tolist() == [[0.0, 0.0], [2.5, 0.0]]
