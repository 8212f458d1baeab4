"""Two simple agents: a cruising vehicle and a constant-speed pedestrian."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from negotiation.agents.protocol import Action, pedestrian_action, straight_path
from negotiation.agents.vehicle_signals import constant_acceleration_plan, signalled_action
from negotiation.levels.signals import PedestrianDecision
from negotiation.scenarios.base import Scenario
from negotiation.spaces import Persona
from negotiation.validation import require_non_negative, require_positive


@dataclass(frozen=True, slots=True)
class CruiseParams:
    """Gains of the cruise controller."""

    target_speed: float = 6.0  # [m/s] the paper's initial vehicle speed
    gain: float = 1.0  # [1/s] proportional gain on the speed error

    def __post_init__(self) -> None:
        require_non_negative("CruiseParams.target_speed", self.target_speed, "m/s")
        require_positive("CruiseParams.gain", self.gain, "1/s")


class CruiseVehicle:
    """P-control of the speed to ``target_speed``; ignores pedestrians, signals GO."""

    def __init__(self, scenario: Scenario, params: CruiseParams | None = None) -> None:
        self.scenario = scenario
        self.params = params or CruiseParams()

    def reset(self, seed: int | None = None) -> None:
        """Nothing to forget."""

    def act(self, observation: Mapping[str, Any]) -> Action:
        """Accelerate towards the target speed and publish the constant-speed plan."""
        x, speed, _ = observation["vehicle"]
        v = self.scenario.vehicle
        acceleration = float(
            np.clip(self.params.gain * (self.params.target_speed - speed),
                    v.min_acceleration, v.max_acceleration)
        )
        plan = constant_acceleration_plan(x, speed, 0.0, self.scenario)
        return signalled_action(acceleration, plan, False, False, self.scenario)


class ConstantSpeedPedestrian:
    """Walks straight on with its initial velocity; shows its intention on the cooperation level."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._velocity: np.ndarray | None = None

    def reset(self, seed: int | None = None) -> None:
        """Forget the velocity of the last episode."""
        self._velocity = None

    def act(self, observation: Mapping[str, Any]) -> Action:
        """Keep the first observed velocity."""
        own = observation["self"]
        if self._velocity is None:
            self._velocity = np.array(own[2:4], dtype=np.float64)
        persona = Persona.of(observation)
        horizon = self.scenario.plan_horizon
        plan = straight_path(own[0:2], self._velocity, self.scenario.dt, horizon)
        far_side = 1.0 if persona.goal[1] >= 0.0 else -1.0  # where its goal lies across the road
        crossing = far_side * self._velocity[1] > 0.0  # walking towards that side
        return pedestrian_action(
            self._velocity,
            intention=persona.intention,
            decision=PedestrianDecision.CROSS if crossing else PedestrianDecision.WAIT,
            plan=plan,
            horizon=horizon,
        )
