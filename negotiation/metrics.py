"""Episode metrics: time-to-collision, total time, peak acceleration, clearance and score.

Time-to-collision (our reading of the paper's eq. (2)): the gap between the
arrival times of the vehicle and the pedestrian at the conflict point
``(x_ped, 0)``,

    t_veh = max(x_ped - x_veh, 0) / max(v_veh, speed_floor)
    t_ped = max(-y_ped, 0) / pedestrian_reference_speed
    TTC   = min(|t_veh - t_ped|, ttc_cap)

It is small when both arrive together, large when they are far apart in time,
finite (``ttc_cap``) when the vehicle stands still, and it only counts while
the conflict is still ahead: the vehicle's rear has not passed the pedestrian
and the pedestrian has not cleared the far edge of the road.
``TTC_min`` is the smallest value over the episode and all pedestrians, or
``ttc_cap`` when no conflict was ever ahead.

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
    ttc_cap: float = 10.0  # [s] TTC of a conflict that is far away in time or frozen
    speed_floor: float = 0.1  # [m/s] vehicle speed below which its arrival time is capped
    pedestrian_reference_speed: float = 1.4  # [m/s] eq. (2)'s v_ped_ref, paper's mean speed

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "k3", "collision_penalty"):
            require_non_negative(f"ScoreParams.{name}", getattr(self, name), "-")
        require_positive("ScoreParams.ttc_cap", self.ttc_cap, "s")
        require_positive("ScoreParams.speed_floor", self.speed_floor, "m/s")
        require_positive(
            "ScoreParams.pedestrian_reference_speed", self.pedestrian_reference_speed, "m/s"
        )


def time_to_collision(
    vehicle_x: float,
    vehicle_speed: float,
    pedestrian_positions: NDArray[np.float64],
    params: ScoreParams,
) -> NDArray[np.float64]:
    """Arrival-time gap at each pedestrian's conflict point, capped.

    Args:
        vehicle_x: vehicle position (centre) [m].
        vehicle_speed: vehicle speed [m/s].
        pedestrian_positions: ``(N, 2)`` positions [m].
        params: metric constants.

    Returns:
        ``(N,)`` TTC [s] in ``[0, ttc_cap]``.

    """
    t_vehicle = np.maximum(pedestrian_positions[:, 0] - vehicle_x, 0.0)
    t_vehicle *= 1.0 / max(vehicle_speed, params.speed_floor)
    t_pedestrian = np.maximum(pedestrian_positions[:, 1], 0.0)  # only counts while y_ped < 0
    t_pedestrian -= pedestrian_positions[:, 1]
    t_pedestrian *= 1.0 / params.pedestrian_reference_speed
    gap = np.abs(t_vehicle - t_pedestrian)
    return np.minimum(gap, params.ttc_cap, out=gap)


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
        self.last_ttc: NDArray[np.float64] = np.zeros(0)

    def update(
        self,
        vehicle_x: float,
        vehicle_speed: float,
        vehicle_acceleration: float,
        positions: NDArray[np.float64],
        conflict_ahead: NDArray[np.bool_],
        clearance: NDArray[np.float64],
    ) -> None:
        """Fold one step in: state after the step, which conflicts lie ahead, clearances [m]."""
        ttc = time_to_collision(vehicle_x, vehicle_speed, positions, self.params)
        ttc[~conflict_ahead] = self.params.ttc_cap
        self.last_ttc = ttc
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
