import dataclasses

import numpy as np
import pytest

from negotiation.scenarios import InitialStateDistribution, get_scenario
from negotiation.scenarios.setup import get_setup


def test_the_crowd_is_two_opposing_flows_of_25_queueing_pedestrians() -> None:
    scenario = get_scenario("crowd")
    assert scenario.n_pedestrians == 50 and get_setup("crowd").pedestrian_model == "social-force"
    state = scenario.sample(np.random.default_rng(0))
    far = state.positions[:, 1] > 0.0
    assert far.tolist() == [k % 2 == 1 for k in range(50)]
    assert np.all(np.sign(state.goals[:, 1]) == np.where(far, -1.0, 1.0))
    assert np.all(np.sign(state.velocities[:, 1]) == np.where(far, -1.0, 1.0))
    for side in (far, ~far):
        depth = np.abs(state.positions[side, 1])
        assert depth.max() - depth.min() > 24 * 2.5 - 3.0  # queued 2.5 m apart
    assert state.crossing_intent.all()


def test_defaults_keep_every_pedestrian_on_the_near_side() -> None:
    scenario = dataclasses.replace(get_scenario("crossing"), n_pedestrians=4)
    state = scenario.sample(np.random.default_rng(1))
    assert (state.positions[:, 1] < 0.0).all() and (state.goals[:, 1] > 0.0).all()


@pytest.mark.parametrize(("field", "value", "message"), [
    ("opposite_side_share", 1.5, "opposite_side_share"),
    ("flow_depth_spacing", -1.0, "flow_depth_spacing"),
])
def test_bad_flow_fields_are_rejected(field: str, value: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        InitialStateDistribution(**{field: value})
