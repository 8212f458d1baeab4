"""The road's centreline in each vehicle's path frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from negotiation.paths import StraightPath
from negotiation.road_frame import RoadFrame, road_of
from negotiation.scenarios import get_scenario


def test_today_s_vehicle_drives_on_the_centreline() -> None:
    road = road_of(get_scenario("paper-sfm"))
    assert road == RoadFrame(offset=0.0, mirrored=False)
    assert road.is_centred
    rows = np.array([[1.0, -3.5, 0.0, 1.0]])
    assert road.to_road(rows) is rows  # no copy on the centreline
    points, lateral = rows[:, :2], rows[:, 1]
    assert road.to_path(points) is points
    assert road.lateral(lateral) is lateral


def test_both_lanes_of_two_way_see_the_road_half_a_road_to_their_left() -> None:
    scenario = get_scenario("two-way")
    assert road_of(scenario, "vehicle_0") == RoadFrame(offset=1.5, mirrored=False)
    assert road_of(scenario, "vehicle_1") == RoadFrame(offset=1.5, mirrored=True)


def test_shifts_are_measured_from_the_centreline_and_back() -> None:
    road = RoadFrame(offset=1.5)
    rows = np.array([[2.0, -1.75, 0.1, 1.2], [3.0, 4.5, 0.0, -1.0]])
    shifted = road.to_road(rows)
    np.testing.assert_array_equal(shifted, [[2.0, -3.25, 0.1, 1.2], [3.0, 3.0, 0.0, -1.0]])
    np.testing.assert_array_equal(rows[:, 1], [-1.75, 4.5])  # the input is left alone
    np.testing.assert_array_equal(road.lateral(rows[:, 1]), [-3.25, 3.0])
    np.testing.assert_array_equal(road.to_path(shifted[:, :2]), rows[:, :2])
    path = np.zeros((2, 3, 2))  # (N, H, 2) predictions shift as well
    assert road.to_path(path)[..., 1].tolist() == [[1.5] * 3] * 2


def test_a_lane_against_the_centreline_is_mirrored() -> None:
    road = RoadFrame.between(StraightPath(origin=(5.0, -2.0), heading=math.pi), StraightPath())
    assert road == RoadFrame(offset=-2.0, mirrored=True)


def test_bad_roads_are_refused() -> None:
    with pytest.raises(ValueError, match=r"^the road's centreline \(heading 0.3 rad\) must be "
                       r"parallel to the vehicle's path \(heading 0.0 rad\)"):
        RoadFrame.between(StraightPath(), StraightPath(heading=0.3))
    with pytest.raises(ValueError, match="RoadFrame.offset"):
        RoadFrame(offset=math.nan)
    with pytest.raises(ValueError, match=r"^RoadFrame.mirrored must be a bool, got 1$"):
        RoadFrame(mirrored=1)  # type: ignore[arg-type]
    two_way = get_scenario("two-way")
    with pytest.raises(ValueError, match=r"^scenario 'two-way' has 2 vehicles: name the one "
                       r"whose road frame to take, one of vehicle_0, vehicle_1$"):
        road_of(two_way)
    with pytest.raises(ValueError, match=r"^scenario 'two-way' has no vehicle 'vehicle'; its "
                       r"vehicles: vehicle_0, vehicle_1$"):
        road_of(two_way, "vehicle")
