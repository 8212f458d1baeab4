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


def test_the_two_lane_crowd_is_the_crowd_in_front_of_two_vehicles() -> None:
    crowd, both = get_scenario("crowd"), get_scenario("crowd-two-way")
    two_way = get_scenario("two-way")
    assert both.n_pedestrians == 50 and both.n_vehicles == 2
    assert both.paths == two_way.paths and both.zones == two_way.zones
    assert get_setup("crowd-two-way").configs == get_setup("crowd").configs
    state = both.sample(np.random.default_rng(0))
    far = state.positions[:, 1] > 0.0
    assert far.tolist() == [k % 2 == 1 for k in range(50)]
    # every walker starts beyond the two-lane road's kerb, the flows queued as in crowd
    assert (np.abs(state.positions[:, 1]) > both.zones.road_half_width).all()
    assert both.initial.flow_depth_spacing == crowd.initial.flow_depth_spacing


def test_a_two_lane_crowd_episode_starts_and_steps() -> None:
    from negotiation.env import SharedSpaceEnv
    from negotiation.rollout import build_agents
    from negotiation.seeding import start_episode

    env = SharedSpaceEnv("crowd-two-way")
    agents = build_agents(env, "rule-based")
    observations = start_episode(env, agents, 0)
    for _ in range(5):
        observations, *_ = env.step(
            {name: agents[name].act(observations[name]) for name in env.agents})
    assert env.vehicle_agents == ["vehicle_0", "vehicle_1"] and env.world.step == 5
