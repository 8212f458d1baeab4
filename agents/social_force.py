"""Multi-state social force model (SFM) of pedestrians crossing in front of one vehicle.

Forces follow Helbing & Molnár, "Social force model for pedestrian dynamics",
Phys. Rev. E 51, 4282 (1995); the crossing decision, the vehicle repulsion and
the destination force follow D. Yang, K. Redmill, Ü. Özgüner, "A Multi-State
Social Force Based Framework for Vehicle-Pedestrian Interactions in
Uncontrolled Pedestrian Crossing Scenarios", IEEE IV 2020, pp. 1807-1812
(public code: dongfang-steven-yang/vpi-crossing). This module is pure: it has
no dependency on the environment, never draws random numbers except from a
``numpy.random.Generator`` passed in, and never mutates its inputs.

Geometry (SI units throughout: m, s, m/s, m/s^2):

* The vehicle drives along +x on ``y = 0``; its footprint is the rectangle
  ``[x_veh - L/2, x_veh + L/2] x [-W/2, W/2]``.
* The road is ``|y| <= road_width / 2``, the near zone the band of depth
  ``near_zone_depth`` beside it, the safe zone beyond.
* A pedestrian crosses towards its goal on the far side of the road. The
  crossing direction is ``+y`` if the goal's ``y >= 0`` (the usual case:
  start at negative ``y``), else ``-y``.

Crossing states (Yang et al. 2020, Sec. III):

* ``APPROACH``: walk to the waiting point at the kerb, ``kerb_offset`` before
  the road edge, at the goal's ``x``; reached within ``arrival_tolerance``.
* ``WAIT``: stand at the waiting point. With crossing intent, go to ``CROSS``
  when the vehicle's time gap exceeds the pedestrian's threshold or the vehicle
  has passed, and the vehicle does not block the way. Without intent the
  pedestrian waits in the near zone forever (the paper's deadlock case).
* ``CROSS``: walk to the goal; hurry when the vehicle would arrive before the
  lane is cleared (Yang's TTC rule). Go to ``FINISH`` once the body has cleared
  the far edge of the road.
* ``FINISH``: walk on to the goal.

Choices beyond the sources (see ``SocialForceParams`` for every number):

* The vehicle repels in every state (Yang's code only while crossing); at the
  kerb it merely nudges a waiting pedestrian by a few centimetres.
* The field of view weights pedestrian-pedestrian forces only and is judged
  on the direction to the other pedestrian (Helbing's test uses the force
  direction; the two coincide for the circular potential).
* Exactly degenerate pairs (on top of each other, or on the other's step
  segment of the elliptical potential) get a finite force along a safe
  direction, so no input yields NaN or inf.

One step (``sfm_step``) first updates the crossing states from the current
positions and vehicle, then computes the accelerations with the new states and
integrates with semi-implicit Euler: ``v' = v + a dt``, ``x' = x + v' dt``, with
``|a| <= a_max`` and ``|v'| <= v_max``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from negotiation.validation import (
    require_finite,
    require_interval,
    require_non_negative,
    require_ordered,
    require_positive,
)

__all__ = [
    "CrossingState",
    "SfmState",
    "SocialForceParams",
    "VehicleSnapshot",
    "destinations",
    "initial_state",
    "pedestrian_repulsion",
    "predict_positions",
    "sample_pedestrians",
    "sfm_step",
    "social_forces",
    "update_states",
    "vectorised_step",
    "vehicle_repulsion",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

# Pairs with (2b)^2 = (|r| + |r - y|)^2 - |y|^2 at or below this [m^2] count as
# degenerate: the pedestrian sits on the segment between the foci of the other's
# ellipse (or on top of a standing one), where grad b has no direction; there a
# one-sided limit is used instead (see _degenerate_gradient).
_DEGENERATE_BB2 = 1e-12
# The same for the circular potential, on |r| [m].
_DEGENERATE_DIST = 5e-7
# Floor on d1 * d2 [m^2] in that limit, which grows without bound at the foci.
_FOCUS_FLOOR_M2 = 1e-4
# Smallest squared distance treated as non-zero [m^2] when normalising vectors.
_TINY = 1e-300

# Plain-int copies of the CrossingState values: numpy converts IntEnum members slowly.
_APPROACH = 0
_WAIT = 1
_CROSS = 2
_FINISH = 3

_VECDOT = getattr(np, "vecdot", None)  # numpy >= 2.0


def _rowdot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise dot product ``sum_j a[i, j] b[i, j]``, shape ``(N,)``."""
    if _VECDOT is not None:
        result: FloatArray = _VECDOT(a, b)
        return result
    return np.einsum("ij,ij->i", a, b)


class CrossingState(IntEnum):
    """Crossing state of a pedestrian (Yang et al. 2020, Sec. III)."""

    APPROACH = 0
    WAIT = 1
    CROSS = 2
    FINISH = 3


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


@dataclass(frozen=True, slots=True)
class VehicleSnapshot:
    """The vehicle as the pedestrians see it at one instant.

    Attributes:
        x: position of the footprint's centre along the road [m] (``y = 0``).
        v: speed along +x [m/s].
        length: footprint length along x [m].
        width: footprint width along y [m].

    """

    x: float
    v: float
    length: float = 4.5  # [m] a mid-size passenger car
    width: float = 1.8  # [m]

    def __post_init__(self) -> None:
        require_finite("VehicleSnapshot.x", self.x, "m")
        require_finite("VehicleSnapshot.v", self.v, "m/s")
        require_positive("VehicleSnapshot.length", self.length, "m")
        require_positive("VehicleSnapshot.width", self.width, "m")


@dataclass(frozen=True, slots=True)
class SfmState:
    """State of N pedestrians; treat every array as read-only.

    Build it with ``initial_state`` (which checks shapes); ``sfm_step`` trusts it.

    Attributes:
        positions: ``(N, 2)`` positions ``(x, y)`` [m].
        velocities: ``(N, 2)`` velocities [m/s].
        crossing_states: ``(N,)`` ``CrossingState`` values, int64.
        goals: ``(N, 2)`` goals on the far side of the road [m].
        desired_speeds: ``(N,)`` desired speeds ``v0`` [m/s].
        gap_thresholds: ``(N,)`` accepted time gaps [s].
        intent: ``(N,)`` whether each pedestrian intends to cross, bool.

    """

    positions: FloatArray
    velocities: FloatArray
    crossing_states: IntArray
    goals: FloatArray
    desired_speeds: FloatArray
    gap_thresholds: FloatArray
    intent: BoolArray

    @property
    def n(self) -> int:
        """Number of pedestrians."""
        return int(self.positions.shape[0])


# ---------------------------------------------------------------------------
# Sampling and construction
# ---------------------------------------------------------------------------


def _truncated_normal(
    rng: np.random.Generator, n: int, mean: float, std: float, low: float, high: float
) -> FloatArray:
    """Draw ``n`` values of ``N(mean, std)`` truncated to ``[low, high]`` by rejection."""
    values = rng.normal(mean, std, size=n) if std > 0.0 else np.full(n, mean)
    for _ in range(1000):
        bad = (values < low) | (values > high)
        count = int(np.count_nonzero(bad))
        if count == 0:
            return values
        values[bad] = rng.normal(mean, std, size=count)
    # Only reachable when [low, high] holds a negligible probability mass.
    return np.clip(values, low, high)


def sample_pedestrians(
    rng: np.random.Generator, n: int, params: SocialForceParams | None = None
) -> tuple[FloatArray, FloatArray]:
    """Draw per-pedestrian desired speeds and accepted time gaps.

    Both are truncated normals (rejection sampling, so the shape inside the
    range is the normal's): desired speed ``N(desired_speed_mean,
    desired_speed_std)`` on ``[desired_speed_min, desired_speed_max]`` and gap
    threshold ``N(gap_mean, gap_std)`` on ``[gap_min, gap_max]`` (Yang et al.
    2020, truncation our choice).

    Args:
        rng: the generator to draw from (the caller owns the seed).
        n: number of pedestrians, ``>= 0``.
        params: model parameters; defaults to ``SocialForceParams()``.

    Returns:
        ``(desired_speeds [m/s], gap_thresholds [s])``, each of shape ``(n,)``.

    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n!r}")
    p = SocialForceParams() if params is None else params
    speeds = _truncated_normal(
        rng, n, p.desired_speed_mean, p.desired_speed_std, p.desired_speed_min, p.desired_speed_max
    )
    gaps = _truncated_normal(rng, n, p.gap_mean, p.gap_std, p.gap_min, p.gap_max)
    return speeds, gaps


def _directions(goals_y: FloatArray) -> FloatArray:
    """Crossing direction per pedestrian: ``+1`` towards +y, ``-1`` towards -y; shape ``(N,)``."""
    return np.where(goals_y >= 0.0, 1.0, -1.0)


def initial_state(
    positions: ArrayLike,
    goals: ArrayLike,
    intent: ArrayLike,
    desired_speeds: ArrayLike,
    gap_thresholds: ArrayLike,
    params: SocialForceParams | None = None,
    velocities: ArrayLike | None = None,
    crossing_states: ArrayLike | None = None,
) -> SfmState:
    """Build a checked ``SfmState``, inferring crossing states from positions.

    Without ``crossing_states``: a pedestrian still before its near-side road
    edge is ``APPROACH``, one on the road ``CROSS``, one whose body has cleared
    the far edge ``FINISH``. (An ``APPROACH`` pedestrian already between the
    waiting point and the kerb steps back to the waiting point.)

    Args:
        positions: ``(N, 2)`` [m].
        goals: ``(N, 2)`` [m], on the far side of the road.
        intent: ``(N,)`` bool, crossing intent.
        desired_speeds: ``(N,)`` [m/s], all ``> 0``.
        gap_thresholds: ``(N,)`` [s].
        params: model parameters; defaults to ``SocialForceParams()``.
        velocities: ``(N, 2)`` [m/s]; zeros if omitted.
        crossing_states: ``(N,)`` ``CrossingState`` values; inferred if omitted.

    Returns:
        The state, with freshly copied float64 / int64 / bool arrays.

    """
    p = SocialForceParams() if params is None else params
    pos = np.array(positions, dtype=np.float64).reshape(-1, 2)
    n = pos.shape[0]
    gl = np.array(goals, dtype=np.float64).reshape(-1, 2)
    vel = (
        np.zeros((n, 2)) if velocities is None else np.array(velocities, dtype=np.float64)
    ).reshape(-1, 2)
    its = np.array(intent, dtype=np.bool_).reshape(-1)
    v0 = np.array(desired_speeds, dtype=np.float64).reshape(-1)
    thr = np.array(gap_thresholds, dtype=np.float64).reshape(-1)
    for name, arr in (
        ("goals", gl),
        ("velocities", vel),
        ("intent", its),
        ("desired_speeds", v0),
        ("gap_thresholds", thr),
    ):
        if arr.shape[0] != n:
            raise ValueError(f"{name} must hold {n} pedestrians like positions, got {arr.shape}")
    for name, arr in (
        ("positions", pos),
        ("goals", gl),
        ("velocities", vel),
        ("gap_thresholds", thr),
    ):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got {arr!r}")
    if not np.all(np.isfinite(v0) & (v0 > 0.0)):
        raise ValueError(f"desired_speeds must be finite and > 0 m/s, got {v0!r}")
    if crossing_states is None:
        lateral = _directions(gl[:, 1]) * pos[:, 1]
        states = np.where(
            lateral < -p.road_half_width,
            CrossingState.APPROACH,
            np.where(
                lateral < p.road_half_width + p.radius, CrossingState.CROSS, CrossingState.FINISH
            ),
        ).astype(np.int64)
    else:
        states = np.array(crossing_states, dtype=np.int64).reshape(-1)
        if states.shape[0] != n:
            raise ValueError(f"crossing_states must hold {n} pedestrians, got {states.shape}")
        if np.any((states < CrossingState.APPROACH) | (states > CrossingState.FINISH)):
            raise ValueError(f"crossing_states must be CrossingState values 0..3, got {states!r}")
    return SfmState(pos, vel, states, gl, v0, thr, its)


# ---------------------------------------------------------------------------
# Forces
# ---------------------------------------------------------------------------


def destinations(
    goals: FloatArray, crossing_states: IntArray, params: SocialForceParams
) -> FloatArray:
    """Return the current destination of each pedestrian.

    ``APPROACH`` and ``WAIT`` head for the waiting point at the near-side kerb,
    ``(goal_x, -direction * wait_distance)``; ``CROSS`` and ``FINISH`` for the goal
    (Yang et al. 2020, Sec. III).

    Args:
        goals: ``(N, 2)`` [m].
        crossing_states: ``(N,)`` ``CrossingState`` values.
        params: model parameters.

    Returns:
        ``(N, 2)`` destinations [m].

    """
    gy = goals[:, 1]
    dest = goals.copy()
    dest[:, 1] = np.where(crossing_states >= _CROSS, gy, _directions(gy) * -params.wait_distance)
    return dest


def _driving(
    px: FloatArray,
    py: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    states: IntArray,
    gx: FloatArray,
    gy: FloatArray,
    sgn: FloatArray,
    v0: FloatArray,
    veh_x: float,
    veh_v: float,
    veh_length: float,
    p: SocialForceParams,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Destination force ``(ax, ay)`` [m/s^2] and the vector to the destination ``(ex, ey)`` [m].

    Returns:
        ``(ax, ay, ex, ey, dist2)``, each ``(N,)``; ``dist2 = ex^2 + ey^2`` [m^2].

    """
    ex = gx - px
    ey = np.where(states >= _CROSS, gy, sgn * -p.wait_distance) - py
    dist2 = ex * ex + ey * ey
    if p.hurry_when_threatened and veh_v > 0.0:
        # Yang et al. 2020: if 0 < TTC < time to clear the lane, v0 = remaining distance / TTC,
        # with TTC = (x_ped - R - x_front) / v_veh and the lane cleared at |y| = W/2 + R.
        d_lon = px - (p.radius + (veh_x + 0.5 * veh_length))
        ahead = (d_lon > 0.0) & (states == _CROSS)
        if ahead.any():
            d_rem = (p.road_half_width + p.radius) - sgn * py
            hurry = ahead & (d_lon * v0 < d_rem * veh_v)
            if hurry.any():
                safe_lon = np.where(hurry, d_lon, 1.0)
                v0 = np.where(hurry, np.minimum(d_rem * veh_v / safe_lon, p.max_speed), v0)
    # Yang et al. 2020: v_d = v0 (g - x) / sqrt(|g - x|^2 + sigma_d^2), f = k (v_d - v) / m.
    fac = v0 / np.sqrt(dist2 + p.destination_softening**2)
    gain = p.destination_gain / p.mass
    ax = (fac * ex - vx) * gain
    ay = (fac * ey - vy) * gain
    return ax, ay, ex, ey, dist2


def _pair_repulsion(
    px: FloatArray,
    py: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    ex: FloatArray,
    ey: FloatArray,
    dist2: FloatArray,
    p: SocialForceParams,
) -> tuple[FloatArray, FloatArray]:
    """Sum the pedestrian-pedestrian repulsion on each pedestrian.

    ``(ex, ey)`` is the (not normalised) desired direction and ``dist2`` its
    squared length, for the field of view.

    Returns:
        ``(ax, ay)``, each ``(N,)`` [m/s^2].

    """
    n = px.shape[0]
    if n < 2 or p.ped_strength == 0.0:
        return np.zeros(n), np.zeros(n)
    diag = slice(None, None, n + 1)  # the diagonal of a flattened (n, n) array
    # Pairs: row alpha feels the force, column beta causes it; r = x_alpha - x_beta.
    rx = px[:, None] - px
    ry = py[:, None] - py
    d1 = rx * rx
    d1 += ry * ry
    np.sqrt(d1, out=d1)
    outside = _outside_view(rx, ry, d1, ex, ey, dist2, p)
    weight_out = p.fov_weight_outside
    step = p.ellipse_step_time
    if step == 0.0:
        # Circular potential b = |r| (Helbing & Molnar 1995 with dt = 0):
        # f = (V0/sigma) exp(-|r|/sigma) r/|r|.
        d1.flat[diag] = np.inf
        if d1.min() > _DEGENERATE_DIST:
            t = d1 * (-1.0 / p.ped_range)
            np.exp(t, out=t)  # 0 on the diagonal
            if outside is not None:
                t = np.where(outside, weight_out * t, t)
            t /= d1
            scale = p.ped_strength / p.ped_range
            return scale * _rowdot(t, rx), scale * _rowdot(t, ry)
        d1.flat[diag] = 0.0
        yx = yy = np.zeros(n)
        qx, qy, d2 = rx, ry, d1
        s = 2.0 * d1
        bb2 = s * s
    else:
        # Helbing & Molnar 1995, eq. (4): 2b = sqrt((|r| + |r - y|)^2 - |y|^2), y = v_beta dt.
        yx = vx * step
        yy = vy * step
        qx = rx - yx
        qy = ry - yy
        d2 = qx * qx
        d2 += qy * qy
        np.sqrt(d2, out=d2)
        s = d1 + d2
        bb2 = s * s
        bb2 -= yx * yx + yy * yy
    bb2.flat[diag] = 1.0
    # Helbing & Molnar 1995, eq. (3): f = -grad V(b) = (V0/sigma) exp(-b/sigma) grad b, with
    # grad b = s / (4 b) (u1 + u2), s = |r| + |r - y|, u1 = r/|r|, u2 = (r - y)/|r - y|;
    # so f = (V0 / (2 sigma)) t (u1 + u2), t = exp(-b/sigma) s / (2b).
    scale = 0.5 * p.ped_strength / p.ped_range
    if step > 0.0 and bb2.min() > _DEGENERATE_BB2:
        d1.flat[diag] = 1.0
        d2.flat[diag] = 1.0
        bb = np.sqrt(bb2)
        t = bb * (-0.5 / p.ped_range)
        np.exp(t, out=t)
        t *= s
        t /= bb
        if outside is not None:
            t = np.where(outside, weight_out * t, t)
        t.flat[diag] = 0.0
        w1 = t / d1
        w2 = t / d2
        return (
            scale * (_rowdot(w1, rx) + _rowdot(w2, qx)),
            scale * (_rowdot(w1, ry) + _rowdot(w2, qy)),
        )
    fx, fy = _pair_terms_robust(rx, ry, qx, qy, d1, d2, s, bb2, yx, yy, p)
    if outside is not None:
        fx = np.where(outside, weight_out * fx, fx)
        fy = np.where(outside, weight_out * fy, fy)
    fx.flat[diag] = 0.0
    fy.flat[diag] = 0.0
    return scale * fx.sum(axis=1), scale * fy.sum(axis=1)


def _outside_view(
    rx: FloatArray,
    ry: FloatArray,
    d1: FloatArray,
    ex: FloatArray,
    ey: FloatArray,
    dist2: FloatArray,
    p: SocialForceParams,
) -> BoolArray | None:
    """Pairs whose beta is outside alpha's field of view, ``(N, N)`` bool; None if ``c = 1``.

    Helbing & Molnar 1995, eq. (8): weight 1 if ``e . (-f) >= |f| cos(phi)``, else ``c``.
    We judge the direction to beta, ``-r``, instead of the force's: identical for
    the circular potential, and what the field of view means for the elliptical
    one. With ``e`` not normalised: beta is in view iff ``e . r <= -cos(phi) |e| |r|``.
    """
    if p.fov_weight_outside == 1.0:
        return None
    er = rx * ex[:, None]
    er += ry * ey[:, None]
    limit = d1 * (-math.cos(math.radians(0.5 * p.fov_deg)) * np.sqrt(dist2))[:, None]
    outside: BoolArray = er > limit
    return outside


def _pair_terms_robust(
    rx: FloatArray,
    ry: FloatArray,
    qx: FloatArray,
    qy: FloatArray,
    d1: FloatArray,
    d2: FloatArray,
    s: FloatArray,
    bb2: FloatArray,
    yx: FloatArray,
    yy: FloatArray,
    p: SocialForceParams,
) -> tuple[FloatArray, FloatArray]:
    """Per-pair ``t (u1 + u2)`` (see ``_pair_repulsion``), safe on degenerate pairs.

    A pair is degenerate when ``(2b)^2 <= _DEGENERATE_BB2``: alpha lies on the
    segment from beta to ``beta + y`` (``b = 0``), where grad b has no
    direction. With beta moving we take the one-sided limit from alpha's side
    of the segment, ``|grad b| = |y| / (2 sqrt(d1 d2))`` perpendicular to ``y``
    (``d1 d2`` floored, as it vanishes at the foci); exactly on the line, the
    side that lets both keep right. With beta standing, alpha is on top of
    beta: ``|grad b| = 1`` along x, ``+x`` if alpha's index is the larger.
    The caller has set the diagonal of ``bb2`` to 1; it stays finite here.
    """
    n = rx.shape[0]
    degenerate = bb2 <= _DEGENERATE_BB2
    bb = np.sqrt(np.where(degenerate, 1.0, bb2))
    inv1 = 1.0 / np.where(d1 > 0.0, d1, 1.0)
    inv2 = 1.0 / np.where(d2 > 0.0, d2, 1.0)
    t = np.exp(bb * (-0.5 / p.ped_range)) * s / bb
    fx = t * (rx * inv1 + qx * inv2)
    fy = t * (ry * inv1 + qy * inv2)
    if not degenerate.any():
        return fx, fy
    # f = (V0/sigma) |grad b| n = (V0 / (2 sigma)) (2 |grad b|) n, as b = 0.
    length2 = np.broadcast_to(yx * yx + yy * yy, rx.shape)
    moving = length2 > 0.0
    inv_len = 1.0 / np.sqrt(np.where(moving, length2, 1.0))
    cross = yx * ry - yy * rx  # > 0: alpha is on the left of beta's step
    side = np.where(cross >= 0.0, 1.0, -1.0)
    twice_grad = np.sqrt(length2) / np.sqrt(np.maximum(d1 * d2, _FOCUS_FLOOR_M2))
    # Perpendicular to y, to its left: (-y_y, y_x) / |y|.
    fall_x = side * (-yy * inv_len) * twice_grad
    fall_y = side * (yx * inv_len) * twice_grad
    index = np.arange(n)
    on_top_x = np.where(index[:, None] > index, 2.0, -2.0)
    fall_x = np.where(moving, fall_x, on_top_x)
    fall_y = np.where(moving, fall_y, 0.0)
    return np.where(degenerate, fall_x, fx), np.where(degenerate, fall_y, fy)


def _vehicle_force(
    px: FloatArray,
    py: FloatArray,
    sgn: FloatArray,
    veh_x: float,
    veh_length: float,
    veh_width: float,
    p: SocialForceParams,
) -> tuple[FloatArray, FloatArray]:
    """Vehicle repulsion ``(ax, ay)``, each ``(N,)`` [m/s^2]."""
    if p.vehicle_strength == 0.0:
        return np.zeros_like(px), np.zeros_like(px)
    dx = px - veh_x
    cx = np.abs(dx)
    cx -= 0.5 * veh_length
    np.maximum(cx, 0.0, out=cx)
    cy = np.abs(py)
    cy -= 0.5 * veh_width
    np.maximum(cy, 0.0, out=cy)
    d = cx * cx
    d += cy * cy
    np.sqrt(d, out=d)  # distance to the nearest point of the rectangle
    # Yang et al. 2020: f = A exp(-B (d - d_margin - R)) n, divided by the mass.
    mag = d * -p.vehicle_range
    mag += _vehicle_log_amplitude(p)
    np.exp(mag, out=mag)
    if d.min() > 0.0:
        mag /= d
        return mag * np.copysign(cx, dx), mag * np.copysign(cy, py)
    # On or inside the footprint: push away from the centre; at the centre,
    # back towards the pedestrian's own side of the road.
    inside = d <= 0.0
    ux = np.where(inside, dx, np.copysign(cx, dx))
    uy = np.where(inside, py, np.copysign(cy, py))
    uy = np.where(inside & (ux == 0.0) & (uy == 0.0), -sgn, uy)
    mag /= np.sqrt(ux * ux + uy * uy)
    return mag * ux, mag * uy


def _vehicle_log_amplitude(p: SocialForceParams) -> float:
    """``B (d_margin + R) + ln(A / m)``, so that the repulsion is ``exp(c - B d)`` [-]."""
    return p.vehicle_range * (p.vehicle_margin + p.radius) + math.log(p.vehicle_strength / p.mass)


def _accelerations(
    px: FloatArray,
    py: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    states: IntArray,
    gx: FloatArray,
    gy: FloatArray,
    sgn: FloatArray,
    v0: FloatArray,
    veh_x: float,
    veh_v: float,
    veh_length: float,
    veh_width: float,
    p: SocialForceParams,
) -> tuple[FloatArray, FloatArray]:
    """Total uncapped acceleration ``(ax, ay)``, each ``(N,)`` [m/s^2]."""
    ax, ay, ex, ey, dist2 = _driving(
        px, py, vx, vy, states, gx, gy, sgn, v0, veh_x, veh_v, veh_length, p
    )
    if px.shape[0] > 1:
        bx, by = _pair_repulsion(px, py, vx, vy, ex, ey, dist2, p)
        ax += bx
        ay += by
    cx, cy = _vehicle_force(px, py, sgn, veh_x, veh_length, veh_width, p)
    ax += cx
    ay += cy
    return ax, ay


def social_forces(
    positions: FloatArray,
    velocities: FloatArray,
    crossing_states: IntArray,
    goals: FloatArray,
    desired_speeds: FloatArray,
    vehicle: VehicleSnapshot,
    params: SocialForceParams,
) -> FloatArray:
    """Total social force per unit mass on each pedestrian, before the caps.

    Sum of Yang's destination force towards the state's destination (with the
    hurry rule while crossing), Helbing's pedestrian-pedestrian repulsion with
    field-of-view weighting, and Yang's vehicle repulsion. Finite for any
    finite input, including coincident pedestrians and a pedestrian at the
    vehicle's centre.

    Args:
        positions: ``(N, 2)`` [m].
        velocities: ``(N, 2)`` [m/s].
        crossing_states: ``(N,)`` ``CrossingState`` values (after ``update_states``).
        goals: ``(N, 2)`` [m].
        desired_speeds: ``(N,)`` [m/s].
        vehicle: the vehicle now.
        params: model parameters.

    Returns:
        ``(N, 2)`` accelerations [m/s^2]; ``sfm_step`` caps their norm at ``max_accel``.

    """
    gy = goals[:, 1]
    ax, ay = _accelerations(
        positions[:, 0],
        positions[:, 1],
        velocities[:, 0],
        velocities[:, 1],
        crossing_states,
        goals[:, 0],
        gy,
        _directions(gy),
        desired_speeds,
        vehicle.x,
        vehicle.v,
        vehicle.length,
        vehicle.width,
        params,
    )
    return _pairs_to_array(ax, ay)


def pedestrian_repulsion(
    positions: FloatArray,
    velocities: FloatArray,
    desired_directions: FloatArray,
    params: SocialForceParams,
) -> FloatArray:
    """Helbing & Molnár's pedestrian-pedestrian repulsion per unit mass.

    Args:
        positions: ``(N, 2)`` [m].
        velocities: ``(N, 2)`` [m/s].
        desired_directions: ``(N, 2)`` directions of desired motion, for the
            field of view; any length (zero: everything counts as in view) [-].
        params: model parameters.

    Returns:
        ``(N, 2)`` accelerations [m/s^2].

    """
    ex = desired_directions[:, 0]
    ey = desired_directions[:, 1]
    ax, ay = _pair_repulsion(
        positions[:, 0],
        positions[:, 1],
        velocities[:, 0],
        velocities[:, 1],
        ex,
        ey,
        ex * ex + ey * ey,
        params,
    )
    return _pairs_to_array(ax, ay)


def vehicle_repulsion(
    positions: FloatArray,
    goals: FloatArray,
    vehicle: VehicleSnapshot,
    params: SocialForceParams,
) -> FloatArray:
    """Yang's vehicle repulsion per unit mass, from the nearest point of the footprint.

    Args:
        positions: ``(N, 2)`` [m].
        goals: ``(N, 2)`` [m]; only their side of the road is used, to push a
            pedestrian exactly at the vehicle's centre back to its own side.
        vehicle: the vehicle now.
        params: model parameters.

    Returns:
        ``(N, 2)`` accelerations [m/s^2].

    """
    ax, ay = _vehicle_force(
        positions[:, 0],
        positions[:, 1],
        _directions(goals[:, 1]),
        vehicle.x,
        vehicle.length,
        vehicle.width,
        params,
    )
    return _pairs_to_array(ax, ay)


# ---------------------------------------------------------------------------
# Crossing decisions
# ---------------------------------------------------------------------------


def _effective_thresholds(
    gap_thresholds: FloatArray, yield_signal: ArrayLike | None, p: SocialForceParams
) -> FloatArray:
    """Gap thresholds after the optional YIELD reaction, ``(N,)`` [s]."""
    if not p.reacts_to_yield or yield_signal is None:
        return gap_thresholds
    signal = np.asarray(yield_signal, dtype=np.bool_)
    return np.where(signal, gap_thresholds * p.yield_gap_factor, gap_thresholds)


def _transition(
    px: FloatArray,
    py: FloatArray,
    states: IntArray,
    sgn: FloatArray,
    thresholds: FloatArray,
    intent: BoolArray,
    veh_x: float,
    veh_v: float,
    veh_length: float,
    p: SocialForceParams,
) -> IntArray:
    """Return the new crossing states, ``(N,)`` int64; ``thresholds`` include the yield factor."""
    r = p.radius
    lateral = sgn * py  # progress across the road: < 0 before the near-side kerb
    arrived = (states == _APPROACH) & (lateral >= -(p.wait_distance + p.arrival_tolerance))
    waiting = (states == _WAIT) | arrived
    front = veh_x + 0.5 * veh_length
    # Yang et al. 2020: go if the vehicle has passed (rear beyond the pedestrian) or the
    # front's time gap to the pedestrian exceeds the threshold. A gap above the threshold
    # implies the front is not level with the pedestrian, so "not blocked" is implied.
    passed = px < (veh_x - 0.5 * veh_length) - r
    if veh_v > 0.0:
        clear = px > thresholds * veh_v + (front + r)
    else:
        clear = px >= front + r  # standing or reversing: infinite gap unless blocked
    go = waiting & intent & (passed | clear)
    finished = (states == _CROSS) & (lateral >= p.road_half_width + r)
    # APPROACH -> WAIT (+1), WAIT -> CROSS (+1), both in one round (+2), CROSS -> FINISH (+1).
    return states + arrived + go + finished


def update_states(
    positions: FloatArray,
    crossing_states: IntArray,
    goals: FloatArray,
    gap_thresholds: FloatArray,
    intent: BoolArray,
    vehicle: VehicleSnapshot,
    params: SocialForceParams,
    yield_signal: ArrayLike | None = None,
) -> IntArray:
    """Apply one round of Yang's crossing-state transitions.

    ``APPROACH -> WAIT`` within ``arrival_tolerance`` of the waiting point;
    ``WAIT -> CROSS`` (also straight from ``APPROACH`` in the same round) with
    intent, when the vehicle does not overlap the pedestrian in x (blocked) and
    either its rear has passed the pedestrian or its front needs longer than the
    threshold to reach the pedestrian (infinite gap when ``v <= 0``);
    ``CROSS -> FINISH`` when the body has cleared the far road edge.
    Without intent a pedestrian stays in ``WAIT``. Overlaps use the body
    radius: passed means ``x_rear > x_ped + R``, the gap is
    ``(x_ped - R - x_front) / v``.

    Args:
        positions: ``(N, 2)`` [m].
        crossing_states: ``(N,)`` ``CrossingState`` values.
        goals: ``(N, 2)`` [m].
        gap_thresholds: ``(N,)`` accepted time gaps [s].
        intent: ``(N,)`` bool.
        vehicle: the vehicle now.
        params: model parameters.
        yield_signal: bool or ``(N,)`` bool, the vehicle signals YIELD (to each
            pedestrian); used only if ``params.reacts_to_yield``.

    Returns:
        ``(N,)`` int64 new crossing states.

    """
    gy = goals[:, 1]
    return _transition(
        positions[:, 0],
        positions[:, 1],
        np.asarray(crossing_states, dtype=np.int64),
        _directions(gy),
        _effective_thresholds(gap_thresholds, yield_signal, params),
        intent,
        vehicle.x,
        vehicle.v,
        vehicle.length,
        params,
    )


# ---------------------------------------------------------------------------
# Stepping and prediction
# ---------------------------------------------------------------------------


def _integrate(
    px: FloatArray,
    py: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    ax: FloatArray,
    ay: FloatArray,
    dt: float,
    p: SocialForceParams,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Semi-implicit Euler with ``|a| <= max_accel`` and ``|v| <= max_speed`` (Yang et al. 2020)."""
    a_max = p.max_accel
    norm = ax * ax
    norm += ay * ay
    np.sqrt(norm, out=norm)
    np.maximum(norm, a_max, out=norm)
    scale = (a_max * dt) / norm
    vx = vx + ax * scale
    vy = vy + ay * scale
    v_max = p.max_speed
    norm = vx * vx
    norm += vy * vy
    np.sqrt(norm, out=norm)
    np.maximum(norm, v_max, out=norm)
    scale = v_max / norm
    vx *= scale
    vy *= scale
    return px + vx * dt, py + vy * dt, vx, vy


def _step_arrays(
    px: FloatArray,
    py: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    states: IntArray,
    gx: FloatArray,
    gy: FloatArray,
    sgn: FloatArray,
    v0: FloatArray,
    thresholds: FloatArray,
    intent: BoolArray,
    veh_x: float,
    veh_v: float,
    veh_length: float,
    veh_width: float,
    p: SocialForceParams,
    dt: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, IntArray]:
    """One vectorised step on component arrays; see ``sfm_step``."""
    states = _transition(px, py, states, sgn, thresholds, intent, veh_x, veh_v, veh_length, p)
    ax, ay = _accelerations(
        px, py, vx, vy, states, gx, gy, sgn, v0, veh_x, veh_v, veh_length, veh_width, p
    )
    px, py, vx, vy = _integrate(px, py, vx, vy, ax, ay, dt, p)
    return px, py, vx, vy, states


def _pairs_to_array(x: FloatArray, y: FloatArray) -> FloatArray:
    """Stack two ``(N,)`` arrays into an ``(N, 2)`` array (faster than ``np.stack``)."""
    out = np.empty((x.shape[0], 2))
    out[:, 0] = x
    out[:, 1] = y
    return out


@functools.lru_cache(maxsize=64)
def _kernel_constants(p: SocialForceParams) -> FloatArray:
    """The parameters in the slots ``sfm_kernel.rollout`` reads, read-only."""
    from negotiation.agents import sfm_kernel  # compiles on first use (numba)

    c = np.empty(sfm_kernel.N_CONSTANTS)
    c[sfm_kernel.RADIUS] = p.radius
    c[sfm_kernel.GAIN] = p.destination_gain / p.mass
    c[sfm_kernel.SOFTENING2] = p.destination_softening**2
    c[sfm_kernel.MAX_SPEED] = p.max_speed
    c[sfm_kernel.MAX_ACCEL] = p.max_accel
    c[sfm_kernel.PED_STRENGTH] = p.ped_strength
    c[sfm_kernel.PED_RANGE] = p.ped_range
    c[sfm_kernel.ELLIPSE_STEP] = p.ellipse_step_time
    c[sfm_kernel.FOV_LIMIT] = -math.cos(math.radians(0.5 * p.fov_deg))
    c[sfm_kernel.FOV_WEIGHT] = p.fov_weight_outside
    vehicle_on = p.vehicle_strength != 0.0
    c[sfm_kernel.VEHICLE_ON] = float(vehicle_on)
    c[sfm_kernel.VEHICLE_RANGE] = p.vehicle_range
    c[sfm_kernel.VEHICLE_LOG_AMPLITUDE] = _vehicle_log_amplitude(p) if vehicle_on else 0.0
    c[sfm_kernel.WAIT_DISTANCE] = p.wait_distance
    c[sfm_kernel.ARRIVE_AT] = -(p.wait_distance + p.arrival_tolerance)
    c[sfm_kernel.FINISH_AT] = p.road_half_width + p.radius
    c[sfm_kernel.HURRY] = float(p.hurry_when_threatened)
    c[sfm_kernel.DEGENERATE_BB2] = _DEGENERATE_BB2
    c[sfm_kernel.DEGENERATE_DIST] = _DEGENERATE_DIST
    c[sfm_kernel.FOCUS_FLOOR_M2] = _FOCUS_FLOOR_M2
    c.flags.writeable = False
    return c


def _rollout(
    state: SfmState,
    vehicle: VehicleSnapshot,
    params: SocialForceParams,
    dt: float,
    horizon: int,
    yield_signal: ArrayLike | None,
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Run the compiled model: ``(positions (horizon + 1, N, 2), velocities, states)``."""
    from negotiation.agents import sfm_kernel  # compiles on first use (numba)

    n = state.positions.shape[0]
    positions = np.empty((horizon + 1, n, 2))
    velocities = np.empty((n, 2))
    states = np.empty(n, dtype=np.int64)
    sfm_kernel.rollout(
        np.asarray(state.positions, dtype=np.float64),
        np.asarray(state.velocities, dtype=np.float64),
        np.asarray(state.crossing_states, dtype=np.int64),
        np.asarray(state.goals, dtype=np.float64),
        np.asarray(state.desired_speeds, dtype=np.float64),
        np.asarray(
            _effective_thresholds(state.gap_thresholds, yield_signal, params), dtype=np.float64
        ),
        np.asarray(state.intent, dtype=np.bool_),
        vehicle.x,
        vehicle.v,
        vehicle.length,
        vehicle.width,
        _kernel_constants(params),
        dt,
        positions,
        velocities,
        states,
    )
    return positions, velocities, states


def _advanced(
    state: SfmState, positions: FloatArray, velocities: FloatArray, crossing_states: IntArray
) -> SfmState:
    """``state`` with new positions, velocities and crossing states; the rest is shared."""
    return SfmState(
        positions,
        velocities,
        crossing_states,
        state.goals,
        state.desired_speeds,
        state.gap_thresholds,
        state.intent,
    )


def sfm_step(
    state: SfmState,
    vehicle: VehicleSnapshot,
    params: SocialForceParams,
    dt: float,
    yield_signal: ArrayLike | None = None,
) -> SfmState:
    """Advance all pedestrians by one step.

    Updates the crossing states from the current positions and vehicle, then
    integrates the social forces of the new states with semi-implicit Euler
    (``|a| <= max_accel``, ``|v| <= max_speed``). Inputs are not modified.
    Runs the compiled model (``sfm_kernel``); ``vectorised_step`` is the same
    step in numpy.

    Args:
        state: pedestrians now (N of them).
        vehicle: the vehicle now.
        params: model parameters.
        dt: time step [s], ``> 0`` (Yang et al. use 0.1 s).
        yield_signal: bool or ``(N,)`` bool, the vehicle signals YIELD; used
            only if ``params.reacts_to_yield``.

    Returns:
        The pedestrians after ``dt``; goals, desired speeds, thresholds and
        intent are shared with ``state``.

    """
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0 s, got {dt!r}")
    if state.positions.shape[0] == 0:
        return state
    positions, velocities, states = _rollout(state, vehicle, params, dt, 1, yield_signal)
    return _advanced(state, positions[1], velocities, states)


def vectorised_step(
    state: SfmState,
    vehicle: VehicleSnapshot,
    params: SocialForceParams,
    dt: float,
    yield_signal: ArrayLike | None = None,
) -> SfmState:
    """``sfm_step`` in vectorised numpy: the model's reference definition, ``(N,)`` arrays."""
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0 s, got {dt!r}")
    if state.positions.shape[0] == 0:
        return state
    pos = state.positions
    vel = state.velocities
    gy = state.goals[:, 1]
    px, py, vx, vy, states = _step_arrays(
        pos[:, 0],
        pos[:, 1],
        vel[:, 0],
        vel[:, 1],
        state.crossing_states,
        state.goals[:, 0],
        gy,
        _directions(gy),
        state.desired_speeds,
        _effective_thresholds(state.gap_thresholds, yield_signal, params),
        state.intent,
        vehicle.x,
        vehicle.v,
        vehicle.length,
        vehicle.width,
        params,
        dt,
    )
    return _advanced(state, _pairs_to_array(px, py), _pairs_to_array(vx, vy), states)


def predict_positions(
    state: SfmState,
    vehicle: VehicleSnapshot,
    params: SocialForceParams,
    dt: float,
    horizon: int,
    yield_signal: ArrayLike | None = None,
) -> FloatArray:
    """Predict pedestrian positions with the vehicle keeping its current speed.

    The same model as repeated ``sfm_step`` calls with the vehicle at
    ``x + v (k dt)`` in step ``k`` (for an implicit MPC's pedestrian
    prediction), without building intermediate states.

    Args:
        state: pedestrians now (N of them).
        vehicle: the vehicle now; its speed is held over the horizon.
        params: model parameters.
        dt: time step [s], ``> 0``.
        horizon: number of steps, ``>= 0``.
        yield_signal: bool or ``(N,)`` bool, held over the horizon.

    Returns:
        ``(horizon + 1, N, 2)`` positions [m]; index 0 is the current one.

    """
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0 s, got {dt!r}")
    if horizon < 0:
        raise ValueError(f"horizon must be >= 0, got {horizon!r}")
    positions, _, _ = _rollout(state, vehicle, params, dt, horizon, yield_signal)
    return positions

