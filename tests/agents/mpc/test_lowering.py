"""Intention lowering gated by motion and belief; the vehicle's belief as a read-only property."""

from __future__ import annotations

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.belief import HYPOTHESES, NON_REACTIVE, WAITING
from negotiation.agents.mpc.config import MpcConfig, build_mpc
from negotiation.agents.mpc.controller import MpcControllerParams, MpcVehicle
from negotiation.agents.simple import ConstantSpeedPedestrian
from negotiation.env import SharedSpaceEnv
from negotiation.rollout import run_episode
from negotiation.scenarios import get_scenario
from negotiation.scenarios.setup import get_setup
from negotiation.zones import Zone

NEAR = np.array([int(Zone.NEAR)])


def vehicle(kind: str = "explicit") -> MpcVehicle:
    return MpcVehicle(get_scenario("paper-sfm"), kind)


def belief(p_wait: float) -> np.ndarray:
    return np.array([[0.5 * (1.0 - p_wait), 0.5 * (1.0 - p_wait), p_wait]])


def test_a_waiting_pedestrian_with_low_intention_is_lowered() -> None:
    v = vehicle()
    standing = np.array([[0.0, -2.0, 0.0, 0.0]])
    scale, d_min = v.lowered(NEAR, np.array([0.1]), standing, belief(0.9))
    assert scale[0] == pytest.approx(0.1)
    assert d_min[0] == pytest.approx(v.controller.lowered_distance_floor)


@pytest.mark.parametrize("intention", [0.0, 0.2])
def test_a_walker_heading_for_the_road_is_never_lowered(intention: float) -> None:
    v = vehicle()
    # 1.4 m/s at 0.3 m from the road edge: it cannot stop before the road at 1 m/s^2
    walker = np.array([[0.0, -1.8, 0.0, 1.4]])
    for p_wait in (0.0, 0.9, 1.0):
        scale, d_min = v.lowered(NEAR, np.array([intention]), walker, belief(p_wait))
        assert scale[0] == 1.0 and d_min[0] == v.params.d_min


def test_the_belief_gates_the_lowering() -> None:
    v = vehicle()
    standing = np.array([[0.0, -2.0, 0.0, 0.0]])
    scale, d_min = v.lowered(NEAR, np.array([0.1]), standing, belief(0.2))
    assert scale[0] == 1.0 and d_min[0] == v.params.d_min
    # a high signalled intention is capped by the belief that the pedestrian keeps waiting
    scale, _ = v.lowered(NEAR, np.array([0.9]), standing, belief(0.8))
    assert scale[0] == pytest.approx(0.2)


def test_hysteresis_keeps_a_lowered_pedestrian_lowered() -> None:
    v = vehicle()
    standing = np.array([[0.0, -2.0, 0.0, 0.0]])
    v.lowered(NEAR, np.array([0.1]), standing, belief(0.9))
    scale, _ = v.lowered(NEAR, np.array([0.1]), standing, belief(0.4))  # above the release
    assert scale[0] < 1.0
    scale, _ = v.lowered(NEAR, np.array([0.1]), standing, belief(0.2))  # below it
    assert scale[0] == 1.0


def test_the_vehicle_exposes_its_belief_read_only() -> None:
    setup = get_setup("paper-mixed")
    scenario = setup.scenario
    v = build_mpc(scenario, "explicit", setup.config_as("explicit-mpc", MpcConfig))
    env = SharedSpaceEnv(scenario)
    names, probs = v.belief
    assert names == HYPOTHESES and probs.shape == (1, 3)
    obs, _ = env.reset(seed=3)
    v.reset(3)
    walker = ConstantSpeedPedestrian(scenario)
    for _ in range(10):
        action = v.act(obs[VEHICLE])
        obs, *_ = env.step({VEHICLE: action, "pedestrian_0": walker.act(obs["pedestrian_0"])})
    names, probs = v.belief
    assert probs[0, NON_REACTIVE] > 0.8 and probs[0, WAITING] < 0.1
    assert probs.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError):
        probs[0, 0] = 0.0


@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_low_intention_walkers_are_not_hit_with_noise_on(kind: str) -> None:
    setup = get_setup("paper-mixed-noisy")
    scenario = setup.scenario
    v = build_mpc(scenario, kind, setup.config_as(f"{kind}-mpc", MpcConfig))
    env = SharedSpaceEnv(scenario)
    walker = ConstantSpeedPedestrian(scenario)
    results = [run_episode(env, {VEHICLE: v, "pedestrian_0": walker}, seed) for seed in range(8)]
    assert not any(r.collided for r in results)


def test_bad_controller_params_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"MpcControllerParams.waiting_release must lie in"):
        MpcControllerParams(waiting_belief=0.3, waiting_release=0.4)
    with pytest.raises(ValueError, match="pedestrian_stop_deceleration must be a finite"):
        MpcControllerParams(pedestrian_stop_deceleration=0.0)
