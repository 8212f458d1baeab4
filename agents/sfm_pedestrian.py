"""Pedestrian agents driven by the social force model, and the mixed model.

Each seat steps the vectorised SFM over all pedestrians it observes (the
others act as obstacles through their positions and velocities) and keeps only
its own row; its crossing state (approach, wait, cross, finish) persists
between steps. Intention and crossing intent come from the pedestrian's persona
(drawn by the scenario from the env's generator); the accepted time gap is
drawn in ``reset(seed)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from negotiation.agents.protocol import Action, pedestrian_action
from negotiation.agents.simple import ConstantSpeedPedestrian
from negotiation.agents.social_force import (
    CrossingState,
    SfmState,
    SocialForceParams,
    VehicleSnapshot,
    initial_state,
    predict_positions,
    sample_pedestrians,
    sfm_step,
)
from negotiation.levels.signals import PedestrianDecision, VehicleDecision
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

    def reset(self, seed: int | None = None) -> None:
        """Forget the crossing state; draw a new accepted gap from ``seed``."""
        self._rng = np.random.default_rng(seed)
        _, gaps = sample_pedestrians(self._rng, 1, self.params)
        self._gap_threshold = float(gaps[0])
        self._crossing_state = None

    @property
    def crossing_state(self) -> CrossingState | None:
        """The current crossing state (``None`` before the first step)."""
        return None if self._crossing_state is None else CrossingState(self._crossing_state)

    def _state(self, observation: Mapping[str, Any], persona: Persona) -> SfmState:
        pedestrians = observation["pedestrians"]
        n = pedestrians.shape[0]
        k = self.index
        goals = pedestrians[:, 0:2].copy()  # the others' goals do not touch this row
        goals[k] = persona.goal
        speeds = np.full(n, max(persona.desired_speed, self.params.desired_speed_min))
        intent = np.zeros(n, dtype=bool)
        intent[k] = persona.crossing_intent
        gaps = np.full(n, self._gap_threshold)
        if self._crossing_state is None:
            inferred = initial_state(
                pedestrians[:, 0:2], goals, intent, speeds, gaps, self.params,
                velocities=pedestrians[:, 2:4],
            )
            self._crossing_state = int(inferred.crossing_states[k])
        states = np.full(n, int(CrossingState.FINISH), dtype=np.int64)
        states[k] = self._crossing_state
        return SfmState(
            positions=pedestrians[:, 0:2],
            velocities=pedestrians[:, 2:4],
            crossing_states=states,
            goals=goals,
            desired_speeds=speeds,
            gap_thresholds=gaps,
            intent=intent,
        )

    def act(self, observation: Mapping[str, Any]) -> Action:
        """One SFM step for this pedestrian; signals intention, CROSS/WAIT and its path."""
        persona = Persona.of(observation)
        state = self._state(observation, persona)
        x, speed, _ = observation["vehicle"].tolist()
        v = self.scenario.vehicle
        vehicle = VehicleSnapshot(x=x, v=speed, length=v.length, width=v.width)
        yielding = observation["decision"] == VehicleDecision.YIELD
        dt = self.scenario.dt
        after = sfm_step(state, vehicle, self.params, dt, yield_signal=yielding)
        k = self.index
        self._crossing_state = int(after.crossing_states[k])
        velocity = after.velocities[k]
        limit = self.scenario.pedestrian.max_speed
        velocity = np.clip(velocity, -limit, limit)
        horizon = self.scenario.plan_horizon
        alone = SfmState(*(np.asarray(a)[k : k + 1] for a in dataclasses.astuple(after)))
        path = predict_positions(alone, vehicle, self.params, dt, horizon, yielding)[1:, 0]
        decision = DECISION_OF_STATE.get(
            CrossingState(self._crossing_state),
            PedestrianDecision.CROSS if persona.crossing_intent else PedestrianDecision.WAIT,
        )
        return pedestrian_action(
            velocity, intention=persona.intention, decision=decision, plan=path, horizon=horizon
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
