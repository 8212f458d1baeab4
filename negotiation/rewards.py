"""Rewards as a choice: a named specification of what each role is rewarded for.

The default (``"paper"``) keeps the paper's score: the vehicle gets ``J_overall``
(eq. 11) on the last step of an episode and 0 before, the pedestrians get 0.
``"dense"`` gives every role a reward on every step, shaped from the same
quantities (progress, comfort, proximity, collision for the vehicle; progress to
the goal, waiting, collision for a pedestrian). The weights are parameters of
frozen dataclasses; build your own ``RewardSpec`` for other weights.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from negotiation.validation import require_non_negative, require_positive
from negotiation.world import Contact, WorldState


@dataclass(frozen=True, slots=True)
class TerminalScore:
    """Vehicle reward of the paper: ``J_overall`` on the episode's last step, 0 before.

    A truncated episode (time limit) gets ``J`` of the metrics at truncation:
    ``t_tot`` is the time limit, ``TTC_min`` and ``|a_max|`` are those reached so far.
    """


@dataclass(frozen=True, slots=True)
class DenseVehicleReward:
    """Per-step vehicle reward: progress minus comfort, proximity and collision costs.

    ``r = progress · Δs - comfort · a² · dt - proximity · Σ_k max(0, 1 - c_k / d) · dt
    - collision · [collided]``, with ``Δs`` the distance driven along its path this step,
    ``a`` the applied acceleration, ``c_k`` the clearance to pedestrian ``k`` and ``d`` the
    ``proximity_distance``.
    """

    progress: float = 0.1  # [1/m] per metre driven along its path
    comfort: float = 0.05  # [s^3/m^2] times a^2 [m^2/s^4] and dt [s]
    proximity: float = 1.0  # [1/s] per pedestrian at zero clearance, times dt [s]
    proximity_distance: float = 1.0  # [m] clearance below which proximity costs
    collision: float = 100.0  # [-] on the step of a collision (as the paper's penalty)

    def __post_init__(self) -> None:
        require_non_negative("DenseVehicleReward.progress", self.progress, "1/m")
        require_non_negative("DenseVehicleReward.comfort", self.comfort, "s^3/m^2")
        require_non_negative("DenseVehicleReward.proximity", self.proximity, "1/s")
        require_positive(
            "DenseVehicleReward.proximity_distance", self.proximity_distance, "m"
        )
        require_non_negative("DenseVehicleReward.collision", self.collision, "-")


@dataclass(frozen=True, slots=True)
class NoPedestrianReward:
    """Pedestrians get 0 on every step (the paper scores the vehicle only)."""


@dataclass(frozen=True, slots=True)
class DensePedestrianReward:
    """Per-step pedestrian reward: progress to its goal minus waiting and collision costs.

    ``r = progress · (g_before - g_after) - waiting · [speed < waiting_speed and
    g_after > goal_tolerance] · dt - collision · [hit]``, with ``g`` the distance to
    the pedestrian's goal (the scenario's goal across the road, for a pedestrian
    without crossing intent too) and ``hit`` its clearance to the vehicle reaching 0.
    """

    progress: float = 0.5  # [1/m] per metre closer to the goal
    waiting: float = 0.1  # [1/s] per second spent slower than waiting_speed
    waiting_speed: float = 0.2  # [m/s] below this a pedestrian counts as waiting
    goal_tolerance: float = 0.3  # [m] closer than this to its goal it is done (no waiting)
    collision: float = 100.0  # [-] on the step it is hit

    def __post_init__(self) -> None:
        require_non_negative("DensePedestrianReward.progress", self.progress, "1/m")
        require_non_negative("DensePedestrianReward.waiting", self.waiting, "1/s")
        require_positive("DensePedestrianReward.waiting_speed", self.waiting_speed, "m/s")
        require_positive("DensePedestrianReward.goal_tolerance", self.goal_tolerance, "m")
        require_non_negative("DensePedestrianReward.collision", self.collision, "-")


VehicleReward = TerminalScore | DenseVehicleReward
PedestrianReward = NoPedestrianReward | DensePedestrianReward


@dataclass(frozen=True, slots=True)
class RewardSpec:
    """What the vehicle and the pedestrians are rewarded for."""

    vehicle: VehicleReward = field(default_factory=TerminalScore)
    pedestrian: PedestrianReward = field(default_factory=NoPedestrianReward)

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, TerminalScore | DenseVehicleReward):
            raise ValueError(
                "RewardSpec.vehicle must be a TerminalScore or a DenseVehicleReward, got "
                f"{self.vehicle!r}"
            )
        if not isinstance(self.pedestrian, NoPedestrianReward | DensePedestrianReward):
            raise ValueError(
                "RewardSpec.pedestrian must be a NoPedestrianReward or a "
                f"DensePedestrianReward, got {self.pedestrian!r}"
            )

    @property
    def dense(self) -> bool:
        """Some role is rewarded on every step (the env then computes rewards per step)."""
        return not (
            isinstance(self.vehicle, TerminalScore)
            and isinstance(self.pedestrian, NoPedestrianReward)
        )


REWARDS: dict[str, RewardSpec] = {
    "paper": RewardSpec(),
    "dense": RewardSpec(DenseVehicleReward(), DensePedestrianReward()),
}
"""Named reward specifications."""


def reward_spec(spec: RewardSpec | str) -> RewardSpec:
    """The specification ``spec`` or the one registered under that name."""
    if isinstance(spec, RewardSpec):
        return spec
    if isinstance(spec, str) and spec in REWARDS:
        return REWARDS[spec]
    raise ValueError(
        f"unknown reward specification {spec!r}; known: {', '.join(REWARDS)} "
        "(or a negotiation.rewards.RewardSpec)"
    )


def dense_vehicle_reward(
    params: DenseVehicleReward, before: WorldState, after: WorldState, touch: Contact,
    dt: float, vehicle: int = 0,
) -> float:
    """Vehicle ``vehicle``'s reward for the step from ``before`` to ``after`` (``dt`` [s]).

    ``touch`` is that vehicle's contact; progress is along its path.
    """
    progress = params.progress * (after.vehicles[vehicle, 0] - before.vehicles[vehicle, 0])
    comfort = params.comfort * after.vehicles[vehicle, 2] ** 2 * dt
    closeness = np.maximum(1.0 - touch.clearance / params.proximity_distance, 0.0)
    proximity = params.proximity * float(closeness.sum()) * dt
    collision = params.collision if touch.collided else 0.0
    return float(progress - comfort - proximity - collision)


def dense_pedestrian_rewards(
    params: DensePedestrianReward, before: WorldState, after: WorldState, touch: Contact,
    goals: NDArray[np.float64], dt: float,
) -> NDArray[np.float64]:
    """``(N,)`` rewards of the pedestrians for the step (``goals`` ``(N, 2)`` [m])."""
    to_goal_before = np.hypot(*(goals - before.positions).T)
    to_goal_after = np.hypot(*(goals - after.positions).T)
    speed = np.hypot(*after.velocities.T)
    waiting = (speed < params.waiting_speed) & (to_goal_after > params.goal_tolerance)
    hit = touch.clearance <= 0.0
    rewards: NDArray[np.float64] = (
        params.progress * (to_goal_before - to_goal_after)
        - params.waiting * dt * waiting
        - params.collision * hit
    )
    return rewards
