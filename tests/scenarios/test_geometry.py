"""The scenario's geometry fields: paths per vehicle, initial states in the crossing's frame."""

import dataclasses
import math

import numpy as np
import pytest

from negotiation.dynamics import VehicleState
from negotiation.paths import StraightPath
from negotiation.scenarios import get_scenario
from negotiation.zones import ZoneGeometry

TWO_LANES = (StraightPath(origin=(0.0, -1.5)), StraightPath(origin=(0.0, 1.5), heading=math.pi))


def test_todays_scene_has_one_vehicle_on_the_x_axis() -> None:
    scenario = get_scenario("crossing")
    assert scenario.paths == (StraightPath(),)
    assert scenario.n_vehicles == 1
    initial = scenario.sample(np.random.default_rng(3))
    assert initial.vehicles.shape == (1, 3)
    assert initial.vehicle == VehicleState(-12.5, float(initial.vehicles[0, 1]), 0.0)


def test_the_single_vehicle_draw_is_the_scalar_draw_of_before() -> None:
    initial = get_scenario("crossing").sample(np.random.default_rng(7))
    rng = np.random.default_rng(7)
    assert initial.vehicle.speed == float(np.clip(6.0 + 0.5 * rng.standard_normal(), 0.0, 10.0))


def test_several_vehicles_draw_their_speeds_first() -> None:
    one = get_scenario("crossing")
    two = dataclasses.replace(one, paths=TWO_LANES)
    assert two.n_vehicles == 2
    initial = two.sample(np.random.default_rng(5))
    rng = np.random.default_rng(5)
    speeds = np.clip(6.0 + 0.5 * rng.standard_normal(2), 0.0, 10.0)
    np.testing.assert_array_equal(initial.vehicles, [[-12.5, speeds[0], 0.0],
                                                     [-12.5, speeds[1], 0.0]])
    with pytest.raises(ValueError, match="this scene has 2 vehicles, so there is no single"):
        _ = initial.vehicle


def test_pedestrians_are_drawn_in_the_centreline_frame() -> None:
    base = get_scenario("crossing")
    # the same crossing on a road along world y: every pedestrian state turned by 90 degrees
    turned = dataclasses.replace(
        base, zones=ZoneGeometry(centreline=StraightPath(heading=0.5 * math.pi)),
    )
    a = base.sample(np.random.default_rng(11))
    b = turned.sample(np.random.default_rng(11))
    rotate = np.array([[0.0, -1.0], [1.0, 0.0]])  # (x, y) -> (-y, x)
    np.testing.assert_allclose(b.positions, a.positions @ rotate.T, atol=1e-12)
    np.testing.assert_allclose(b.velocities, a.velocities @ rotate.T, atol=1e-12)
    np.testing.assert_allclose(b.goals, a.goals @ rotate.T, atol=1e-12)


@pytest.mark.parametrize("paths", [(), [StraightPath()], (StraightPath(), "lane")])
def test_bad_paths_are_rejected(paths: object) -> None:
    with pytest.raises(ValueError, match="Scenario.paths must be a non-empty tuple of StraightP"):
        dataclasses.replace(get_scenario("crossing"), paths=paths)
