"""The safety shield: one stage of every env step, for every vehicle controller.

Between checking the actions and advancing the dynamics, the env passes each vehicle's
command through ``shield_command``, in that vehicle's path frame (``x`` along its path,
``y`` to its left) on the pedestrians as that vehicle observed them. The shield predicts,
for each pedestrian ahead of the vehicle's rear, whether its body is in the vehicle's path band
``|y| <= W/2 + r + lateral_margin`` or enters the band ``|y| <= W/2 + r + entry_margin``
within ``horizon`` seconds, before the vehicle, held at its current speed (no credit for
a planned acceleration), has passed it:

- *on path*: the body is in the band now;
- *constant velocity*: its observed velocity, held, brings it into the band;
- *worst case*: a pedestrian heading for the band at ``heading_speed`` or faster may speed
  up to ``worst_case_speed`` along its heading, checked over ``worst_case_horizon``
  (a standing or waiting one is not assumed to
  jump: that would stop the vehicle before every kerb).

For every such threat it asks whether the planned command for this step followed by full
braking (``VehicleParams.min_acceleration``) stops the front ``stopping_margin`` short of
the point of entry (the nearest x the body reaches until it enters the band or the
vehicle, braking fully, stands, less its radius). If
not, the command becomes full braking; if even full braking from now cannot stop short, the
emergency flag is raised (``VehicleParams.emergency_deceleration``). A pedestrian already
alongside the vehicle (no part of its body ahead of the front) is left alone: braking
would keep the vehicle in its way. The shield only ever brakes harder than the plan.

The verdict names the reason; the env counts overrides per reason in the episode metrics
and hands the verdict to the recorder. ``ShieldParams`` sit on the scenario
(``Scenario.shield``); ``enabled=False`` switches the stage off (for comparisons).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from negotiation.dynamics import PedestrianParams, VehicleParams, double_integrator
from negotiation.validation import require_non_negative, require_positive

if TYPE_CHECKING:
    from negotiation.actions import VehicleSignals
    from negotiation.dynamics import VehicleState
    from negotiation.scenarios.base import Scenario


class ShieldReason(IntEnum):
    """Why the shield overrode a command (``NONE``: it did not)."""

    NONE = 0
    ON_PATH = 1  # a pedestrian's body is in the path band now
    CONSTANT_VELOCITY = 2  # its observed velocity, held, brings it into the band
    WORST_CASE = 3  # only its worst-case speed along its heading does


REASON_NAMES: dict[ShieldReason, str] = {
    ShieldReason.ON_PATH: "on_path",
    ShieldReason.CONSTANT_VELOCITY: "constant_velocity",
    ShieldReason.WORST_CASE: "worst_case",
}
"""Reason -> the name used in metrics, CSV columns and recordings."""


@dataclass(frozen=True, slots=True)
class ShieldParams:
    """Margins and predictions of the safety shield (see the module docstring)."""

    enabled: bool = True  # the env applies the shield on every step
    lateral_margin: float = 0.3  # [m] added to the swept band W/2 + r for a body on the path
    entry_margin: float = 0.0  # [m] added to W/2 + r for a predicted entry
    stopping_margin: float = 0.2  # [m] the front must stop this far before the body
    horizon: float = 3.0  # [s] predicted entries later than this are ignored
    heading_speed: float = 0.5  # [m/s] lateral speed towards the band that counts as heading
    worst_case_speed: float = 2.0  # [m/s] lateral speed a heading pedestrian may reach
    worst_case_horizon: float = 0.5  # [s] worst-case entries later than this are ignored

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ValueError(f"ShieldParams.enabled must be True or False, got {self.enabled!r}")
        require_non_negative("ShieldParams.lateral_margin", self.lateral_margin, "m")
        require_non_negative("ShieldParams.entry_margin", self.entry_margin, "m")
        require_non_negative("ShieldParams.stopping_margin", self.stopping_margin, "m")
        require_positive("ShieldParams.horizon", self.horizon, "s")
        require_positive("ShieldParams.heading_speed", self.heading_speed, "m/s")
        require_non_negative("ShieldParams.worst_case_speed", self.worst_case_speed, "m/s")
        require_non_negative("ShieldParams.worst_case_horizon", self.worst_case_horizon, "s")


@dataclass(frozen=True, slots=True)
class ShieldVerdict:
    """What the shield made of a command."""

    acceleration: float  # [m/s^2] the command to execute
    emergency: bool  # the emergency flag to execute
    reason: ShieldReason  # NONE: the command passed unchanged
    pedestrian: int  # index of the pedestrian that caused the override, -1 for none

    @property
    def overridden(self) -> bool:
        """The shield changed the command."""
        return self.reason is not ShieldReason.NONE


PASS = ShieldVerdict(0.0, False, ShieldReason.NONE, -1)
"""Placeholder verdict of a step without override (its command fields are not used)."""


def stopping_distance(speed: float, deceleration: float) -> float:
    """Distance [m] to stop from ``speed`` [m/s] at ``deceleration`` [m/s^2] (> 0)."""
    return speed * speed / (2.0 * deceleration)


def entry_time(y: float, vy: float, band: float) -> float:
    """Time [s] until a body at lateral offset ``y`` [m] moving at ``vy`` [m/s] is in the band.

    0 if it is in ``|y| <= band`` now; ``inf`` if it does not move towards the band.
    """
    if abs(y) <= band:
        return 0.0
    if y * vy >= 0.0:
        return math.inf
    return (abs(y) - band) / abs(vy)


def pass_time(x_ped: float, x: float, speed: float, radius: float, half_length: float,
              speed_floor: float) -> float:
    """Time [s] until the rear of a vehicle at ``x`` [m] held at ``speed`` [m/s] clears the body.

    ``inf`` for a vehicle slower than ``speed_floor`` [m/s] (it does not pass).
    """
    if speed <= speed_floor:
        return math.inf
    return max(x_ped + radius - (x - half_length), 0.0) / speed


class ShieldGeometry(NamedTuple):
    """The constants of one scenario and parameter set, derived once (see ``geometry``)."""

    radius: float  # [m] body radius
    half_length: float  # [m] of the vehicle
    band: float  # [m] half-width of the path band of a body on the path
    entry_band: float  # [m] half-width of the band of a predicted entry
    braking: float  # [m/s^2] full braking, positive
    min_acceleration: float  # [m/s^2]
    max_speed: float  # [m/s]
    dt: float  # [s]
    speed_floor: float  # [m/s] slower vehicles do not pass
    stopping_margin: float  # [m]


@functools.lru_cache(maxsize=32)
def _geometry(vehicle: VehicleParams, pedestrian: PedestrianParams, dt: float,
              speed_floor: float, params: ShieldParams) -> ShieldGeometry:
    return ShieldGeometry(
        radius=pedestrian.radius,
        half_length=vehicle.half_length,
        band=vehicle.half_width + pedestrian.radius + params.lateral_margin,
        entry_band=vehicle.half_width + pedestrian.radius + params.entry_margin,
        braking=-vehicle.min_acceleration,
        min_acceleration=vehicle.min_acceleration,
        max_speed=vehicle.max_speed,
        dt=dt,
        speed_floor=speed_floor,
        stopping_margin=params.stopping_margin,
    )


def geometry(scenario: Scenario, params: ShieldParams) -> ShieldGeometry:
    """The shield's constants for ``scenario`` and ``params`` (cached)."""
    return _geometry(scenario.vehicle, scenario.pedestrian, scenario.dt,
                     scenario.scoring.speed_floor, params)


def threat_gap(
    px: float, py: float, vx: float, vy: float, x: float, speed: float, horizon: float,
    g: ShieldGeometry,
) -> float | None:
    """Room [m] the vehicle has to stop short of a predicted entry, ``None`` for no threat.

    The body at ``(px, py)`` [m] moving at ``(vx, vy)`` [m/s] is a threat if it is in the
    band ``g.band`` now or enters ``g.entry_band`` within ``horizon`` [s], some of it ahead
    of the front, before the vehicle at ``x`` [m] held at ``speed`` [m/s] has passed. The
    room is measured from the front to the nearest x of the body until it enters or the
    vehicle, braking fully, stands, less radius and stopping margin.
    """
    t_in = 0.0 if abs(py) <= g.band else entry_time(py, vy, g.entry_band)
    if t_in > horizon:
        return None
    front = x + g.half_length
    # a body walking towards the vehicle along x keeps closing in while the vehicle stops
    entry_x = min(px, px + vx * max(t_in, speed / g.braking))
    if entry_x + g.radius <= front:
        return None  # alongside: braking would keep the vehicle in its way
    if t_in >= pass_time(entry_x, x, speed, g.radius, g.half_length, g.speed_floor):
        return None  # the vehicle has passed before the body enters the band
    return entry_x - g.radius - front - g.stopping_margin


def shield_command(
    x: float,
    speed: float,
    planned: float,
    emergency: bool,
    pedestrians: NDArray[np.float64] | Sequence[Sequence[float]],
    scenario: Scenario,
    params: ShieldParams,
    constants: ShieldGeometry | None = None,
) -> ShieldVerdict:
    """The command to execute instead of ``planned`` [m/s^2] (see the module docstring).

    Args:
        x: vehicle position [m].
        speed: vehicle speed [m/s].
        planned: acceleration the controller asks for [m/s^2].
        emergency: the controller's emergency flag.
        pedestrians: ``(N, 4)`` rows (x, y, vx, vy) [m, m/s] as the vehicle observes them
            (an array or plain rows).
        scenario: geometry and limits.
        params: margins and predictions.
        constants: ``geometry(scenario, params)`` when the caller derived it once (a step
            loop); ``None`` derives it here.
    """
    g = geometry(scenario, params) if constants is None else constants
    rear = x - g.half_length
    dt = g.dt
    _, unclipped = double_integrator(x, speed, planned, dt)
    next_speed = min(max(unclipped, 0.0), g.max_speed)
    moved, _ = double_integrator(0.0, speed, (next_speed - speed) / dt, dt)  # this step [m]
    after_plan = moved + stopping_distance(next_speed, g.braking)
    worst: tuple[float, ShieldReason, int] | None = None  # (gap, reason, index)
    rows = pedestrians.tolist() if isinstance(pedestrians, np.ndarray) else pedestrians
    for k, (px, py, vx, vy) in enumerate(rows):
        if px + g.radius <= rear:
            continue  # passed
        gap = threat_gap(px, py, vx, vy, x, speed, params.horizon, g)
        reason = ShieldReason.ON_PATH if abs(py) <= g.band else ShieldReason.CONSTANT_VELOCITY
        if gap is None and -math.copysign(1.0, py) * vy >= params.heading_speed:
            fast = math.copysign(max(abs(vy), params.worst_case_speed), vy)
            gap = threat_gap(px, py, vx, fast, x, speed, params.worst_case_horizon, g)
            reason = ShieldReason.WORST_CASE
        if gap is None or after_plan <= gap:
            continue  # no threat, or the plan still leaves room to stop
        if worst is None or gap < worst[0]:
            worst = (gap, reason, k)
    if worst is None:
        return ShieldVerdict(planned, emergency, ShieldReason.NONE, -1)
    gap, reason, k = worst
    emergency_now = emergency or stopping_distance(speed, g.braking) > gap
    if planned <= g.min_acceleration and emergency_now == emergency:
        return ShieldVerdict(planned, emergency, ShieldReason.NONE, -1)  # already braking
    return ShieldVerdict(g.min_acceleration, emergency_now, reason, k)


def apply_shield(
    signals: VehicleSignals,
    vehicle: VehicleState,
    seen: NDArray[np.float64],
    scenario: Scenario,
    constants: ShieldGeometry | None = None,
) -> tuple[VehicleSignals, ShieldVerdict]:
    """The env's shield stage for one vehicle: its signals with the shielded command.

    ``vehicle`` is its state before this step (along its path); ``seen`` the ``(N, 4)``
    pedestrian states ``(s, d, v_s, v_d)`` in its path frame as it observed them (sensor
    noise included). On an override the tactical plan becomes the braking plan, so what the
    pedestrians receive matches what the vehicle does. ``constants``: the shield's
    ``geometry`` of the scenario, when the caller derived it once. Returns the signals and
    the verdict.
    """
    params = scenario.shield
    if not params.enabled:
        return signals, PASS
    x, speed = vehicle.x, vehicle.speed
    verdict = shield_command(
        x, speed, signals.acceleration, signals.emergency_brake, seen, scenario, params,
        constants,
    )
    if not verdict.overridden:
        return signals, verdict
    from negotiation.agents.vehicle_signals import constant_acceleration_plan  # import cycle

    deceleration = (-scenario.vehicle.emergency_deceleration if verdict.emergency
                    else verdict.acceleration)
    plan = constant_acceleration_plan(x, speed, deceleration, scenario)
    plan_length = scenario.plan_horizon
    return signals._replace(
        acceleration=verdict.acceleration, emergency_brake=verdict.emergency, plan=plan,
        plan_length=plan_length,
    ), verdict
