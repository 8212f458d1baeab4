"""The operational level's safety layer: it may override any plan, safety only.

A pedestrian inside the vehicle's swept band (``|y| <= W/2 + r + margin``) and
ahead of its front is an obstacle on the path. If the planned acceleration for
this step, followed by full braking, would not stop the vehicle short of that
obstacle while braking now still would, the command becomes full braking. If
even full braking cannot stop in time, the emergency flag is raised as well
(the vehicle then brakes with its emergency deceleration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from negotiation.scenarios.base import Scenario
from negotiation.validation import require_non_negative


@dataclass(frozen=True, slots=True)
class SafetyParams:
    """Margins of the operational safety layer."""

    lateral_margin: float = 0.3  # [m] added to the swept band W/2 + r
    stopping_margin: float = 0.2  # [m] the vehicle must stop this far before the body

    def __post_init__(self) -> None:
        require_non_negative("SafetyParams.lateral_margin", self.lateral_margin, "m")
        require_non_negative("SafetyParams.stopping_margin", self.stopping_margin, "m")


@dataclass(frozen=True, slots=True)
class SafetyVerdict:
    """What the safety layer made of a planned command."""

    acceleration: float  # [m/s^2] the command to execute
    overridden: bool  # the plan was replaced by full braking
    emergency: bool  # even full braking is not enough: emergency flag


def stopping_distance(speed: float, deceleration: float) -> float:
    """Distance [m] to stop from ``speed`` [m/s] at ``deceleration`` [m/s^2] (> 0)."""
    return speed * speed / (2.0 * deceleration)


def check_command(
    x: float,
    speed: float,
    planned: float,
    pedestrians: NDArray[np.float64],
    scenario: Scenario,
    params: SafetyParams,
) -> SafetyVerdict:
    """Keep ``planned`` [m/s^2] unless it would run into a pedestrian on the path.

    Args:
        x: vehicle position [m].
        speed: vehicle speed [m/s].
        planned: acceleration the plan asks for [m/s^2].
        pedestrians: ``(N, 4)`` rows (x, y, vx, vy) [m, m/s].
        scenario: geometry and limits.
        params: margins.
    """
    v = scenario.vehicle
    radius = scenario.pedestrian.radius
    band = v.half_width + radius + params.lateral_margin
    on_path = np.abs(pedestrians[:, 1]) <= band
    gaps = pedestrians[:, 0] - radius - (x + v.half_length) - params.stopping_margin
    ahead = on_path & (pedestrians[:, 0] + radius > x - v.half_length)
    if not ahead.any():
        return SafetyVerdict(planned, False, False)
    gap = float(gaps[ahead].min())
    braking = -v.min_acceleration
    dt = scenario.dt
    next_speed = max(speed + planned * dt, 0.0)
    after_plan = speed * dt + 0.5 * planned * dt * dt + stopping_distance(next_speed, braking)
    if after_plan <= gap:
        return SafetyVerdict(planned, False, False)
    emergency = stopping_distance(speed, braking) > gap
    return SafetyVerdict(v.min_acceleration, True, emergency)
