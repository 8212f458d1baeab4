"""The one timing wrapper of agents: every ``act`` timed, observations kept if asked.

``run_episode`` plays every seat through a ``TimedAgent`` (its own, or the one it is
given), so the act times in the episode metrics, in an evaluation's per-step compute times
and in the benchmarks are the same measurement: the wall time of the wrapped agent's
``act`` by ``time.perf_counter``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from negotiation.agents.protocol import Action, Agent, Diagnostics


class TimedAgent:
    """Wraps an agent: times each ``act`` and, if ``keep_observations``, keeps what it saw.

    Attributes:
        agent: the wrapped agent.
        act_times: wall time [s] of each ``act`` since the last ``reset``.
        keep_observations: keep a copy of every observation in ``observations``.
        observations: the observations ``act`` was given since the last ``reset`` (copies).

    """

    def __init__(self, agent: Agent, *, keep_observations: bool = False) -> None:
        if isinstance(agent, TimedAgent):
            raise ValueError("the agent is already a TimedAgent; wrap the agent itself once")
        self.agent = agent
        self.keep_observations = keep_observations
        self.act_times: list[float] = []
        self.observations: list[dict[str, np.ndarray]] = []

    def reset(self, seed: int | None = None) -> None:
        """Reset the wrapped agent and forget the last run's timings and observations."""
        self.agent.reset(seed)
        self.act_times = []
        self.observations = []

    def act(self, observation: Mapping[str, Any]) -> Action:
        """The wrapped agent's action; its wall time goes into ``act_times``."""
        start = time.perf_counter()
        action = self.agent.act(observation)
        self.act_times.append(time.perf_counter() - start)
        if self.keep_observations:
            self.observations.append(
                {key: np.array(value, copy=True) for key, value in observation.items()}
            )
        return action


def timed(agent: Agent) -> TimedAgent:
    """``agent`` itself if it is a ``TimedAgent``, else a ``TimedAgent`` around it."""
    return agent if isinstance(agent, TimedAgent) else TimedAgent(agent)


def unwrapped(agent: Agent) -> Agent:
    """The agent inside a ``TimedAgent`` (any other agent as given)."""
    return agent.agent if isinstance(agent, TimedAgent) else agent


def fallback_count(agent: Agent) -> int:
    """The fallback steps a controller declares (``Diagnostics``); 0 for any other agent."""
    inner = unwrapped(agent)
    return int(inner.fallbacks) if isinstance(inner, Diagnostics) else 0
