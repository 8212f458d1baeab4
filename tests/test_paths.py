"""Paths: local coordinates (s, d) and back, exact on the axes; vehicle poses in the world."""

import math

import numpy as np
import pytest

from negotiation.paths import StraightPath, observed_vehicles, vehicle_poses

RNG = np.random.default_rng(0)
POINTS = RNG.uniform(-10.0, 10.0, (7, 2))


def test_todays_path_is_the_identity() -> None:
    path = StraightPath()
    assert path.is_identity
    assert path.direction == (1.0, 0.0)
    assert path.local_coordinates(POINTS) is POINTS  # no copy, no arithmetic
    assert path.local_velocities(POINTS) is POINTS
    assert path.world_coordinates(POINTS) is POINTS


def test_a_path_heading_minus_x_negates_both_coordinates_exactly() -> None:
    path = StraightPath(origin=(0.0, 0.0), heading=math.pi)
    assert path.direction == (-1.0, 0.0)
    assert not path.is_identity
    np.testing.assert_array_equal(path.local_coordinates(POINTS), -POINTS)
    np.testing.assert_array_equal(path.local_velocities(POINTS), -POINTS)


def test_d_is_to_the_left_of_travel() -> None:
    north = StraightPath(origin=(1.0, 2.0), heading=0.5 * math.pi)
    assert north.direction == (0.0, 1.0)
    # 3 m ahead and 1 m to the left (west) of the origin
    np.testing.assert_array_equal(north.local_coordinates(np.array([[0.0, 5.0]])), [[3.0, 1.0]])
    assert north.position(3.0) == (1.0, 5.0)


@pytest.mark.parametrize("heading", [0.3, -2.0, math.pi, 0.5 * math.pi])
def test_world_and_local_coordinates_are_inverse(heading: float) -> None:
    path = StraightPath(origin=(2.5, -1.5), heading=heading)
    local = path.local_coordinates(POINTS)
    np.testing.assert_allclose(path.world_coordinates(local), POINTS, rtol=0, atol=1e-12)
    np.testing.assert_allclose(path.world_velocities(path.local_velocities(POINTS)), POINTS,
                               rtol=0, atol=1e-12)
    # distances are kept
    np.testing.assert_allclose(np.hypot(*local.T), np.hypot(*(POINTS - path.origin).T),
                               rtol=1e-12)


def test_local_states_transform_positions_and_velocities() -> None:
    path = StraightPath(origin=(0.0, 1.5), heading=math.pi)
    states = np.array([[1.0, -2.0, 0.0, 1.4]])  # walking world +y
    np.testing.assert_array_equal(path.local_states(states), [[-1.0, 3.5, 0.0, -1.4]])


def test_vehicle_poses_place_each_vehicle_on_its_path() -> None:
    paths = (StraightPath(origin=(0.0, -1.5)), StraightPath(origin=(0.0, 1.5), heading=math.pi))
    states = np.array([[-12.5, 6.0, 0.5], [-12.5, 5.0, -1.0]])
    poses = vehicle_poses(states, paths)
    np.testing.assert_array_equal(
        poses, [[-12.5, -1.5, 0.0, 6.0, 0.5], [12.5, 1.5, math.pi, 5.0, -1.0]]
    )
    assert observed_vehicles({"vehicles": poses}, paths) is not None
    np.testing.assert_array_equal(observed_vehicles({"vehicles": poses}, paths), poses)
    single = observed_vehicles({"vehicle": np.array([-3.0, 6.0, 0.0])}, (StraightPath(),))
    np.testing.assert_array_equal(single, [[-3.0, 0.0, 0.0, 6.0, 0.0]])


def test_vehicle_poses_need_one_path_per_vehicle() -> None:
    with pytest.raises(ValueError, match="one path per vehicle: 2 states, 1 paths"):
        vehicle_poses(np.zeros((2, 3)), (StraightPath(),))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"origin": (0.0,)}, r"StraightPath.origin must be a tuple \(x, y\) \[m\], got \(0.0,\)"),
        ({"origin": (math.nan, 0.0)}, r"StraightPath.origin\[0\] must be a finite number"),
        ({"heading": math.inf}, r"StraightPath.heading must be a finite number \[rad\], got inf"),
    ],
)
def test_bad_paths_are_rejected(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        StraightPath(**kwargs)
