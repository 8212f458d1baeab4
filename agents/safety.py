"""A controller's own on-path check, built on the framework's safety shield.

The env applies ``negotiation.shield`` to every vehicle controller on every step
(predicted entries included). This module keeps the narrower check a controller may run
on its own plan before sending it (the MPCs do, so their tactical plan already shows the
braking): the shield restricted to pedestrians whose body is in the path band now. If
the planned acceleration for this step, followed by full braking, would not stop the
vehicle short of such a pedestrian, the command becomes full braking; if even full
braking cannot stop in time, the emergency flag is raised as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from negotiation.scenarios.base import Scenario
from negotiation.shield import ShieldParams, shield_command, stopping_distance
from negotiation.validation import require_non_negative

ON_PATH_ONLY_HORIZON = 1e-9  # [s] a shield horizon that admits only bodies in the band now

__all__ = ["SafetyParams", "SafetyVerdict", "check_command", "stopping_distance"]


@dataclass(frozen=True, slots=True)
class SafetyParams:
    """Margins of the on-path check."""

    lateral_margin: float = 0.3  # [m] added to the swept band W/2 + r
    stopping_margin: float = 0.2  # [m] the vehicle must stop this far before the body

    def __post_init__(self) -> None:
        require_non_negative("SafetyParams.lateral_margin", self.lateral_margin, "m")
        require_non_negative("SafetyParams.stopping_margin", self.stopping_margin, "m")


@dataclass(frozen=True, slots=True)
class SafetyVerdict:
    """What the check made of a planned command."""

    acceleration: float  # [m/s^2] the command to execute
    overridden: bool  # the plan was replaced by full braking
    emergency: bool  # even full braking is not enough: emergency flag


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
    on_path = ShieldParams(
        lateral_margin=params.lateral_margin,
        stopping_margin=params.stopping_margin,
        horizon=ON_PATH_ONLY_HORIZON,
        worst_case_speed=0.0,
    )
    verdict = shield_command(x, speed, planned, False, pedestrians, scenario, on_path)
    return SafetyVerdict(verdict.acceleration, verdict.overridden, verdict.emergency)
