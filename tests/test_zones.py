import numpy as np
import pytest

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
