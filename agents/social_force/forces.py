"""Social forces: destination, pedestrian-pedestrian and vehicles' repulsion [m/s^2]."""

from __future__ import annotations

import math

import numpy as np

from negotiation.agents.social_force.params import SocialForceParams
from negotiation.agents.social_force.population import crossing_directions
from negotiation.agents.social_force.state import (
    CROSS,
    LENGTH,
    POSITION,
    SPEED,
    BoolArray,
    FloatArray,
    IntArray,
    Vehicles,
    path_coordinates,
    vehicle_rows,
)
from negotiation.agents.social_force.vehicles import vehicle_force

# Pairs with (2b)^2 = (|r| + |r - y|)^2 - |y|^2 at or below this [m^2] count as
# degenerate: the pedestrian sits on the segment between the foci of the other's
# ellipse (or on top of a standing one), where grad b has no direction; there a
# one-sided limit is used instead (see _degenerate_gradient).
DEGENERATE_BB2 = 1e-12
# The same for the circular potential, on |r| [m].
DEGENERATE_DIST = 5e-7
# Floor on d1 * d2 [m^2] in that limit, which grows without bound at the foci.
FOCUS_FLOOR_M2 = 1e-4

_VECDOT = getattr(np, "vecdot", None)  # numpy >= 2.0


def _rowdot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise dot product ``sum_j a[i, j] b[i, j]``, shape ``(N,)``."""
    if _VECDOT is not None:
        result: FloatArray = _VECDOT(a, b)
        return result
    return np.einsum("ij,ij->i", a, b)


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
    wait_y = crossing_directions(gy) * -params.wait_distance
    dest[:, 1] = np.where(crossing_states >= CROSS, gy, wait_y)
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
    vehicles: FloatArray,
    p: SocialForceParams,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Destination force ``(ax, ay)`` [m/s^2] and the vector to the destination ``(ex, ey)`` [m].

    ``vehicles`` are ``(M, 8)`` rows of ``vehicle_rows``.

    Returns:
        ``(ax, ay, ex, ey, dist2)``, each ``(N,)``; ``dist2 = ex^2 + ey^2`` [m^2].

    """
    ex = gx - px
    ey = np.where(states >= CROSS, gy, sgn * -p.wait_distance) - py
    dist2 = ex * ex + ey * ey
    if p.hurry_when_threatened:
        v0 = _hurried(px, py, states, sgn, v0, vehicles, p)
    # Yang et al. 2020: v_d = v0 (g - x) / sqrt(|g - x|^2 + sigma_d^2), f = k (v_d - v) / m.
    fac = v0 / np.sqrt(dist2 + p.destination_softening**2)
    gain = p.destination_gain / p.mass
    ax = (fac * ex - vx) * gain
    ay = (fac * ey - vy) * gain
    return ax, ay, ex, ey, dist2


def _hurried(
    px: FloatArray,
    py: FloatArray,
    states: IntArray,
    sgn: FloatArray,
    v0: FloatArray,
    vehicles: FloatArray,
    p: SocialForceParams,
) -> FloatArray:
    """Desired speeds ``(N,)`` [m/s] after Yang's hurry rule, against the most urgent vehicle.

    Yang et al. 2020: if 0 < TTC < time to clear the lane, v0 = remaining distance / TTC,
    with TTC = (s_ped - R - s_front) / v_veh in the vehicle's path frame and the lane
    cleared at |y| = W/2 + R.
    """
    fastest: FloatArray | None = None
    for row in vehicles:
        speed = row[SPEED]
        if speed <= 0.0:
            continue
        s, _ = path_coordinates(px, py, row)
        d_lon = s - (p.radius + (row[POSITION] + 0.5 * row[LENGTH]))
        ahead = (d_lon > 0.0) & (states == CROSS)
        if not ahead.any():
            continue
        d_rem = (p.road_half_width + p.radius) - sgn * py
        hurry = ahead & (d_lon * v0 < d_rem * speed)
        if not hurry.any():
            continue
        safe_lon = np.where(hurry, d_lon, 1.0)
        needed = np.where(hurry, np.minimum(d_rem * speed / safe_lon, p.max_speed), -np.inf)
        fastest = needed if fastest is None else np.maximum(fastest, needed)
    if fastest is None:
        return v0
    return np.where(fastest > -np.inf, fastest, v0)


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
        if d1.min() > DEGENERATE_DIST:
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
    if step > 0.0 and bb2.min() > DEGENERATE_BB2:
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

    A pair is degenerate when ``(2b)^2 <= DEGENERATE_BB2``: alpha lies on the
    segment from beta to ``beta + y`` (``b = 0``), where grad b has no
    direction. With beta moving we take the one-sided limit from alpha's side
    of the segment, ``|grad b| = |y| / (2 sqrt(d1 d2))`` perpendicular to ``y``
    (``d1 d2`` floored, as it vanishes at the foci); exactly on the line, the
    side that lets both keep right. With beta standing, alpha is on top of
    beta: ``|grad b| = 1`` along x, ``+x`` if alpha's index is the larger.
    The caller has set the diagonal of ``bb2`` to 1; it stays finite here.
    """
    n = rx.shape[0]
    degenerate = bb2 <= DEGENERATE_BB2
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
    twice_grad = np.sqrt(length2) / np.sqrt(np.maximum(d1 * d2, FOCUS_FLOOR_M2))
    # Perpendicular to y, to its left: (-y_y, y_x) / |y|.
    fall_x = side * (-yy * inv_len) * twice_grad
    fall_y = side * (yx * inv_len) * twice_grad
    index = np.arange(n)
    on_top_x = np.where(index[:, None] > index, 2.0, -2.0)
    fall_x = np.where(moving, fall_x, on_top_x)
    fall_y = np.where(moving, fall_y, 0.0)
    return np.where(degenerate, fall_x, fx), np.where(degenerate, fall_y, fy)


def accelerations(
    px: FloatArray,
    py: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    states: IntArray,
    gx: FloatArray,
    gy: FloatArray,
    sgn: FloatArray,
    v0: FloatArray,
    vehicles: FloatArray,
    p: SocialForceParams,
) -> tuple[FloatArray, FloatArray]:
    """Total uncapped acceleration ``(ax, ay)``, each ``(N,)`` [m/s^2]; ``vehicles`` ``(M, 8)``."""
    ax, ay, ex, ey, dist2 = _driving(px, py, vx, vy, states, gx, gy, sgn, v0, vehicles, p)
    if px.shape[0] > 1:
        bx, by = _pair_repulsion(px, py, vx, vy, ex, ey, dist2, p)
        ax += bx
        ay += by
    cx, cy = vehicle_force(px, py, sgn, vehicles, p)
    ax += cx
    ay += cy
    return ax, ay


def social_forces(
    positions: FloatArray,
    velocities: FloatArray,
    crossing_states: IntArray,
    goals: FloatArray,
    desired_speeds: FloatArray,
    vehicle: Vehicles,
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
        vehicle: the vehicle (or vehicles) now.
        params: model parameters.

    Returns:
        ``(N, 2)`` accelerations [m/s^2]; ``sfm_step`` caps their norm at ``max_accel``.

    """
    gy = goals[:, 1]
    ax, ay = accelerations(
        positions[:, 0],
        positions[:, 1],
        velocities[:, 0],
        velocities[:, 1],
        crossing_states,
        goals[:, 0],
        gy,
        crossing_directions(gy),
        desired_speeds,
        vehicle_rows(vehicle),
        params,
    )
    return pairs_to_array(ax, ay)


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
    return pairs_to_array(ax, ay)


def vehicle_repulsion(
    positions: FloatArray,
    goals: FloatArray,
    vehicle: Vehicles,
    params: SocialForceParams,
) -> FloatArray:
    """Yang's vehicle repulsion per unit mass, from the nearest point of the footprint.

    Args:
        positions: ``(N, 2)`` [m].
        goals: ``(N, 2)`` [m]; only their side of the road is used, to push a
            pedestrian exactly at the vehicle's centre back to its own side.
        vehicle: the vehicle (or vehicles) now.
        params: model parameters.

    Returns:
        ``(N, 2)`` accelerations [m/s^2].

    """
    ax, ay = vehicle_force(
        positions[:, 0],
        positions[:, 1],
        crossing_directions(goals[:, 1]),
        vehicle_rows(vehicle),
        params,
    )
    return pairs_to_array(ax, ay)


def pairs_to_array(x: FloatArray, y: FloatArray) -> FloatArray:
    """Stack two ``(N,)`` arrays into an ``(N, 2)`` array (faster than ``np.stack``)."""
    out = np.empty((x.shape[0], 2))
    out[:, 0] = x
    out[:, 1] = y
    return out
