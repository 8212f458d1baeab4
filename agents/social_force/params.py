"""Parameters of the multi-state social force model, with units and sources."""

from __future__ import annotations

from dataclasses import dataclass

from negotiation.validation import (
    require_interval,
    require_non_negative,
    require_ordered,
    require_positive,
)


@dataclass(frozen=True, slots=True)
class SocialForceParams:
    """Parameters of the multi-state social force model.

    Forces from Yang et al. are given there in newtons and are divided by
    ``mass`` here; every force below is therefore an acceleration [m/s^2].

    Attributes:
        mass: body mass [kg]; Yang et al. 2020.
        radius: body radius [m]; Yang et al. 2020.
        destination_gain: gain ``k`` of Yang's destination force
            ``k (v_d - v)`` [N s/m = kg/s]; relaxation time ``mass / k`` [s].
        destination_softening: length ``sigma_d`` in Yang's desired velocity
            ``v_d = v0 (g - x) / sqrt(|g - x|^2 + sigma_d^2)`` [m], which slows
            the pedestrian smoothly to a stop at its destination.
        desired_speed_mean, desired_speed_std: normal distribution of the
            desired speed ``v0`` [m/s]; Yang et al. 2020.
        desired_speed_min, desired_speed_max: truncation of that distribution
            [m/s]; our choice, mean -/+ 4 std.
        max_speed: speed cap ``v_max`` [m/s]; Yang et al. 2020.
        max_accel: acceleration cap ``a_max`` [m/s^2]; Yang et al. 2020.
        ped_strength: ``V0`` of the pedestrian potential ``V0 exp(-b/sigma)``
            [m^2/s^2]; Helbing & Molnár 1995.
        ped_range: ``sigma`` of that potential [m]; Helbing & Molnár 1995.
        ellipse_step_time: ``dt`` of Helbing's elliptical potential, whose
            semi-minor axis ``b`` accounts for the other's step ``v_beta dt``
            [s]; Helbing & Molnár 1995 use 2 s. ``0`` gives the circular
            potential ``b = |r|``.
        fov_deg: full angle of the field of view ``2 phi`` [deg]; Helbing &
            Molnár 1995. Applied to pedestrian-pedestrian forces only, judged
            on the direction to the other pedestrian.
        fov_weight_outside: weight ``c`` of forces from outside the field of
            view [-]; Helbing & Molnár 1995.
        vehicle_strength: amplitude of Yang's vehicle repulsion
            ``A exp(-B (d - d_margin - R))`` [N].
        vehicle_range: decay ``B`` of that repulsion [1/m].
        vehicle_margin: ``d_margin`` of that repulsion [m]; Yang's ``le``.
        gap_mean, gap_std: normal distribution of the accepted time gap [s];
            Yang et al. 2020.
        gap_min, gap_max: truncation of that distribution [s]; our choice:
            below 1 s crossing in front of a moving car is no longer gap
            acceptance, above 10 s no critical gap is reported.
        road_width: width of the road, centred on ``y = 0`` [m]; Varga's public
            crossing simulator.
        near_zone_depth: depth of the near zone beside the road [m].
        kerb_offset: distance of the waiting point from the road edge [m];
            Yang's code waits 0.5 m before the road.
        arrival_tolerance: lateral distance to the waiting point at which
            ``APPROACH`` becomes ``WAIT`` [m]; Yang's code uses 0.5 m.
        hurry_when_threatened: Yang's rule: while crossing, if the vehicle's
            time to reach the pedestrian is positive and shorter than the time
            to clear the lane, the desired speed becomes remaining distance /
            TTC (capped at ``max_speed``).
        reacts_to_yield: whether a YIELD signal of the vehicle scales the
            accepted gap by ``yield_gap_factor``; off in Yang's model.
        yield_gap_factor: that factor [-]; our choice.

    """

    mass: float = 80.0  # [kg] Yang et al. 2020
    radius: float = 0.27  # [m] Yang et al. 2020
    destination_gain: float = 300.0  # [N s/m] Yang et al. 2020, k; tau = 80/300 = 0.27 s
    destination_softening: float = 1.0  # [m] Yang's code, des_sigma
    desired_speed_mean: float = 1.4  # [m/s] Yang et al. 2020, v0 ~ N(1.4, 0.2)
    desired_speed_std: float = 0.2  # [m/s] Yang et al. 2020
    desired_speed_min: float = 0.6  # [m/s] our choice: mean - 4 std
    desired_speed_max: float = 2.2  # [m/s] our choice: mean + 4 std
    max_speed: float = 2.5  # [m/s] Yang et al. 2020
    max_accel: float = 5.0  # [m/s^2] Yang et al. 2020
    ped_strength: float = 2.1  # [m^2/s^2] Helbing & Molnar 1995, V0
    ped_range: float = 0.3  # [m] Helbing & Molnar 1995, sigma
    ellipse_step_time: float = 2.0  # [s] Helbing & Molnar 1995, dt of the ellipse
    fov_deg: float = 200.0  # [deg] Helbing & Molnar 1995, 2 phi
    fov_weight_outside: float = 0.5  # [-] Helbing & Molnar 1995, c
    vehicle_strength: float = 200.0  # [N] Yang et al. 2020
    vehicle_range: float = 2.6  # [1/m] Yang et al. 2020
    vehicle_margin: float = 0.2  # [m] Yang et al. 2020 (le)
    gap_mean: float = 4.0  # [s] Yang et al. 2020, threshold ~ N(4.0, 2.5)
    gap_std: float = 2.5  # [s] Yang et al. 2020
    gap_min: float = 1.0  # [s] our choice (truncation)
    gap_max: float = 10.0  # [s] our choice (truncation)
    road_width: float = 3.0  # [m] Varga's public crossing simulator
    near_zone_depth: float = 2.0  # [m] our choice, matches negotiation.zones
    kerb_offset: float = 0.5  # [m] Yang's code, y_wait = -0.5 m before the road
    arrival_tolerance: float = 0.5  # [m] Yang's code, reachPoint
    hurry_when_threatened: bool = True  # Yang et al. 2020, TTC rule
    reacts_to_yield: bool = False  # our extension, off = Yang's model
    yield_gap_factor: float = 0.5  # [-] our choice

    def __post_init__(self) -> None:
        require_positive("SocialForceParams.mass", self.mass, "kg")
        require_interval("SocialForceParams.radius", self.radius, 0.0, 2.0, low_open=True, unit="m")
        require_positive("SocialForceParams.destination_gain", self.destination_gain, "N s/m")
        require_positive("SocialForceParams.destination_softening", self.destination_softening, "m")
        require_positive("SocialForceParams.max_speed", self.max_speed, "m/s")
        require_positive("SocialForceParams.max_accel", self.max_accel, "m/s^2")
        require_positive("SocialForceParams.desired_speed_min", self.desired_speed_min, "m/s")
        # Not tied to max_speed: a desired speed above the cap is simply capped.
        require_positive("SocialForceParams.desired_speed_max", self.desired_speed_max, "m/s")
        require_ordered(
            "SocialForceParams.desired_speed_min", self.desired_speed_min,
            "desired_speed_max", self.desired_speed_max, "m/s",
        )
        require_interval(
            "SocialForceParams.desired_speed_mean", self.desired_speed_mean,
            self.desired_speed_min, self.desired_speed_max,
            unit="m/s, between desired_speed_min and desired_speed_max",
        )
        require_non_negative("SocialForceParams.desired_speed_std", self.desired_speed_std, "m/s")
        require_non_negative("SocialForceParams.ped_strength", self.ped_strength, "m^2/s^2")
        require_positive("SocialForceParams.ped_range", self.ped_range, "m")
        require_interval(
            "SocialForceParams.ellipse_step_time", self.ellipse_step_time, 0.0, 10.0, unit="s"
        )
        require_interval(
            "SocialForceParams.fov_deg", self.fov_deg, 0.0, 360.0, low_open=True, unit="deg"
        )
        require_interval("SocialForceParams.fov_weight_outside", self.fov_weight_outside, 0.0, 1.0)
        require_non_negative("SocialForceParams.vehicle_strength", self.vehicle_strength, "N")
        require_positive("SocialForceParams.vehicle_range", self.vehicle_range, "1/m")
        require_interval(
            "SocialForceParams.vehicle_margin", self.vehicle_margin, 0.0, 5.0, unit="m"
        )
        require_positive("SocialForceParams.gap_min", self.gap_min, "s")
        require_positive("SocialForceParams.gap_max", self.gap_max, "s")
        require_ordered("SocialForceParams.gap_min", self.gap_min, "gap_max", self.gap_max, "s")
        require_interval(
            "SocialForceParams.gap_mean", self.gap_mean, self.gap_min, self.gap_max,
            unit="s, between gap_min and gap_max",
        )
        require_non_negative("SocialForceParams.gap_std", self.gap_std, "s")
        require_positive("SocialForceParams.road_width", self.road_width, "m")
        require_positive("SocialForceParams.near_zone_depth", self.near_zone_depth, "m")
        require_interval(
            "SocialForceParams.kerb_offset", self.kerb_offset, 0.0, self.near_zone_depth,
            high_open=True, unit="m, the waiting point must lie in the near zone",
        )
        require_positive("SocialForceParams.arrival_tolerance", self.arrival_tolerance, "m")
        require_interval(
            "SocialForceParams.yield_gap_factor", self.yield_gap_factor, 0.0, 1.0,
            low_open=True, unit="-",
        )

    @property
    def relaxation_time(self) -> float:
        """Relaxation time ``tau = mass / destination_gain`` of the driving force [s]."""
        return self.mass / self.destination_gain

    @property
    def road_half_width(self) -> float:
        """Distance from the road centre to the kerb [m]."""
        return 0.5 * self.road_width

    @property
    def wait_distance(self) -> float:
        """Distance from the road centre to the waiting point [m]."""
        return 0.5 * self.road_width + self.kerb_offset
