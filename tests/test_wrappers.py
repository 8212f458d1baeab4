import pickle

import gymnasium
import numpy as np
import pytest
import supersuit as ss
from gymnasium.spaces import unflatten
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from negotiation.agents.protocol import Seat
from negotiation.agents.registry import pedestrian_factory
from negotiation.env import SharedSpaceEnv
from negotiation.experiments.stress import unshielded
from negotiation.scenarios import get_scenario
from negotiation.wrappers import (
    VEHICLE_ENV_ID,
    ClipActions,
    FlatBoxEnv,
    FlatViewParams,
    VehicleEnv,
    VehicleEnvParams,
)
from tests.conftest import cruise, walk


def test_flat_actions_decode_to_valid_dict_actions() -> None:
    env = FlatBoxEnv(SharedSpaceEnv(n_pedestrians=2), FlatViewParams(signals=True))
    env.reset(seed=0)
    vehicle_space = env.unwrapped.action_space("vehicle")
    pedestrian_space = env.unwrapped.action_space("pedestrian_0")
    for agent in env.possible_agents:
        space = env.action_space(agent)
        space.seed(1)
        for _ in range(50):
            action = env.decode(agent, space.sample())
            full = vehicle_space if agent == "vehicle" else pedestrian_space
            silent = {"plan": np.zeros((30, 2)), "plan_length": 0}
            assert full.contains(action | silent), action


def test_discrete_signals_take_the_highest_score() -> None:
    env = FlatBoxEnv(SharedSpaceEnv(), FlatViewParams(signals=True))
    # fields in the space's order: acceleration, belief (1 x 3), decision (3), ehmi (2),
    # emergency_brake (2)
    assert env.action_space("vehicle").shape == (11,)
    vector = np.array([0.5, -1.0, 0.0, 1.0, -0.2, 0.1, 0.3, 0.9, -1.0, 0.0, 0.0])
    action = env.decode("vehicle", vector)
    assert action["acceleration"] == pytest.approx([1.0])  # 0.5 of the 2 m/s^2 maximum
    assert action["belief"] == pytest.approx(np.array([[0.0, 0.5, 1.0]]))  # [0, 1] affinely
    assert action["decision"] == 2 and action["ehmi"] == 0 and action["emergency_brake"] == 0
    # gymnasium's own unflatten reads the one-hot slots as they are: no valid choice
    assert not env.unwrapped.action_space("vehicle")["decision"].contains(
        unflatten(gymnasium.spaces.Box(-1, 1, (3,)), vector[4:7])
    )


def test_continuous_fields_keep_zero_and_reach_their_bounds() -> None:
    env = FlatBoxEnv(SharedSpaceEnv())
    assert env.decode("vehicle", [-1.0])["acceleration"] == pytest.approx([-6.0])
    assert env.decode("vehicle", [0.0])["acceleration"] == pytest.approx([0.0])
    assert env.decode("vehicle", [1.0])["acceleration"] == pytest.approx([2.0])
    assert env.decode("pedestrian_0", [-1.0, 0.5])["velocity"] == pytest.approx([-2.5, 1.25])


def test_without_signals_only_the_operational_command_is_sent() -> None:
    env = FlatBoxEnv(SharedSpaceEnv())
    assert env.action_space("vehicle").shape == (1,)
    assert env.action_space("pedestrian_0").shape == (2,)
    assert set(env.decode("pedestrian_0", [0.0, 0.5])) == {"velocity"}


def test_out_of_box_actions_raise_or_clip() -> None:
    raising = FlatBoxEnv(SharedSpaceEnv())
    with pytest.raises(ValueError, match=r"flat action of vehicle must lie in \[-1, 1\], got 1.5"):
        raising.decode("vehicle", [1.5])
    with pytest.raises(ValueError, match=r"flat action of vehicle must have shape \(1,\)"):
        raising.decode("vehicle", [0.0, 0.0])
    clipping = FlatBoxEnv(SharedSpaceEnv(), FlatViewParams(out_of_box="clip"))
    assert clipping.decode("vehicle", [1.5])["acceleration"] == pytest.approx([2.0])
    with pytest.raises(ValueError, match="flat action of vehicle holds a non-finite value"):
        clipping.decode("vehicle", [float("nan")])


def test_flat_view_params_are_validated() -> None:
    with pytest.raises(ValueError,
                       match=r"out_of_box must be one of \['raise', 'clip'\], got 'wrap'"):
        FlatViewParams(out_of_box="wrap")
    with pytest.raises(ValueError, match="VehicleEnvParams.pedestrian must be a pedestrian"):
        VehicleEnvParams(pedestrian="")


def test_flat_observations_lie_in_their_spaces() -> None:
    env = FlatBoxEnv(SharedSpaceEnv(n_pedestrians=3))
    observations, _ = env.reset(seed=2)
    for _ in range(20):
        for agent, observation in observations.items():
            assert env.observation_space(agent).contains(observation), agent
        if not env.agents:
            break
        observations, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})


def test_flat_env_rejects_unknown_agents() -> None:
    env = FlatBoxEnv(SharedSpaceEnv())
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions name agents that are not live: \['bus'\]"):
        env.step({"vehicle": [0.0], "pedestrian_0": [0.0, 0.0], "bus": [0.0]})


# the observations hold positions, which the model leaves unbounded (Gaussian initial
# positions): gymnasium's advice to bound every Box does not apply
@pytest.mark.filterwarnings("ignore:.*Box observation space m..imum value is:UserWarning")
@pytest.mark.parametrize("pedestrian", ["social-force", "constant-speed"])
def test_vehicle_env_passes_gymnasium_check_env(
    pedestrian: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # check_env also renders in "human"
    env = gymnasium.make(
        VEHICLE_ENV_ID, render_mode="rgb_array",
        params=VehicleEnvParams(pedestrian=pedestrian),
    )
    check_env(env.unwrapped)
    env.close()


def test_vehicle_env_matches_the_shared_env_with_the_same_agents() -> None:
    env = VehicleEnv(params=VehicleEnvParams(pedestrian="social-force"))
    observation, _ = env.reset(seed=5)
    shared = SharedSpaceEnv()
    pedestrian = pedestrian_factory("social-force")(Seat("pedestrian_0", shared.scenario))
    observations, _ = shared.reset(seed=5)
    pedestrian.reset(6)
    done = False
    while not done:
        observation, reward, terminated, truncated, _ = env.step(np.array([0.1]))
        observations, rewards, *_ = shared.step(
            {"vehicle": {"acceleration": np.array([0.2])},
             "pedestrian_0": pedestrian.act(observations["pedestrian_0"])}
        )
        assert np.array_equal(env.shared.world.positions, shared.world.positions)
        assert reward == rewards["vehicle"]
        done = terminated or truncated
    assert env.shared.episode_metrics == shared.episode_metrics


def test_supersuit_vector_pipeline_runs_on_the_flat_env() -> None:
    env = FlatBoxEnv(SharedSpaceEnv(n_pedestrians=2, rewards="dense"))
    padded = ss.pad_action_space_v0(ss.pad_observations_v0(env))
    vector = ss.pettingzoo_env_to_vec_env_v1(padded)
    vector = ss.concat_vec_envs_v1(vector, 2, num_cpus=0, base_class="gymnasium")
    assert vector.num_envs == 6  # 2 copies of 3 agents
    observations, _ = vector.reset(seed=0)
    assert observations.shape == (6, env.observation_space("vehicle").shape[0])
    vector.action_space.seed(0)
    episodes = 0
    total = np.zeros(6)
    for _ in range(150):
        actions = np.array([vector.action_space.sample() for _ in range(6)])
        observations, rewards, terminations, truncations, _ = vector.step(actions)
        assert np.isfinite(observations).all()
        total += rewards
        episodes += int(np.sum(terminations | truncations))
    assert episodes >= 3  # the vector env resets finished episodes by itself
    assert np.all(total != 0.0)  # dense rewards reach every agent
    vector.close()


# -- a real client: a small policy gradient that learns to drive --------------------------


class LinearGaussianPolicy:
    """Acceleration ~ N(theta . features, sigma^2), in the flat view's [-1, 1] units."""

    def __init__(self, env: VehicleEnv, sigma: float = 0.3) -> None:
        slices = env.flat.observation_slices("vehicle")
        self.vehicle = slices["vehicle"]
        self.pedestrian = slice(slices["pedestrians"].start, slices["pedestrians"].start + 4)
        self.sigma = sigma
        self.theta = np.zeros(5)

    def features(self, flat: np.ndarray) -> np.ndarray:
        x, speed, _ = flat[self.vehicle]
        px, py, _, vy = flat[self.pedestrian]
        approaching = float(-py * vy > 0.0 and abs(py) < 3.0)
        return np.array([1.0, speed / 10.0, np.tanh((px - x) / 10.0), approaching,
                         approaching * np.tanh((px - x) / 5.0)])


def play(env: VehicleEnv, policy: LinearGaussianPolicy, seed: int,
         rng: np.random.Generator | None) -> tuple[float, np.ndarray]:
    """Return of one episode and the gradient of its log-likelihood (rng None: the mean)."""
    observation, _ = env.reset(seed=seed)
    score = np.zeros_like(policy.theta)
    total = 0.0
    done = False
    while not done:
        features = policy.features(observation)
        mean = features @ policy.theta
        action = mean if rng is None else mean + policy.sigma * rng.standard_normal()
        observation, reward, terminated, truncated, _ = env.step(np.array([action]))
        score += (action - mean) / policy.sigma**2 * features
        total += reward
        done = terminated or truncated
    return total, score


def test_policy_gradient_improves_the_vehicles_return() -> None:
    # constant-speed walkers cross without looking: a cruising vehicle hits most of them (with
    # the env's safety shield off, which would otherwise brake for them)
    env = VehicleEnv(unshielded(get_scenario("crossing")),
                     params=VehicleEnvParams(pedestrian="constant-speed",
                                             flat=FlatViewParams(out_of_box="clip")))
    policy = LinearGaussianPolicy(env)
    held_out = range(10_000, 10_032)  # evaluation episodes, never trained on

    def mean_return() -> float:
        return float(np.mean([play(env, policy, seed, None)[0] for seed in held_out]))

    before = mean_return()
    rng = np.random.default_rng(0)
    seed = 0
    for _ in range(40):  # REINFORCE, 16 episodes a batch, mean baseline, normalised step
        batch = [play(env, policy, seed + i, rng) for i in range(16)]
        seed += 16
        advantages = np.array([total for total, _ in batch])
        advantages -= advantages.mean()
        scores = np.array([score for _, score in batch])
        gradient = advantages @ scores / len(batch)
        policy.theta += 0.2 * gradient / (np.linalg.norm(gradient) + 1e-12)
    after = mean_return()
    assert before < -90.0  # the untrained (cruising) policy collides in almost every episode
    assert after > before + 30.0, (before, after)


@pytest.mark.parametrize("n_pedestrians", [1, 4])
def test_flat_observations_equal_gymnasiums_flatten(n_pedestrians: int) -> None:
    shared = SharedSpaceEnv(n_pedestrians=n_pedestrians)
    env = FlatBoxEnv(shared)
    observations, _ = shared.reset(seed=3)
    for _ in range(10):
        for agent, observation in observations.items():
            expected = np.asarray(
                gymnasium.spaces.flatten(shared.observation_space(agent), observation))
            flat = env.flatten(agent, observation)
            assert np.array_equal(flat, expected), agent
            where = env.observation_slices(agent)
            assert np.array_equal(flat[where["time"]], observation["time"])
        observations, *_ = shared.step(
            {a: shared.action_space(a).sample() for a in shared.agents})
    for agent in shared.possible_agents:  # sampled observations cover every one-hot slot
        space = shared.observation_space(agent)
        space.seed(0)
        for _ in range(20):
            sample = space.sample()
            expected = np.asarray(gymnasium.spaces.flatten(space, sample))
            assert np.array_equal(env.flatten(agent, sample), expected), agent


def test_vehicle_env_pickles_mid_episode() -> None:
    env = VehicleEnv()
    env.reset(seed=1)
    for _ in range(5):
        env.step(np.array([0.2]))
    copy = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        first = env.step(np.array([-0.3]))
        second = copy.step(np.array([-0.3]))
        assert np.array_equal(first[0], second[0]) and first[1:4] == second[1:4]


def test_clip_actions_clips_dict_actions_into_their_bounds() -> None:
    env = ClipActions(SharedSpaceEnv("crossing-deterministic"))
    env.reset(seed=0)
    env.step({"vehicle": cruise(50.0), "pedestrian_0": walk(vy=9.0, intention=1.7)})
    world = env.unwrapped.world
    assert world.vehicle.acceleration == pytest.approx(2.0)  # the 2 m/s^2 maximum
    assert world.velocities[0].tolist() == pytest.approx([0.0, 2.5])
    with pytest.raises(ValueError, match="vehicle.acceleration must lie in .*got nan"):
        env.step({"vehicle": cruise(float("nan")), "pedestrian_0": walk()})
    with pytest.raises(ValueError, match=r"unknown fields \['horn'\]"):
        env.step({"vehicle": {"acceleration": [0.0], "horn": 1}, "pedestrian_0": walk()})


def test_clip_actions_passes_the_parallel_api_test() -> None:
    parallel_api_test(ClipActions(SharedSpaceEnv(n_pedestrians=2)), num_cycles=100)
