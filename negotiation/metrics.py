"""Episode metrics: time-to-collision, total time, peak acceleration, clearance and score.

Time-to-collision (metric; the paper's eq. (2) is an arrival-time gap that
changes sign while a vehicle yields, so we use the kinematic TTC of the
crossing conflict instead). With both keeping their current velocities, the
vehicle's footprint covers the pedestrian's body along x during

    [t_v_in, t_v_out] = [(x_ped - r - x_front) / v, (x_ped + r - x_rear) / v]

and the pedestrian's body is inside the vehicle's lateral band
``|y| <= W/2 + r`` during ``[t_p_in, t_p_out]`` (from its lateral speed). If
the two intervals overlap in the future, ``TTC`` is the time the overlap starts
(0 if it has started); otherwise, or beyond ``ttc_cap``, it is ``ttc_cap``. A
vehicle slower than its speed floor does not move into the conflict, so TTC is
finite (``ttc_cap``) when the vehicle stands still (a pedestrian with no lateral
speed likewise never enters the vehicle's band). Only
conflicts ahead count: intervals that lie in the past give ``ttc_cap``. In code
this is a slab test on the pedestrian's offset from the vehicle's centre.
``TTC_min`` is the smallest value over the episode and all pedestrians.

Score (paper eq. (11)): ``J = k1 TTC_min - k2 t_tot - k3 |a_max| - collision_penalty``
(the penalty only on collision).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from negotiation.validation import require_non_negative, require_positive


@dataclass(frozen=True, slots=True)
class ScoreParams:
    """Constants of the time-to-collision metric and of the score ``J_overall``."""

    k1: float = 1.0  # [1/s] weight of TTC_min, paper: 1
    k2: float = 1.0  # [1/s] weight of t_tot, paper: 1
    k3: float = 1.0  # [s^2/m] weight of |a_max|, paper: 1
    collision_penalty: float = 100.0  # [-] subtracted on collision; dominates any safe run
    ttc_cap: float = 10.0  # [s] TTC when no collision lies ahead (or it is that far away)
    speed_floor: float = 0.05  # [m/s] below this the vehicle is taken to stand still

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "k3", "collision_penalty"):
            require_non_negative(f"ScoreParams.{name}", getattr(self, name), "-")
        require_positive("ScoreParams.ttc_cap", self.ttc_cap, "s")
        require_positive("ScoreParams.speed_floor", self.speed_floor, "m/s")


def time_to_collision(
    offsets: NDArray[np.float64],
    velocities: NDArray[np.float64],
    vehicle_speed: float,
    reach: NDArray[np.float64],
    params: ScoreParams,
) -> NDArray[np.float64]:
    """Kinematic TTC of the crossing conflict with each pedestrian, capped.

    The conflict is a slab test in the vehicle's frame: the body is inside the
    footprint grown by its radius while ``|offset + closing * t| <= reach`` holds
    on both axes, with the closing velocity ``(-v_vehicle, vy_pedestrian)``.

    Args:
        offsets: ``(N, 2)`` pedestrian positions relative to the vehicle's centre [m].
        velocities: ``(N, 2)`` pedestrian velocities [m/s] (only ``vy`` counts).
        vehicle_speed: vehicle speed along +x [m/s].
        reach: ``(2,)`` half length and half width of the footprint, each grown by
            the pedestrian's radius [m].
        params: metric constants.

    Returns:
        ``(N,)`` TTC [s] in ``[0, ttc_cap]``.
    """
    closing = velocities.copy()
    # slower than the floor the vehicle stands: it covers the body for ever if it does now
    closing[:, 0] = -vehicle_speed if vehicle_speed > params.speed_floor else 0.0
    # crossing times of the slab edges; a zero closing speed gives the right IEEE
    # infinities: (-inf, inf) for a body inside the slab, empty otherwise (a creeping
    # body, |vy| tiny, enters beyond ttc_cap: the same verdict)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        low = (-reach - offsets) / closing
        high = (reach - offsets) / closing
    # fmin/fmax drop the NaN of 0/0 (a body exactly on an edge of a standing slab)
    entry = np.maximum.reduce(np.fmin(low, high), axis=1)
    exit_ = np.minimum.reduce(np.fmax(low, high), axis=1)
    np.maximum(entry, 0.0, out=entry)  # only conflicts ahead count
    ttc = np.where(exit_ >= entry, entry, params.ttc_cap)
    return np.minimum(ttc, params.ttc_cap, out=ttc)


def _slab(offset: float, closing: float, reach: float) -> tuple[float, float]:
    """Times [s] a coordinate moving at ``closing`` is inside ``[-reach, reach]``.

    The scalar twin of one axis of ``time_to_collision``, to the same IEEE verdicts:
    without motion the interval is everything (strictly inside) or empty.
    """
    if closing == 0.0:
        return (-math.inf, math.inf) if -reach < offset < reach else (math.inf, -math.inf)
    low = (-reach - offset) / closing
    high = (reach - offset) / closing
    return (low, high) if low <= high else (high, low)


def time_to_collision_of(
    offset_x: float,
    offset_y: float,
    velocity_y: float,
    vehicle_speed: float,
    reach: tuple[float, float],
    params: ScoreParams,
) -> float:
    """``time_to_collision`` of one pedestrian in plain floats (cheaper for a few).

    Args:
        offset_x: pedestrian position relative to the vehicle's centre, along x [m].
        offset_y: the same across [m].
        velocity_y: the pedestrian's lateral velocity [m/s].
        vehicle_speed: vehicle speed along +x [m/s].
        reach: footprint half length and half width, each grown by the body radius [m].
        params: metric constants.

    """
    closing = -vehicle_speed if vehicle_speed > params.speed_floor else 0.0
    entry_x, exit_x = _slab(offset_x, closing, reach[0])
    entry_y, exit_y = _slab(offset_y, velocity_y, reach[1])
    entry = max(entry_x, entry_y, 0.0)
    ttc = entry if min(exit_x, exit_y) >= entry else params.ttc_cap
    return min(ttc, params.ttc_cap)


def score(
    ttc_min: float, total_time: float, max_abs_acceleration: float, collided: bool,
    params: ScoreParams,
) -> float:
    """``J_overall`` of one episode (paper eq. (11)), larger is better."""
    j = params.k1 * ttc_min - params.k2 * total_time - params.k3 * max_abs_acceleration
    return j - params.collision_penalty if collided else j


@dataclass(frozen=True, slots=True)
class EpisodeMetrics:
    """What one episode scored."""

    ttc_min: float  # [s]
    total_time: float  # [s] until passed, collision or the time limit
    max_abs_acceleration: float  # [m/s^2]
    min_clearance: float  # [m] smallest gap between footprint and a pedestrian's body
    collided: bool
    passed: bool  # the vehicle passed every pedestrian
    truncated: bool  # the time limit ended the episode
    j_overall: float
    fallbacks: int = 0  # steps on which a controller fell back to a safe plan
    compute_time: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Per agent: (mean, p99) wall time of ``act`` [s]."""
    shield_overrides: int = 0  # steps on which the safety shield overrode the command
    shield_emergencies: int = 0  # of those, steps on which it raised the emergency flag
    shield_reasons: dict[str, int] = field(default_factory=dict)
    """Per reason (``negotiation.shield.REASON_NAMES``): overridden steps."""

    def as_dict(self) -> dict[str, object]:
        """Plain-data view for JSON and CSV."""
        return asdict(self)


class MetricsTracker:
    """Accumulates the per-step quantities of one episode."""

    def __init__(self, params: ScoreParams) -> None:
        self.params = params
        self.ttc_min = params.ttc_cap
        self.max_abs_acceleration = 0.0
        self.min_clearance = math.inf
        self.shield_emergencies = 0
        self.shield_reasons: dict[str, int] = {}

    def update(self, soonest: float, vehicle_acceleration: float, closest: float) -> None:
        """Fold one step in: smallest TTC [s], vehicle acceleration [m/s^2], smallest gap [m]."""
        self.ttc_min = min(self.ttc_min, soonest)
        self.max_abs_acceleration = max(self.max_abs_acceleration, abs(vehicle_acceleration))
        self.min_clearance = min(self.min_clearance, closest)

    def count_shield(self, reason: str, emergency: bool) -> None:
        """Count one step the safety shield overrode, with its reason and emergency flag."""
        self.shield_reasons[reason] = self.shield_reasons.get(reason, 0) + 1
        self.shield_emergencies += int(emergency)

    def result(
        self, total_time: float, collided: bool, passed: bool, truncated: bool
    ) -> EpisodeMetrics:
        """The episode's metrics and score."""
        return EpisodeMetrics(
            ttc_min=float(self.ttc_min),
            total_time=float(total_time),
            max_abs_acceleration=float(self.max_abs_acceleration),
            min_clearance=float(self.min_clearance),
            collided=collided,
            passed=passed,
            truncated=truncated,
            j_overall=score(
                self.ttc_min, total_time, self.max_abs_acceleration, collided, self.params
            ),
            shield_overrides=sum(self.shield_reasons.values()),
            shield_emergencies=self.shield_emergencies,
            shield_reasons=dict(self.shield_reasons),
        )


def combined_metrics(
    vehicles: Sequence[EpisodeMetrics], total_time: float, truncated: bool,
    params: ScoreParams,
) -> EpisodeMetrics:
    """The metrics of an episode with several vehicles, from each vehicle's.

    ``TTC_min`` and the clearance are the smallest over every (vehicle, pedestrian) pair,
    ``|a_max|`` the largest over the vehicles; it collided if any vehicle did and passed if
    every vehicle did; ``total_time`` [s] is the episode's; counts are summed; ``J`` is
    eq. (11) of those.
    """
    ttc_min = min(each.ttc_min for each in vehicles)
    max_abs_acceleration = max(each.max_abs_acceleration for each in vehicles)
    collided = any(each.collided for each in vehicles)
    reasons: dict[str, int] = {}
    for each in vehicles:
        for reason, count in each.shield_reasons.items():
            reasons[reason] = reasons.get(reason, 0) + count
    return EpisodeMetrics(
        ttc_min=ttc_min,
        total_time=float(total_time),
        max_abs_acceleration=max_abs_acceleration,
        min_clearance=min(each.min_clearance for each in vehicles),
        collided=collided,
        passed=all(each.passed for each in vehicles),
        truncated=truncated,
        j_overall=score(ttc_min, total_time, max_abs_acceleration, collided, params),
        fallbacks=sum(each.fallbacks for each in vehicles),
        shield_overrides=sum(each.shield_overrides for each in vehicles),
        shield_emergencies=sum(each.shield_emergencies for each in vehicles),
        shield_reasons=reasons,
    )


class Verdicts(Protocol):
    """A vehicle's contact verdicts of one step (``negotiation.world.Contact`` has them)."""

    @property
    def soonest(self) -> float:
        """Smallest TTC with any pedestrian [s]."""

    @property
    def closest(self) -> float:
        """Smallest gap to any pedestrian [m]."""

    @property
    def collided(self) -> bool:
        """It touches a pedestrian."""

    @property
    def passed(self) -> bool:
        """It has passed every pedestrian."""


class FleetTracker:
    """Each vehicle's ``MetricsTracker``; a vehicle's part of the episode ends when it passed.

    A vehicle's kinematic metrics (TTC, clearance, acceleration) stop counting on the
    step it has passed every pedestrian (its ``total_time``); a later collision still counts.
    """

    def __init__(self, names: Sequence[str], params: ScoreParams) -> None:
        """One tracker per vehicle agent name, in order."""
        self.params = params
        self.names = tuple(names)
        self.trackers = [MetricsTracker(params) for _ in self.names]
        self.passed_at: list[float | None] = [None] * len(self.names)  # [s]
        self.collided = [False] * len(self.names)

    @property
    def all_passed(self) -> bool:
        """Every vehicle has passed every pedestrian (at some step)."""
        return None not in self.passed_at

    def update(
        self, time: float, accelerations: Sequence[float], verdicts: Sequence[Verdicts]
    ) -> None:
        """Fold one step in: per vehicle, its acceleration [m/s^2] and contact verdicts.

        ``time`` [s] is the time after the step.
        """
        for m, (tracker, touch) in enumerate(zip(self.trackers, verdicts, strict=True)):
            if touch.collided:
                self.collided[m] = True
            if self.passed_at[m] is not None:
                continue  # its part of the episode is over
            tracker.update(touch.soonest, accelerations[m], touch.closest)
            if touch.passed:
                self.passed_at[m] = time

    def result(
        self, total_time: float, truncated: bool
    ) -> tuple[EpisodeMetrics, dict[str, EpisodeMetrics]]:
        """The episode's metrics (``combined_metrics``; one vehicle: its own) and each's."""
        each = {
            name: tracker.result(
                total_time=total_time if passed_at is None else passed_at,
                collided=collided,
                passed=passed_at is not None,
                truncated=truncated and passed_at is None,
            )
            for name, tracker, passed_at, collided in zip(
                self.names, self.trackers, self.passed_at, self.collided, strict=True
            )
        }
        if len(each) == 1:
            return next(iter(each.values())), each
        return combined_metrics(list(each.values()), total_time, truncated, self.params), each
