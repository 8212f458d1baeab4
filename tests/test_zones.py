import dataclasses
import math
import pickle

import numpy as np
import pytest

from negotiation.paths import StraightPath
from negotiation.zones import Zone, ZoneGeometry


def test_boundaries_belong_to_the_inner_zone() -> None:
    zones = ZoneGeometry(road_width=3.0, near_zone_depth=2.0)
    assert zones.zone_of((0.0, 0.0)) is Zone.ROAD
    assert zones.zone_of((5.0, 1.5)) is Zone.ROAD
    assert zones.zone_of((5.0, -1.5)) is Zone.ROAD
    assert zones.zone_of((0.0, 1.5 + 1e-9)) is Zone.NEAR
    assert zones.zone_of((0.0, -3.5)) is Zone.NEAR
    assert zones.zone_of((0.0, -3.5 - 1e-9)) is Zone.SAFE


def test_vectorised_zones_match_the_scalar_rule() -> None:
    zones = ZoneGeometry()
    y = np.array([-10.0, -3.5, -3.4, -1.5, 0.0, 1.5, 1.6, 3.5, 3.6])
    expected = [zones.zone_of((0.0, value)) for value in y]
    assert zones.zones_of(y).tolist() == [int(zone) for zone in expected]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"road_width": -1.0}, "road_width must be a finite number > 0 m, got -1.0"),
        ({"near_zone_depth": 0.0}, "near_zone_depth must be a finite number > 0 m"),
        ({"near_zone_depth": -2.0}, "overlap"),
        ({"road_width": float("nan")}, "road_width must be a finite number > 0 m, got nan"),
    ],
)
def test_bad_geometry_is_rejected(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ZoneGeometry(**kwargs)


def test_zones_follow_the_centreline() -> None:
    # a road along world y through x = 4: the zone depends on |x - 4| only
    zones = ZoneGeometry(centreline=StraightPath(origin=(4.0, 0.0), heading=0.5 * math.pi))
    positions = np.array([[4.0, -30.0], [5.5, 2.0], [2.4, 7.0], [7.6, 0.0], [8.0, 0.0]])
    assert zones.zones_at(positions).tolist() == [Zone.ROAD, Zone.ROAD, Zone.NEAR, Zone.SAFE,
                                                 Zone.SAFE]
    assert zones.zone_of((7.5, 1.0)) is Zone.NEAR


def test_zones_at_on_todays_centreline_equal_zones_of_y() -> None:
    zones = ZoneGeometry()
    positions = np.random.default_rng(1).uniform(-6.0, 6.0, (50, 2))
    np.testing.assert_array_equal(zones.zones_at(positions), zones.zones_of(positions[:, 1]))


def test_the_centreline_must_be_a_path() -> None:
    with pytest.raises(ValueError, match="ZoneGeometry.centreline must be a StraightPath, got 0"):
        ZoneGeometry(centreline=0)  # type: ignore[arg-type]


def test_the_zone_edges_follow_a_replaced_or_unpickled_map() -> None:
    base = ZoneGeometry()
    wider = dataclasses.replace(base, road_width=5.0)
    y = np.array([1.4, 1.6, 2.6, 4.4, 4.6])
    assert base.zones_of(y).tolist() == [Zone.ROAD, Zone.NEAR, Zone.NEAR, Zone.SAFE, Zone.SAFE]
    assert wider.zones_of(y).tolist() == [Zone.ROAD, Zone.ROAD, Zone.NEAR, Zone.NEAR, Zone.SAFE]
    assert pickle.loads(pickle.dumps(wider)).zones_of(y).tolist() == wider.zones_of(y).tolist()
    assert wider == dataclasses.replace(base, road_width=5.0) and hash(wider) != hash(base)
