import dataclasses

import numpy as np
import pytest

from negotiation.env import SharedSpaceEnv
from negotiation.experiments.stress import unshielded
from negotiation.rewards import (
    DensePedestrianReward,
    DenseVehicleReward,
    RewardSpec,
    reward_spec,
)
from negotiation.scenarios import get_scenario
from tests.conftest import cruise, walk


def episode_rewards(env: SharedSpaceEnv, vehicle: dict, pedestrian: dict) -> list[dict]:
    env.reset(seed=0)
    trace = []
    while env.agents:
        _, rewards, *_ = env.step({"vehicle": vehicle, "pedestrian_0": pedestrian})
        trace.append(rewards)
    return trace


def test_paper_reward_is_terminal_j_for_the_vehicle_and_zero_for_pedestrians() -> None:
    env = SharedSpaceEnv("crossing-deterministic")
    trace = episode_rewards(env, cruise(0.0), walk(vy=0.0))
    assert all(r == {"vehicle": 0.0, "pedestrian_0": 0.0} for r in trace[:-1])
    assert env.episode_metrics is not None
    assert trace[-1] == {"vehicle": env.episode_metrics.j_overall, "pedestrian_0": 0.0}


def test_truncated_episode_gets_j_at_the_time_limit() -> None:
    scenario = dataclasses.replace(get_scenario("crossing-deterministic"), time_limit=1.0)
    env = SharedSpaceEnv(scenario)
    trace = episode_rewards(env, cruise(-6.0), walk())
    metrics = env.episode_metrics
    assert metrics is not None and metrics.truncated
    # J = TTC_min - t_tot - |a_max|: the vehicle stopped (TTC capped at 10 s), t_tot = 1 s
    assert trace[-1]["vehicle"] == pytest.approx(10.0 - 1.0 - metrics.max_abs_acceleration)


def test_dense_vehicle_reward_adds_up_progress_comfort_and_proximity() -> None:
    params = DenseVehicleReward(progress=1.0, comfort=0.5, proximity=0.0, collision=0.0)
    env = SharedSpaceEnv("crossing-deterministic", rewards=RewardSpec(vehicle=params))
    env.reset(seed=0)
    before = env.world.vehicle
    _, rewards, *_ = env.step({"vehicle": cruise(1.0), "pedestrian_0": walk()})
    after = env.world.vehicle
    assert rewards["vehicle"] == pytest.approx((after.x - before.x) - 0.5 * 1.0**2 * 0.1)
    assert rewards["pedestrian_0"] == 0.0  # NoPedestrianReward stays the default


def test_dense_rewards_punish_a_collision() -> None:
    # without the env's safety shield, which would brake for the walker
    env = SharedSpaceEnv(unshielded(get_scenario("crossing-deterministic")), rewards="dense")
    trace = episode_rewards(env, cruise(0.0), walk(vy=1.4))
    assert env.episode_metrics is not None and env.episode_metrics.collided
    assert trace[-1]["vehicle"] < -99.0  # collision 100, less a little progress
    assert trace[-1]["pedestrian_0"] < -99.0
    assert all(r["vehicle"] > -1.0 for r in trace[:-1])


def test_pedestrian_reward_pays_progress_and_charges_waiting() -> None:
    params = DensePedestrianReward(progress=1.0, waiting=2.0, collision=0.0)
    env = SharedSpaceEnv("crossing-deterministic", rewards=RewardSpec(pedestrian=params))
    env.reset(seed=0)
    _, walking, *_ = env.step({"vehicle": cruise(-6.0), "pedestrian_0": walk(vy=1.0)})
    # 1 m/s towards the goal straight across the road for 0.1 s
    assert walking["pedestrian_0"] == pytest.approx(0.1)
    _, waiting, *_ = env.step({"vehicle": cruise(-6.0), "pedestrian_0": walk(vy=0.0)})
    assert waiting["pedestrian_0"] == pytest.approx(-2.0 * 0.1)
    # dense vehicle reward not chosen: the vehicle keeps the paper's terminal J (0 so far)
    assert waiting["vehicle"] == 0.0


def test_named_specifications() -> None:
    assert reward_spec("paper") == RewardSpec()
    assert not reward_spec("paper").dense and reward_spec("dense").dense
    with pytest.raises(ValueError, match="unknown reward specification 'sparse'; known: paper, "
                       "dense"):
        SharedSpaceEnv(rewards="sparse")


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: DenseVehicleReward(progress=-1.0),
         r"DenseVehicleReward.progress must be a finite number >= 0 \[1/m\], got -1.0"),
        (lambda: DenseVehicleReward(proximity_distance=0.0),
         r"DenseVehicleReward.proximity_distance must be a finite number > 0 \[m\]"),
        (lambda: DensePedestrianReward(waiting=float("nan")),
         r"DensePedestrianReward.waiting must be a finite number >= 0 \[1/s\], got nan"),
        (lambda: RewardSpec(vehicle=DensePedestrianReward()),  # type: ignore[arg-type]
         "RewardSpec.vehicle must be a TerminalScore or a DenseVehicleReward"),
    ],
)
def test_bad_reward_parameters_are_rejected(build: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        build()  # type: ignore[operator]


def test_dense_rewards_are_reproducible() -> None:
    def run() -> list[dict]:
        env = SharedSpaceEnv(n_pedestrians=3, rewards="dense")
        env.reset(seed=9)
        trace = []
        for _ in range(30):
            if not env.agents:
                break
            _, rewards, *_ = env.step(
                {a: cruise(0.5) if a == "vehicle" else walk(vy=0.8) for a in env.agents})
            trace.append(rewards)
        return trace

    first, second = run(), run()
    assert first == second and any(np.abs(list(r.values())).sum() > 0 for r in first)
