import numpy as np
import pytest

from negotiation.metrics import ScoreParams, score, time_to_collision


def test_ttc_is_the_arrival_time_gap() -> None:
    params = ScoreParams()
    # vehicle 12 m away at 6 m/s: 2 s; pedestrian 2.8 m away at 1.4 m/s: 2 s
    ttc = time_to_collision(-12.0, 6.0, np.array([[0.0, -2.8], [0.0, -5.6]]), params)
    assert ttc == pytest.approx([0.0, 2.0])


def test_ttc_is_finite_and_capped_with_the_vehicle_at_rest() -> None:
    params = ScoreParams(ttc_cap=10.0)
    ttc = time_to_collision(-12.0, 0.0, np.array([[0.0, -2.0]]), params)
    assert np.isfinite(ttc).all()
    assert ttc == pytest.approx([10.0])


def test_score_penalises_collisions() -> None:
    params = ScoreParams(collision_penalty=100.0)
    assert score(3.0, 4.0, 2.0, False, params) == pytest.approx(-3.0)
    assert score(3.0, 4.0, 2.0, True, params) == pytest.approx(-103.0)


def test_bad_score_params_are_rejected() -> None:
    with pytest.raises(ValueError, match="ScoreParams.ttc_cap must be a finite number > 0"):
        ScoreParams(ttc_cap=0.0)
