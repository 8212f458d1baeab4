"""Intention-aware rule-based vehicle controller (the paper's rule-based baseline).

The rule set follows the first author's public crossing simulator
(balint-varga-kit/iterative-best-response-MPC, ``rule_based_controller.py``, see
``models.md``), adapted to this project's geometry. Decisions use only the
current distances, speeds, zones and received intentions — no prediction.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from negotiation.agents.crossing_sides import StartSides
from negotiation.agents.protocol import Action
from negotiation.agents.vehicle_signals import constant_acceleration_plan, signalled_action
from negotiation.road_frame import RoadFrame, road_of
from negotiation.scenarios.base import Scenario
from negotiation.validation import require_non_negative, require_positive
from negotiation.zones import Zone


@dataclass(frozen=True, slots=True)
class RuleParams:
    """Thresholds of the rule set (defaults: the published values)."""

    target_speed: float = 8.0  # [m/s] drive: track this speed
    max_drive_acceleration: float = 1.91  # [m/s^2] drive: a = min(v_target - v, this)
    interaction_range: float = 30.0  # [m] beyond this |x_veh - x_ped| just drive
    stop_hold_distance: float = 4.78  # [m] stop: hold (a = 0) when this far and slow
    stop_hold_speed: float = 1.18  # [m/s]
    stop_gain: float = 9.91  # [1/s] stop: a = max(-max_stop_deceleration, -gain v / (1 + dx))
    max_stop_deceleration: float = 4.7  # [m/s^2]
    go_first_speed: float = 6.46  # [m/s] vehicle may go first at or above this speed
    moving_speed: float = 0.1  # [m/s] a pedestrian near the road moving faster than this
    fast_speed: float = 1.51  # [m/s] lateral speed that always means "crossing"
    high_intention: float = 0.68  # [-] intention that always means "crossing"
    medium_speed: float = 0.64  # [m/s] medium lateral speed ...
    medium_intention: float = 0.25  # [-] ... with at least medium intention: stop

    def __post_init__(self) -> None:
        for name in (
            "target_speed", "max_drive_acceleration", "interaction_range", "stop_hold_distance",
            "stop_hold_speed", "stop_gain", "max_stop_deceleration", "go_first_speed",
            "moving_speed", "fast_speed", "medium_speed",
        ):
            require_positive(f"RuleParams.{name}", getattr(self, name), "SI")
        for name in ("high_intention", "medium_intention"):
            value = getattr(self, name)
            require_non_negative(f"RuleParams.{name}", value, "-")
            if value > 1.0:
                raise ValueError(f"RuleParams.{name} must lie in [0, 1], got {value!r}")


class RuleBasedVehicle:
    """Stops for any pedestrian the rules flag, else drives; signals YIELD while stopping."""

    def __init__(
        self, scenario: Scenario, params: RuleParams | None = None, road: RoadFrame | None = None
    ) -> None:
        """The rules for ``scenario`` with thresholds ``params``.

        ``road``: the road's centreline in this vehicle's path frame (the rules measure
        the road from it); ``None``: the scenario's only vehicle's.
        """
        self.scenario = scenario
        self.road = road or road_of(scenario)
        self.params = params or RuleParams()
        self._start_sides = StartSides()  # (N,) sign of each pedestrian's first y

    def reset(self, seed: int | None = None) -> None:
        """Forget the side each pedestrian started on (the rules' only state)."""
        self._start_sides.reset()

    def crossed(self, pedestrians: np.ndarray) -> np.ndarray:
        """Per pedestrian, whether it is off the road on the side opposite its start side.

        Sides are those of the road's centreline (``pedestrians`` in the vehicle's frame).
        """
        walkers = self.road.to_road(pedestrians)
        side = np.where(walkers[:, 1] > 0.0, 1.0, -1.0)
        start = self._start_sides.sides(walkers)
        radius = self.scenario.pedestrian.radius
        off_road = np.abs(walkers[:, 1]) - radius > self.scenario.zones.road_half_width
        return off_road & (side != start)

    def must_stop(self, observation: Mapping[str, Any]) -> np.ndarray:
        """Per pedestrian, whether the rules say stop; shape ``(N,)``."""
        p = self.params
        x, speed, _ = observation["vehicle"]
        pedestrians = observation["pedestrians"]
        zones = observation["zones"]
        intention = observation["intention"]
        radius = self.scenario.pedestrian.radius
        half_road = self.scenario.zones.road_half_width
        front = x + self.scenario.vehicle.half_length
        rear = x - self.scenario.vehicle.half_length
        ped_x, ped_y, _, ped_vy = pedestrians.T
        lateral_speed = np.abs(ped_vy)
        dx = ped_x - front  # [m] gap ahead of the vehicle's front
        # a pedestrian is done once the rear is past it or it has crossed to the far side
        # (from either side: one who starts on +y and walks to the road is not "passed")
        passed = (rear > ped_x + radius) | self.crossed(pedestrians)
        far = np.abs(ped_x - x) > p.interaction_range
        on_road = zones == Zone.ROAD
        near = zones == Zone.NEAR
        distance_to_road = np.maximum(np.abs(self.road.lateral(ped_y)) - half_road, 0.0)
        go_first = (dx < distance_to_road) & (speed >= p.go_first_speed) & ~near & ~on_road
        crossing = (
            on_road
            | (near & (lateral_speed > p.moving_speed))
            | (lateral_speed > p.fast_speed)
            | (intention > p.high_intention)
            | ((lateral_speed >= p.medium_speed) & (intention >= p.medium_intention))
        )
        return ~passed & ~far & ~go_first & crossing

    def act(self, observation: Mapping[str, Any]) -> Action:
        """Apply the rules, then signal the result on every level."""
        p = self.params
        x, speed, _ = observation["vehicle"]
        stop = self.must_stop(observation)
        v = self.scenario.vehicle
        if stop.any():
            gaps = observation["pedestrians"][stop, 0] - (x + v.half_length)
            dx = float(max(gaps.min(), 0.0))
            if dx >= p.stop_hold_distance and speed <= p.stop_hold_speed:
                acceleration = 0.0
            else:
                acceleration = max(-p.max_stop_deceleration, -p.stop_gain * speed / (1.0 + dx))
        else:
            acceleration = min(p.target_speed - speed, p.max_drive_acceleration)
        acceleration = float(np.clip(acceleration, v.min_acceleration, v.max_acceleration))
        engaged = bool((np.abs(observation["pedestrians"][:, 0] - x) <= p.interaction_range).any())
        plan = constant_acceleration_plan(x, speed, acceleration, self.scenario)
        return signalled_action(acceleration, plan, bool(stop.any()), engaged, self.scenario)
