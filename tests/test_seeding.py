"""Seeds of runs, agents and samplers: fixed values, and every user derives them the same way."""

from collections.abc import Mapping
from typing import Any

import numpy as np

from negotiation.actions import VEHICLE
from negotiation.agents.protocol import Action
from negotiation.env import SharedSpaceEnv
from negotiation.seeding import (
    TRAIN_SEED_OFFSET,
    agent_seeds,
    episode_generator,
    episode_seed,
    offset_seed,
    sampler_seed,
    start_episode,
    training_base_seed,
)
from negotiation.wrappers import VehicleEnv


class SeedLog:
    """An agent that only remembers the seeds it was reset with."""

    def __init__(self) -> None:
        self.seeds: list[int | None] = []

    def reset(self, seed: int | None = None) -> None:
        self.seeds.append(seed)

    def act(self, observation: Mapping[str, Any]) -> Action:
        raise AssertionError("not played")


def test_episode_seeds_are_the_published_values() -> None:
    # the first rows of results/paper-sfm/runs.csv (base seed 0) and of the training seeds
    assert [episode_seed(0, i) for i in range(3)] == [3757552657, 673228719, 3241444873]
    assert episode_seed(1000, 0) == 1484808508
    assert episode_seed(0, 5) == int(
        np.random.SeedSequence(0, spawn_key=(5,)).generate_state(1, np.uint32)[0])


def test_agent_seeds_follow_the_seats() -> None:
    seats = ("vehicle", "pedestrian_0", "pedestrian_1")
    assert agent_seeds(40, seats) == {"vehicle": 40, "pedestrian_0": 41, "pedestrian_1": 42}
    assert agent_seeds(None, seats) == dict.fromkeys(seats)
    assert offset_seed(None, 7919) is None and offset_seed(1, 7919) == 7920


def test_episode_generator_is_numpys_default_generator() -> None:
    draws = episode_generator(12).random(3)
    assert draws.tolist() == np.random.default_rng(12).random(3).tolist()


def test_start_episode_resets_the_env_and_every_seat() -> None:
    env = SharedSpaceEnv("crossing", n_pedestrians=2)
    agents = {name: SeedLog() for name in env.possible_agents}
    observations = start_episode(env, agents, 9)
    assert set(observations) == set(env.possible_agents)
    assert [agents[name].seeds for name in env.possible_agents] == [[9], [10], [11]]
    again = SharedSpaceEnv("crossing", n_pedestrians=2)
    first, _ = again.reset(seed=9)
    assert first["pedestrian_1"]["pedestrians"].tolist() == (
        observations["pedestrian_1"]["pedestrians"].tolist())
    start_episode(env, agents, None)
    assert agents[VEHICLE].seeds[-1] is None


def test_the_vehicle_env_seeds_its_pedestrians_as_run_episode() -> None:
    env = SharedSpaceEnv("crossing", n_pedestrians=2)
    played = {name: SeedLog() for name in env.possible_agents}
    start_episode(env, played, 5)
    single = VehicleEnv("crossing", n_pedestrians=2)
    logs = {name: SeedLog() for name in single.pedestrians}
    single.pedestrians = dict(logs)
    single.reset(seed=5)
    assert {name: log.seeds for name, log in logs.items()} == {
        name: played[name].seeds for name in env.pedestrian_agents} == {
        "pedestrian_0": [6], "pedestrian_1": [7]}


def test_tuning_seeds() -> None:
    assert training_base_seed(3) == 3 + TRAIN_SEED_OFFSET == 1003
    assert sampler_seed(0, 0) == 2968811710
    assert sampler_seed(7, 3) == int(np.random.SeedSequence([7, 3]).generate_state(1)[0])
