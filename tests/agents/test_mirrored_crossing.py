"""Every vehicle controller behaves the same for a pedestrian crossing from +y to -y.

The mirrored scene starts each pedestrian at ``+y`` walking towards ``-y``
(``opposite_side_share = 1``); with the same seed its initial state is today's
scene reflected in the vehicle's path, so every vehicle command must be the same.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.protocol import Action, Agent
from negotiation.env import SharedSpaceEnv
from negotiation.rollout import build_agents, run_episode
from negotiation.scenarios import get_scenario


class Recorded:
    """A vehicle controller whose commanded accelerations are kept."""

    def __init__(self, inner: Agent) -> None:
        self.inner = inner
        self.accelerations: list[float] = []

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)
        self.accelerations = []

    def act(self, observation: Mapping[str, Any]) -> Action:
        action = self.inner.act(observation)
        self.accelerations.append(float(np.asarray(action["acceleration"]).reshape(-1)[0]))
        return action


def accelerations(controller: str, pedestrian: str, mirrored: bool, seed: int) -> list[float]:
    scenario = get_scenario("crossing")
    if mirrored:
        scenario = dataclasses.replace(
            scenario, initial=dataclasses.replace(scenario.initial, opposite_side_share=1.0)
        )
    env = SharedSpaceEnv(scenario)
    agents = build_agents(env, controller, pedestrian)
    vehicle = Recorded(agents[VEHICLE])
    agents[VEHICLE] = vehicle
    run_episode(env, agents, seed=seed)
    return vehicle.accelerations


@pytest.mark.parametrize("controller", ["cruise", "rule-based", "explicit-mpc", "implicit-mpc"])
@pytest.mark.parametrize("pedestrian", ["constant-speed", "social-force"])
def test_a_mirrored_crossing_gets_the_same_accelerations(controller: str, pedestrian: str) -> None:
    for seed in (0, 3):
        today = accelerations(controller, pedestrian, mirrored=False, seed=seed)
        mirror = accelerations(controller, pedestrian, mirrored=True, seed=seed)
        assert len(today) == len(mirror) > 10
        np.testing.assert_allclose(mirror, today, rtol=0.0, atol=1e-9)
