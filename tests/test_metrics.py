from types import SimpleNamespace

import numpy as np
import pytest

from negotiation.metrics import FleetTracker, ScoreParams, score, time_to_collision

HALF_LENGTH, HALF_WIDTH, RADIUS = 2.0, 1.0, 0.5


def ttc(vehicle_x: float, speed: float, positions: list, velocities: list,
        params: ScoreParams | None = None) -> np.ndarray:
    offsets = np.array(positions, dtype=float) - (vehicle_x, 0.0)
    reach = np.array((HALF_LENGTH + RADIUS, HALF_WIDTH + RADIUS))
    return time_to_collision(offsets, np.array(velocities, dtype=float), speed, reach,
                             params or ScoreParams())


def test_ttc_is_when_the_occupancy_intervals_start_to_overlap() -> None:
    # vehicle front at -10 + 2 = -8, reaches the body (x in [-0.5, 0.5]) after 7.5 m: 1.25 s
    # at 6 m/s and leaves it after (0.5 + 12) / 6 = 2.08 s. The pedestrian enters the band
    # |y| <= 1.5 after 1.5 m / 1.0 m/s = 1.5 s: the overlap starts at 1.5 s.
    assert ttc(-10.0, 6.0, [[0.0, -3.0]], [[0.0, 1.0]]) == pytest.approx([1.5])
    # a slower pedestrian (0.5 m/s) enters after 3 s, when the vehicle is gone: no collision
    assert ttc(-10.0, 6.0, [[0.0, -3.0]], [[0.0, 0.5]]) == pytest.approx([10.0])


def test_ttc_is_capped_with_the_vehicle_at_rest() -> None:
    result = ttc(-12.0, 0.0, [[0.0, -2.0]], [[0.0, 1.4]])
    assert np.isfinite(result).all()
    assert result == pytest.approx([ScoreParams().ttc_cap])


def test_ttc_of_a_standing_pedestrian_on_the_road_is_the_vehicle_arrival() -> None:
    assert ttc(-10.0, 5.0, [[0.0, 0.0]], [[0.0, 0.0]]) == pytest.approx([7.5 / 5.0])


def test_conflicts_behind_the_vehicle_do_not_count() -> None:
    assert ttc(10.0, 5.0, [[0.0, 0.0]], [[0.0, 1.0]]) == pytest.approx([10.0])


def test_ttc_is_zero_while_overlapping() -> None:
    assert ttc(0.0, 5.0, [[1.0, 0.5]], [[0.0, 1.0]]) == pytest.approx([0.0])


def test_score_penalises_collisions() -> None:
    params = ScoreParams(collision_penalty=100.0)
    assert score(3.0, 4.0, 2.0, False, params) == pytest.approx(-3.0)
    assert score(3.0, 4.0, 2.0, True, params) == pytest.approx(-103.0)


def test_bad_score_params_are_rejected() -> None:
    with pytest.raises(ValueError, match="ScoreParams.ttc_cap must be a finite number > 0"):
        ScoreParams(ttc_cap=0.0)


def verdicts(soonest: float, closest: float, collided: bool, passed: bool) -> SimpleNamespace:
    return SimpleNamespace(soonest=soonest, closest=closest, collided=collided, passed=passed)


def test_the_fleet_tracker_ends_a_vehicles_part_when_it_has_passed() -> None:
    tracker = FleetTracker(("vehicle_0", "vehicle_1"), ScoreParams())
    tracker.update(0.1, [1.0, -2.0],
                   [verdicts(5.0, 2.0, False, False), verdicts(3.0, 1.0, False, True)])
    assert not tracker.all_passed
    # vehicle 1 has passed: its later steps do not count, a collision still does
    tracker.update(0.2, [-4.0, 2.0],
                   [verdicts(4.0, 1.5, False, True), verdicts(0.5, 0.1, True, False)])
    assert tracker.all_passed
    metrics, each = tracker.result(0.2, truncated=False)
    assert each["vehicle_1"].total_time == 0.1 and each["vehicle_1"].ttc_min == 3.0
    assert each["vehicle_1"].max_abs_acceleration == 2.0 and each["vehicle_1"].collided
    assert each["vehicle_0"].total_time == 0.2 and each["vehicle_0"].max_abs_acceleration == 4.0
    assert metrics.total_time == 0.2 and metrics.ttc_min == 3.0 and metrics.collided
    assert metrics.max_abs_acceleration == 4.0 and metrics.min_clearance == 1.0
    assert metrics.passed
    assert metrics.j_overall == pytest.approx(3.0 - 0.2 - 4.0 - 100.0)


def test_one_vehicles_fleet_tracker_gives_its_own_metrics() -> None:
    tracker = FleetTracker(("vehicle",), ScoreParams())
    tracker.update(0.1, [1.0], [verdicts(5.0, 2.0, False, True)])
    metrics, each = tracker.result(0.1, truncated=False)
    assert each == {"vehicle": metrics}
