"""Pedestrian agents driven by the social force model, and the mixed model.

The SFM is stepped once per env step over all pedestrians for every SFM seat
of the env (``sfm_crowd``; the other pedestrians act through their positions
and velocities), and each seat keeps its own row; its crossing state
(approach, wait, cross, finish) persists between steps. Intention and
crossing intent come from the pedestrian's persona (drawn by the scenario from
the env's generator); the accepted time gap is drawn in ``reset(seed)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from negotiation.agents.protocol import Action, pedestrian_action
from negotiation.agents.sfm_crowd import Crowd, SeatInputs, crowd_for, yields_seen
from negotiation.agents.simple import ConstantSpeedPedestrian
from negotiation.agents.social_force import (
    CrossingState,
    SocialForceParams,
    initial_state,
    sample_pedestrians,
)
from negotiation.levels.signals import PedestrianDecision
from negotiation.scenarios.base import Scenario
from negotiation.spaces import Persona


def synced_params(params: SocialForceParams, scenario: Scenario) -> SocialForceParams:
    """The SFM parameters with the scenario's geometry, body and speed cap."""
    return dataclasses.replace(
        params,
        road_width=scenario.zones.road_width,
        near_zone_depth=scenario.zones.near_zone_depth,
        radius=scenario.pedestrian.radius,
        max_speed=min(params.max_speed, scenario.pedestrian.max_speed),
    )


def seat_index(agent_name: str) -> int:
    """Index ``k`` of the seat ``pedestrian_k``."""
    prefix, _, number = agent_name.rpartition("_")
    if prefix != "pedestrian" or not number.isdigit():
        raise ValueError(f"a pedestrian agent sits in a seat 'pedestrian_<k>', got {agent_name!r}")
    return int(number)


DECISION_OF_STATE = {
    CrossingState.WAIT: PedestrianDecision.WAIT,
    CrossingState.CROSS: PedestrianDecision.CROSS,
    CrossingState.FINISH: PedestrianDecision.CROSS,
}


class SocialForcePedestrian:
    """One pedestrian of the multi-state social force model."""

    def __init__(
        self, agent_name: str, scenario: Scenario, params: SocialForceParams | None = None
    ) -> None:
        self.index = seat_index(agent_name)
        self.scenario = scenario
        self.params = synced_params(params or SocialForceParams(), scenario)
        self._rng = np.random.default_rng()
        self._crossing_state: int | None = None
        self._gap_threshold = 0.0
        self._crowd: Crowd | None = None

    def reset(self, seed: int | None = None) -> None:
        """Forget the crossing state; draw a new accepted gap from ``seed``."""
        self._rng = np.random.default_rng(seed)
        _, gaps = sample_pedestrians(self._rng, 1, self.params)
        self._gap_threshold = float(gaps[0])
        self._crossing_state = None
        self._crowd = None  # joined again at the first act: the env may be another one

    @property
    def crossing_state(self) -> CrossingState | None:
        """The current crossing state (``None`` before the first step)."""
        return None if self._crossing_state is None else CrossingState(self._crossing_state)

    def _inputs(self, observation: Mapping[str, Any], persona: Persona) -> SeatInputs:
        """This seat's row of the crowd step: persona, gap, crossing state, YIELD."""
        goal_x, goal_y = persona.goal
        if self._crossing_state is None:
            k = self.index
            own = observation["pedestrians"][k : k + 1]
            inferred = initial_state(
                own[:, 0:2], [persona.goal], [persona.crossing_intent],
                [max(persona.desired_speed, self.params.desired_speed_min)],
                [self._gap_threshold], self.params, velocities=own[:, 2:4],
            )
            self._crossing_state = int(inferred.crossing_states[0])
        yielding = (
            yields_seen(observation, self.scenario)
            if self.params.reacts_to_yield else (False,) * self.scenario.n_vehicles
        )
        return SeatInputs(
            goal_x, goal_y, max(persona.desired_speed, self.params.desired_speed_min),
            persona.crossing_intent, self._gap_threshold, self._crossing_state, yielding,
        )

    def act(self, observation: Mapping[str, Any]) -> Action:
        """One SFM step for this pedestrian; signals intention, CROSS/WAIT and its path.

        The step itself is the crowd's (``sfm_crowd``): computed once per env step for
        every SFM seat of the env, of which this seat reads its row.
        """
        persona = Persona.of(observation)
        inputs = self._inputs(observation, persona)
        crowd = self._crowd
        if crowd is None:
            crowd = self._crowd = crowd_for(observation, self.params, self.scenario)
        row = crowd.row(self.index, inputs, observation)
        self._crossing_state = row.crossing_state
        limit = self.scenario.pedestrian.max_speed
        velocity = np.clip(row.velocity, -limit, limit)
        decision = DECISION_OF_STATE.get(
            CrossingState(self._crossing_state),
            PedestrianDecision.CROSS if persona.crossing_intent else PedestrianDecision.WAIT,
        )
        return pedestrian_action(
            velocity, intention=persona.intention, decision=decision, plan=row.path,
            horizon=self.scenario.plan_horizon,
        )


class MixedPedestrian:
    """The paper's mixed model: per episode an SFM pedestrian or a constant-speed walker.

    Which one is drawn by the scenario from the env's generator
    (``InitialStateDistribution.constant_speed_probability``) and read from the
    persona, so the choice is reproducible per seed.
    """

    def __init__(self, agent_name: str, scenario: Scenario) -> None:
        self.social_force = SocialForcePedestrian(agent_name, scenario)
        self.constant_speed = ConstantSpeedPedestrian(scenario)

    def reset(self, seed: int | None = None) -> None:
        """Reset both models."""
        self.social_force.reset(seed)
        self.constant_speed.reset(seed)

    def act(self, observation: Mapping[str, Any]) -> Action:
        """Delegate to the model the persona names."""
        if Persona.of(observation).constant_speed:
            return self.constant_speed.act(observation)
        return self.social_force.act(observation)
