"""A scenario: geometry, agents' bodies, time and the distribution of initial states."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from negotiation.dynamics import PedestrianParams, VehicleParams, VehicleState, single_vehicle
from negotiation.levels.gating import GatingRule
from negotiation.metrics import ScoreParams
from negotiation.paths import StraightPath
from negotiation.shield import ShieldParams
from negotiation.validation import (
    require_finite,
    require_in_range,
    require_non_negative,
    require_positive,
)
from negotiation.zones import ZoneGeometry


@dataclass(frozen=True, slots=True)
class InitialStateDistribution:
    """The paper's perturbations of the initial state (Sec. IV-B).

    The pedestrian's distance to the vehicle's path is the paper's
    ``y_ped_init``; the pedestrian starts at ``y = -distance`` and walks along +y.
    Pedestrian positions are drawn in the frame of the zone map's centreline (``x`` along
    it, ``y`` across), vehicle positions along each vehicle's own path.
    """

    vehicle_x: float = -12.5  # [m] along its path; paper: vehicle starts at (-12.5, 0)
    vehicle_speed_mean: float = 6.0  # [m/s] paper: 6.0 + N(0, 0.5)
    vehicle_speed_std: float = 0.5  # [m/s]
    pedestrian_x_mean: float = 0.0  # [m] paper: 0.0 + N(0, 1)
    pedestrian_x_std: float = 1.0  # [m]
    pedestrian_distance_mean: float = 3.5  # [m] paper: max(3.5 + N(0, 0.5), 2.0)
    pedestrian_distance_std: float = 0.5  # [m]
    pedestrian_distance_min: float = 2.0  # [m]
    pedestrian_speed_mean: float = 1.4  # [m/s] paper: 1.4 + N(0, 0.1)
    pedestrian_speed_std: float = 0.1  # [m/s]
    intent_probability: float = 0.5  # [-] paper leaves it open; both cases equally often
    intention_with_intent: tuple[float, float] = (0.5, 1.0)  # [-] paper: U(0.5, 1)
    intention_without_intent: tuple[float, float] = (0.0, 0.5)  # [-] paper: U(0, 0.5)
    pedestrian_spacing: float = 1.5  # [m] along x between neighbours when N > 1
    constant_speed_probability: float = 0.0  # [-] mixed model: share of constant-speed walkers
    # [-] share of pedestrians starting on the far side (y > 0) and crossing towards -y,
    # interleaved by seat (0.5: seats 1, 3, 5, ... start there): two opposing flows
    opposite_side_share: float = 0.0
    # [m] per side, the j-th pedestrian starts j times this much farther from the road:
    # a flow queues up behind its first walker instead of standing in one row
    flow_depth_spacing: float = 0.0
    # [-] std of zero-mean Gaussian noise on each pedestrian's signalled intention I_ped,
    # drawn once per episode after every other draw (only when > 0: default runs unchanged)
    # and clipped to [0, 1]; the pedestrian's crossing intent is not changed
    intention_noise_std: float = 0.0

    def __post_init__(self) -> None:
        name = "InitialStateDistribution"
        require_finite(f"{name}.vehicle_x", self.vehicle_x, "m")
        require_non_negative(f"{name}.vehicle_speed_mean", self.vehicle_speed_mean, "m/s")
        require_finite(f"{name}.pedestrian_x_mean", self.pedestrian_x_mean, "m")
        for std in (
            "vehicle_speed_std", "pedestrian_x_std", "pedestrian_distance_std",
            "pedestrian_speed_std", "pedestrian_spacing",
        ):
            require_non_negative(f"{name}.{std}", getattr(self, std), "m or m/s")
        require_positive(f"{name}.pedestrian_distance_min", self.pedestrian_distance_min, "m")
        require_positive(f"{name}.pedestrian_distance_mean", self.pedestrian_distance_mean, "m")
        require_non_negative(f"{name}.pedestrian_speed_mean", self.pedestrian_speed_mean, "m/s")
        require_in_range(f"{name}.intent_probability", self.intent_probability, 0.0, 1.0, "-")
        require_in_range(
            f"{name}.constant_speed_probability", self.constant_speed_probability, 0.0, 1.0, "-"
        )
        require_in_range(f"{name}.opposite_side_share", self.opposite_side_share, 0.0, 1.0, "-")
        require_non_negative(f"{name}.flow_depth_spacing", self.flow_depth_spacing, "m")
        require_in_range(f"{name}.intention_noise_std", self.intention_noise_std, 0.0, 1.0, "-")
        for attr in ("intention_with_intent", "intention_without_intent"):
            low, high = getattr(self, attr)
            require_in_range(f"{name}.{attr}[0]", low, 0.0, 1.0, "-")
            require_in_range(f"{name}.{attr}[1]", high, low, 1.0, "-")


@dataclass(frozen=True, slots=True)
class ObservationNoise:
    """Sensor noise on the pedestrian states the vehicle observes (default: none).

    Zero-mean Gaussian, independent per pedestrian, axis and step, drawn from the
    env's seeded generator: seeded runs stay exactly reproducible.
    """

    position_std: float = 0.0  # [m] on each observed position component
    velocity_std: float = 0.0  # [m/s] on each observed velocity component

    def __post_init__(self) -> None:
        require_in_range("ObservationNoise.position_std", self.position_std, 0.0, 5.0, "m")
        require_in_range("ObservationNoise.velocity_std", self.velocity_std, 0.0, 5.0, "m/s")

    @property
    def active(self) -> bool:
        """Whether any noise is added."""
        return self.position_std > 0.0 or self.velocity_std > 0.0


@dataclass(frozen=True, slots=True)
class InitialState:
    """One sampled initial state.

    Attributes:
        vehicles: ``(M, 3)`` rows ``(s [m], speed [m/s], acceleration [m/s^2])``, row ``m``
            along the scenario's ``paths[m]``.
        positions: ``(N, 2)`` pedestrian positions [m] (world frame).
        velocities: ``(N, 2)`` pedestrian velocities [m/s] (world frame).
        desired_speeds: ``(N,)`` speeds the pedestrians want to walk at [m/s].
        crossing_intent: ``(N,)`` whether each pedestrian intends to cross.
        intentions: ``(N,)`` intention ``I_ped`` in [0, 1] each pedestrian shows.
        goals: ``(N, 2)`` where each pedestrian walks to [m].

    """

    vehicles: NDArray[np.float64]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    desired_speeds: NDArray[np.float64]
    crossing_intent: NDArray[np.bool_]
    intentions: NDArray[np.float64]
    goals: NDArray[np.float64]
    constant_speed: NDArray[np.bool_]

    @property
    def vehicle(self) -> VehicleState:
        """The single vehicle's state (a scene with one vehicle only)."""
        return single_vehicle(self.vehicles)



@dataclass(frozen=True, slots=True)
class Scenario:
    """Physics and the distribution of initial states of an episode.

    Which pedestrian model plays and the agents' parameters are an experiment's choice:
    ``negotiation.scenarios.setup.Setup``.
    """

    name: str
    description: str = ""
    n_pedestrians: int = 1  # [-]
    dt: float = 0.1  # [s] simulation step, the paper's MPC step
    time_limit: float = 20.0  # [s] truncation; the paper's runs pass in well under 10 s
    plan_horizon: int = 30  # [steps] rows of a tactical plan, the MPC horizon
    zones: ZoneGeometry = field(default_factory=ZoneGeometry)  # the zone map
    # one path per vehicle, in agent order; the number of vehicles is len(paths)
    paths: tuple[StraightPath, ...] = (StraightPath(),)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    pedestrian: PedestrianParams = field(default_factory=PedestrianParams)
    initial: InitialStateDistribution = field(default_factory=InitialStateDistribution)
    gating: GatingRule = field(default_factory=GatingRule)
    scoring: ScoreParams = field(default_factory=ScoreParams)
    shield: ShieldParams = field(default_factory=ShieldParams)  # the env's safety shield
    observation_noise: ObservationNoise = field(default_factory=ObservationNoise)

    def __post_init__(self) -> None:
        if not isinstance(self.n_pedestrians, int) or self.n_pedestrians < 1:
            raise ValueError(
                f"n_pedestrians must be an integer >= 1, got {self.n_pedestrians!r}"
            )
        require_in_range("Scenario.dt", self.dt, 1e-3, 1.0, "s")
        if self.time_limit < self.dt:
            raise ValueError(
                f"Scenario.time_limit must be at least dt={self.dt} s, got {self.time_limit!r}"
            )
        if not isinstance(self.plan_horizon, int) or self.plan_horizon < 1:
            raise ValueError(
                f"Scenario.plan_horizon must be an integer >= 1, got {self.plan_horizon!r}"
            )
        if (
            not isinstance(self.paths, tuple) or not self.paths
            or not all(isinstance(path, StraightPath) for path in self.paths)
        ):
            raise ValueError(
                "Scenario.paths must be a non-empty tuple of StraightPath (one per vehicle), "
                f"got {self.paths!r}"
            )

    @property
    def n_vehicles(self) -> int:
        """Number of vehicles: one per path."""
        return len(self.paths)

    @property
    def max_steps(self) -> int:
        """Steps until the time limit truncates the episode."""
        return int(round(self.time_limit / self.dt))

    def sample(self, rng: np.random.Generator) -> InitialState:
        """Draw an initial state from the scenario's distribution, using only ``rng``."""
        d = self.initial
        n = self.n_pedestrians
        m = self.n_vehicles
        # one vehicle: one scalar draw, as before paths existed (the same stream position)
        draws = rng.standard_normal() if m == 1 else rng.standard_normal(m)
        vehicle_speeds = np.clip(
            d.vehicle_speed_mean + d.vehicle_speed_std * np.asarray(draws, dtype=np.float64),
            self.vehicle.min_speed,
            self.vehicle.max_speed,
        )
        offsets = (np.arange(n) - 0.5 * (n - 1)) * d.pedestrian_spacing
        x = d.pedestrian_x_mean + offsets + d.pedestrian_x_std * rng.standard_normal(n)
        distance = np.maximum(
            d.pedestrian_distance_mean + d.pedestrian_distance_std * rng.standard_normal(n),
            d.pedestrian_distance_min,
        )
        speed = np.clip(
            d.pedestrian_speed_mean + d.pedestrian_speed_std * rng.standard_normal(n),
            0.0,
            self.pedestrian.max_speed,
        )
        intent = rng.random(n) < d.intent_probability
        low = np.where(intent, d.intention_with_intent[0], d.intention_without_intent[0])
        high = np.where(intent, d.intention_with_intent[1], d.intention_without_intent[1])
        intention = low + (high - low) * rng.random(n)
        constant_speed = rng.random(n) < d.constant_speed_probability  # drawn last: see README
        if d.intention_noise_std > 0.0:  # after the others: noise-free episodes keep their draws
            noise = d.intention_noise_std * rng.standard_normal(n)
            intention = np.clip(intention + noise, 0.0, 1.0)
        heading = np.ones(n)  # +1: starts at y < 0 and crosses towards +y
        if d.opposite_side_share > 0.0 or d.flow_depth_spacing > 0.0:
            heading, distance = flows(n, distance, d)
        vehicles = np.zeros((m, 3))
        vehicles[:, 0] = d.vehicle_x
        vehicles[:, 1] = vehicle_speeds
        centreline = self.zones.centreline  # the crossing's frame: identity in today's scene
        return InitialState(
            vehicles=vehicles,
            positions=centreline.world_coordinates(np.column_stack([x, -heading * distance])),
            velocities=centreline.world_velocities(
                np.column_stack([np.zeros(n), heading * speed])
            ),
            desired_speeds=speed,
            crossing_intent=intent,
            intentions=intention,
            goals=centreline.world_coordinates(np.column_stack([x, heading * distance])),
            constant_speed=constant_speed,
        )


def flows(
    n: int, distance: NDArray[np.float64], d: InitialStateDistribution
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per seat the crossing direction (+1 / -1) and the distance from the road [m].

    Seat ``k`` starts on the far side when ``floor((k + 1) s) > floor(k s)`` for the share
    ``s = opposite_side_share`` (evenly interleaved); the ``j``-th seat of a side starts
    ``j * flow_depth_spacing`` farther away than its drawn distance.
    """
    k = np.arange(n)
    share = d.opposite_side_share
    far = np.floor((k + 1) * share) > np.floor(k * share)
    rank = np.where(far, np.cumsum(far) - 1, np.cumsum(~far) - 1)
    return np.where(far, -1.0, 1.0), distance + rank * d.flow_depth_spacing
