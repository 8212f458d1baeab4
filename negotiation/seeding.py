"""Seeds: how episodes, agents and samplers derive theirs, in one place.

Evaluation, stress, sweeps, tuning, ``negotiation run``, the RL wrapper and the play app all
take their seeds from here, so a replay (``negotiation run --seed SEED``, a play attempt's
``inputs.toml``) plays exactly the episode it replays.

- **Runs.** Run ``i`` of base seed ``s`` plays the episode seeded with ``episode_seed(s, i)``,
  the first 32-bit word of ``numpy.random.SeedSequence(s, spawn_key=(i,))``. Spawned seeds
  are statistically independent, so two base seeds give unrelated episodes and the agent
  seeds ``seed + k`` of one run never replay another run's episode.
- **One episode.** Episode seed ``seed`` seeds the env's generator (``episode_generator``)
  and the agent in seat ``k`` of ``env.possible_agents`` with ``seed + k``
  (``agent_seeds``): the vehicle ``seed``, ``pedestrian_j`` ``seed + 1 + j`` with one vehicle.
  ``start_episode`` does both. ``None`` everywhere means fresh entropy.
- **Tuning.** Training episodes use base seed ``training_base_seed(s) = s + 1000``, held-out
  ones ``s``; a study's sampler is seeded with ``sampler_seed(seed, trials)``, the first
  32-bit word of ``SeedSequence([seed, trials])`` (``trials``: the study's trials so far, so
  a resumed study does not replay the samples it already drew).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from negotiation.agents.protocol import Agent
    from negotiation.env import Observation, SharedSpaceEnv

SEED_CONVENTION = (
    "run i of base seed s plays the episode seeded with the first 32-bit word of "
    "numpy.random.SeedSequence(s, spawn_key=(i,)); every controller plays the same seeds"
)
"""``episode_seed`` in words, for reports and ``summary.json``."""

TRAIN_SEED_OFFSET = 1000
"""Training episodes use base seed ``seed + TRAIN_SEED_OFFSET``; held-out ones ``seed``."""


def episode_seed(base_seed: int, run: int) -> int:
    """Seed of run ``run`` of base seed ``base_seed`` (the same for every controller)."""
    sequence = np.random.SeedSequence(base_seed, spawn_key=(run,))
    return int(sequence.generate_state(1, np.uint32)[0])


def offset_seed(seed: int | None, offset: int) -> int | None:
    """``seed + offset``, or ``None`` (fresh entropy) for an unseeded ``seed``."""
    return None if seed is None else seed + offset


def agent_seeds(seed: int | None, seats: Sequence[str]) -> dict[str, int | None]:
    """Each seat's agent seed in an episode seeded with ``seed``: seat ``k`` gets ``seed + k``.

    Args:
        seed: the episode seed (``None``: every agent draws fresh entropy).
        seats: the agent names in seat order, ``env.possible_agents``.
    """
    return {name: offset_seed(seed, k) for k, name in enumerate(seats)}


def episode_generator(seed: int | None) -> np.random.Generator:
    """The env's generator of an episode seeded with ``seed`` (``None``: fresh entropy)."""
    return np.random.default_rng(seed)


def start_episode(
    env: SharedSpaceEnv, agents: Mapping[str, Agent], seed: int | None
) -> dict[str, Observation]:
    """Reset ``env`` with ``seed``, then every seat's agent with its ``agent_seeds`` seed.

    Args:
        env: the env to reset.
        agents: one agent for every seat in ``env.possible_agents``.
        seed: the episode seed (``None``: fresh entropy for the env and every agent).

    Returns:
        The first observations, per agent.
    """
    observations, _ = env.reset(seed=seed)
    for name, seat_seed in agent_seeds(seed, env.possible_agents).items():
        agents[name].reset(seat_seed)
    return observations


def training_base_seed(seed: int) -> int:
    """Base seed of the tuning episodes for held-out base seed ``seed``."""
    return seed + TRAIN_SEED_OFFSET


def sampler_seed(seed: int, trials: int) -> int:
    """Seed of a study's sampler from ``seed`` after ``trials`` trials of the study."""
    return int(np.random.SeedSequence([seed, trials]).generate_state(1)[0])
