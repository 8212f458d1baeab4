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
vehicle (or pedestrian) slower than its speed floor does not move into the
conflict, so TTC is finite (``ttc_cap``) when the vehicle stands still (a standing
pedestrian likewise never enters the vehicle's band). Only
conflicts ahead count: intervals that lie in the past give ``ttc_cap``.
``TTC_min`` is the smallest value over the episode and all pedestrians.

Score (paper eq. (11)): ``J = k1 TTC_min - k2 t_tot - k3 |a_max| - collision_penalty``
(the penalty only on collision).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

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
    vehicle_x: float,
    vehicle_speed: float,
    positions: NDArray[np.float64],
    velocities: NDArray[np.float64],
    half_length: float,
    half_width: float,
    radius: float,
    params: ScoreParams,
) -> NDArray[np.float64]:
    """Kinematic TTC of the crossing conflict with each pedestrian, capped.

    Args:
        vehicle_x: vehicle position (centre) [m].
        vehicle_speed: vehicle speed along +x [m/s].
        positions: ``(N, 2)`` pedestrian positions [m].
        velocities: ``(N, 2)`` pedestrian velocities [m/s].
        half_length: half the vehicle's length [m].
        half_width: half the vehicle's width [m].
        radius: pedestrian body radius [m].
        params: metric constants.

    Returns:
        ``(N,)`` TTC [s] in ``[0, ttc_cap]``.
    """
    x = positions[:, 0]
    y = positions[:, 1]
    front = vehicle_x + half_length + radius  # the footprint, grown by the body radius
    rear = vehicle_x - half_length - radius
    if vehicle_speed > params.speed_floor:
        vehicle_in = (x - front) / vehicle_speed
        vehicle_out = (x - rear) / vehicle_speed
    else:  # standing: covers the body for ever if it does now, else never
        covered = (x <= front) & (x >= rear)
        vehicle_in = np.where(covered, -np.inf, np.inf)
        vehicle_out = -vehicle_in
    band = half_width + radius
    vy = velocities[:, 1]
    # crossing times of the band's edges; with vy = 0 IEEE division gives the right
    # infinities: (-inf, inf) for a body standing inside the band, empty otherwise (a
    # creeping body, |vy| tiny, enters the band beyond ttc_cap: the same verdict)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        edge_low = (-band - y) / vy
        edge_high = (band - y) / vy
    pedestrian_in = np.fmin(edge_low, edge_high)  # fmin/fmax drop the NaN of 0/0
    pedestrian_out = np.fmax(edge_low, edge_high)
    start = np.maximum(np.maximum(vehicle_in, pedestrian_in), 0.0)
    end = np.minimum(vehicle_out, pedestrian_out)
    ttc = np.where(end >= start, start, params.ttc_cap)
    return np.minimum(ttc, params.ttc_cap)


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

    def update(
        self,
        ttc: NDArray[np.float64],
        vehicle_acceleration: float,
        clearance: NDArray[np.float64],
    ) -> None:
        """Fold one step in: TTC [s], the vehicle's acceleration [m/s^2], clearances [m]."""
        self.ttc_min = min(self.ttc_min, ttc.min())
        self.max_abs_acceleration = max(self.max_abs_acceleration, abs(vehicle_acceleration))
        self.min_clearance = min(self.min_clearance, clearance.min())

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
        )
