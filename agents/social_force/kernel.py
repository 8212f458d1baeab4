"""Compiled social-force rollout: the numpy model of ``social_force``, pedestrian by pedestrian.

``social_force`` defines the model in vectorised numpy (``social_forces``,
``update_states``, ``vectorised_step``); that code spends most of its time in
the fixed cost of about a hundred small numpy calls per step. This module runs
the same step as one numba-compiled loop (``rollout``), which ``sfm_step`` and
``predict_positions`` call. Every formula below is the numpy one, written per
pedestrian and per pair in the same order of operations; the tests check the two
equal to 1e-12. Compiled with IEEE semantics (no ``fastmath``), cached on disk
after the first call.

The model's parameters arrive packed in one read-only float array (built by
``stepping._kernel_constants``); the index names below say which slot holds what.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numpy.typing import NDArray

from negotiation.agents.social_force.state import (
    APPROACH,
    CROSS,
    DIRECTION_X,
    DIRECTION_Y,
    LENGTH,
    ORIGIN_X,
    ORIGIN_Y,
    POSITION,
    SPEED,
    WAIT,
    WIDTH,
)

FloatArray = NDArray[np.float64]

# Slots of the constants array (all SI units, as in SocialForceParams).
RADIUS = 0
GAIN = 1  # destination_gain / mass [1/s]
SOFTENING2 = 2  # destination_softening^2 [m^2]
MAX_SPEED = 3  # [m/s]
MAX_ACCEL = 4  # [m/s^2]
PED_STRENGTH = 5  # V0 [m^2/s^2]; 0 switches the pair forces off
PED_RANGE = 6  # sigma [m]
ELLIPSE_STEP = 7  # dt of the ellipse [s]; 0 is the circular potential
FOV_LIMIT = 8  # -cos(phi) [-]
FOV_WEIGHT = 9  # c [-]; 1 switches the field of view off
VEHICLE_ON = 10  # 1.0 if vehicle_strength > 0
VEHICLE_RANGE = 11  # B [1/m]
VEHICLE_LOG_AMPLITUDE = 12  # B (d_margin + R) + ln(A / m) [-]
WAIT_DISTANCE = 13  # [m]
ARRIVE_AT = 14  # -(wait_distance + arrival_tolerance) [m]
FINISH_AT = 15  # road_half_width + radius [m]
HURRY = 16  # 1.0 if hurry_when_threatened
# social_force's thresholds for degenerate pairs (see forces.py):
DEGENERATE_BB2 = 17  # (2b)^2 at or below which a pair is degenerate [m^2]
DEGENERATE_DIST = 18  # the same for the circular potential, on |r| [m]
FOCUS_FLOOR_M2 = 19  # floor on d1 d2 in the one-sided limit [m^2]
N_CONSTANTS = 20


@njit(cache=True, nogil=True)
def _degenerate_limit(
    rx: float,
    ry: float,
    d1: float,
    d2: float,
    yx: float,
    yy: float,
    larger: bool,
    focus_floor: float,
) -> tuple[float, float]:
    """``2 |grad b|`` times the direction of the one-sided limit where ``b = 0``.

    As ``_pair_terms_robust``: perpendicular to the other's step ``y``, on
    alpha's side of it (to its left exactly on the line); for a standing other
    pedestrian on top of alpha, along ``+x`` if alpha's index is the larger.
    """
    length2 = yx * yx + yy * yy
    if length2 > 0.0:
        inv_len = 1.0 / math.sqrt(length2)
        side = 1.0 if yx * ry - yy * rx >= 0.0 else -1.0
        twice_grad = math.sqrt(length2) / math.sqrt(max(d1 * d2, focus_floor))
        return side * (-yy * inv_len) * twice_grad, side * (yx * inv_len) * twice_grad
    return (2.0 if larger else -2.0), 0.0


@njit(cache=True, nogil=True)
def _pair_force(
    a: int,
    px: FloatArray,
    py: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    ex: float,
    ey: float,
    dist2: float,
    c: FloatArray,
) -> tuple[float, float]:
    """Pedestrian-pedestrian repulsion on pedestrian ``a``, ``(ax, ay)`` [m/s^2].

    ``_pair_repulsion``: row ``a`` feels the force, ``b`` causes it, ``r = x_a - x_b``.
    """
    sigma = c[PED_RANGE]
    step = c[ELLIPSE_STEP]
    weight = c[FOV_WEIGHT]
    limit = c[FOV_LIMIT] * math.sqrt(dist2)  # beta is in view iff e . r <= limit |r|
    degenerate_bb2 = c[DEGENERATE_BB2]
    degenerate_dist = c[DEGENERATE_DIST]
    focus_floor = c[FOCUS_FLOOR_M2]
    sx1 = 0.0  # sum of w1 r (and of the degenerate limits)
    sy1 = 0.0
    sx2 = 0.0  # sum of w2 (r - y)
    sy2 = 0.0
    for b in range(px.shape[0]):
        if b == a:
            continue
        rx = px[a] - px[b]
        ry = py[a] - py[b]
        d1 = math.sqrt(rx * rx + ry * ry)
        # Helbing & Molnar 1995, eq. (8): weight c for pedestrians outside the field of view.
        outside = weight != 1.0 and rx * ex + ry * ey > d1 * limit
        if step == 0.0:
            # Circular potential: f = (V0/sigma) exp(-|r|/sigma) r/|r|.
            if d1 > degenerate_dist:
                t = math.exp(d1 * (-1.0 / sigma))
                if outside:
                    t = weight * t
                t /= d1
                sx1 += t * rx
                sy1 += t * ry
            else:
                fx = 1.0 if a > b else -1.0  # half of the limit, as the scale here is V0/sigma
                sx1 += weight * fx if outside else fx
            continue
        # Helbing & Molnar 1995, eq. (4): 2b = sqrt((|r| + |r - y|)^2 - |y|^2), y = v_b dt.
        yx = vx[b] * step
        yy = vy[b] * step
        qx = rx - yx
        qy = ry - yy
        d2 = math.sqrt(qx * qx + qy * qy)
        s = d1 + d2
        bb2 = s * s - (yx * yx + yy * yy)
        if bb2 > degenerate_bb2:
            # eq. (3): f = (V0 / (2 sigma)) t (r/|r| + q/|q|), t = exp(-b/sigma) s / (2b).
            bb = math.sqrt(bb2)
            t = math.exp(bb * (-0.5 / sigma))
            t *= s
            t /= bb
            if outside:
                t = weight * t
            w1 = t / d1
            w2 = t / d2
            sx1 += w1 * rx
            sy1 += w1 * ry
            sx2 += w2 * qx
            sy2 += w2 * qy
        else:
            fx, fy = _degenerate_limit(rx, ry, d1, d2, yx, yy, a > b, focus_floor)
            if outside:
                fx = weight * fx
                fy = weight * fy
            sx1 += fx
            sy1 += fy
    if step == 0.0:
        scale = c[PED_STRENGTH] / sigma
        return scale * sx1, scale * sy1
    scale = 0.5 * c[PED_STRENGTH] / sigma
    return scale * (sx1 + sx2), scale * (sy1 + sy2)


@njit(cache=True, nogil=True)
def _path_coordinates(px: float, py: float, vehicle: FloatArray) -> tuple[float, float]:
    """``(s, d)`` [m] of a world point in one vehicle row's path frame (``path_coordinates``)."""
    ux = vehicle[DIRECTION_X]
    uy = vehicle[DIRECTION_Y]
    rx = px - vehicle[ORIGIN_X]
    ry = py - vehicle[ORIGIN_Y]
    return rx * ux + ry * uy, ry * ux - rx * uy


@njit(cache=True, nogil=True)
def _vehicle_force(
    px: float, py: float, sgn: float, vehicle: FloatArray, s_veh: float, c: FloatArray
) -> tuple[float, float]:
    """Yang et al. 2020's repulsion ``(ax, ay)`` [m/s^2] of one vehicle at ``s_veh`` on its path.

    As ``vehicles.one_vehicle_force``: in the path frame, turned back to the world frame.
    """
    ux = vehicle[DIRECTION_X]
    uy = vehicle[DIRECTION_Y]
    s, d_lat = _path_coordinates(px, py, vehicle)
    ds = s - s_veh
    cs = max(abs(ds) - 0.5 * vehicle[LENGTH], 0.0)
    cd = max(abs(d_lat) - 0.5 * vehicle[WIDTH], 0.0)
    d = math.sqrt(cs * cs + cd * cd)  # distance to the nearest point of the rectangle
    # f = A exp(-B (d - d_margin - R)) n, divided by the mass.
    mag = math.exp(d * -c[VEHICLE_RANGE] + c[VEHICLE_LOG_AMPLITUDE])
    if d > 0.0:
        mag /= d
        fs = mag * math.copysign(cs, ds)
        fd = mag * math.copysign(cd, d_lat)
    else:
        # On or inside the footprint: away from the centre; at the centre, to its own side.
        us = ds
        ud = d_lat
        if us == 0.0 and ud == 0.0:
            us = -sgn * uy
            ud = -sgn * ux
        mag /= math.sqrt(us * us + ud * ud)
        fs = mag * us
        fd = mag * ud
    return fs * ux - fd * uy, fs * uy + fd * ux


@njit(cache=True, nogil=True)
def _transition(
    px: float,
    py: float,
    lateral: float,
    state: int,
    a: int,
    thresholds: FloatArray,
    intent: bool,
    vehicles: FloatArray,
    s_veh: FloatArray,
    c: FloatArray,
) -> int:
    """New crossing state of pedestrian ``a`` (``transition``); ``lateral = sgn * y`` [m]."""
    r = c[RADIUS]
    arrived = state == APPROACH and lateral >= c[ARRIVE_AT]
    waiting = state == WAIT or arrived
    go = waiting and intent
    for j in range(vehicles.shape[0]):
        if not go:
            break
        s, _ = _path_coordinates(px, py, vehicles[j])
        half_l = 0.5 * vehicles[j, LENGTH]
        front = s_veh[j] + half_l
        passed = s < (s_veh[j] - half_l) - r
        speed = vehicles[j, SPEED]
        if speed > 0.0:
            clear = s > thresholds[j, a] * speed + (front + r)
        else:
            clear = s >= front + r
        go = passed or clear
    finished = state == CROSS and lateral >= c[FINISH_AT]
    return state + int(arrived) + int(go) + int(finished)


def _inputs(dtype: types.Type, ndim: int) -> types.Array:
    """Read-only input of any layout, so that one compiled signature takes every array."""
    return types.Array(dtype, ndim, "A", readonly=True)


def _outputs(dtype: types.Type, ndim: int) -> types.Array:
    return types.Array(dtype, ndim, "C")


_ROLLOUT_SIGNATURE = types.void(
    _inputs(types.float64, 2),  # positions
    _inputs(types.float64, 2),  # velocities
    _inputs(types.int64, 1),  # crossing_states
    _inputs(types.float64, 2),  # goals
    _inputs(types.float64, 1),  # desired_speeds
    _inputs(types.float64, 2),  # thresholds (M, N)
    _inputs(types.boolean, 1),  # intent
    _inputs(types.float64, 2),  # vehicles (M, 8)
    _inputs(types.float64, 1),  # constants
    types.float64,  # dt
    _outputs(types.float64, 3),  # out_positions
    _outputs(types.float64, 2),  # out_velocities
    _outputs(types.int64, 1),  # out_states
)


# Compiled when this module is first imported (social_force imports it on first use),
# then loaded from numba's on-disk cache.
@njit(_ROLLOUT_SIGNATURE, cache=True, nogil=True)
def rollout(
    positions: FloatArray,
    velocities: FloatArray,
    crossing_states: NDArray[np.int64],
    goals: FloatArray,
    desired_speeds: FloatArray,
    thresholds: FloatArray,
    intent: NDArray[np.bool_],
    vehicles: FloatArray,
    c: FloatArray,
    dt: float,
    out_positions: FloatArray,
    out_velocities: FloatArray,
    out_states: NDArray[np.int64],
) -> None:
    """Step N pedestrians ``horizon = len(out_positions) - 1`` times (``vectorised_step``).

    ``vehicles`` are ``(M, 8)`` rows of ``state.vehicle_rows``; vehicle ``j`` is at
    ``s_j + v_j k dt`` along its path in step ``k``. ``thresholds`` ``(M, N)`` are
    the gap thresholds towards each vehicle. Inputs are not modified;
    ``out_positions`` ``(horizon + 1, N, 2)`` receives the positions
    (index 0 the current ones) [m], ``out_velocities`` ``(N, 2)`` the final
    velocities [m/s] and ``out_states`` ``(N,)`` the final crossing states.
    """
    n = positions.shape[0]
    px = positions[:, 0].copy()
    py = positions[:, 1].copy()
    vx = velocities[:, 0].copy()
    vy = velocities[:, 1].copy()
    states = crossing_states.copy()
    sgn = np.where(goals[:, 1] >= 0.0, 1.0, -1.0)
    ax = np.empty(n)
    ay = np.empty(n)
    ex = np.empty(n)
    ey = np.empty(n)
    dist2 = np.empty(n)
    m = vehicles.shape[0]
    s_veh = np.empty(m)
    r = c[RADIUS]
    gain = c[GAIN]
    v_max = c[MAX_SPEED]
    a_max = c[MAX_ACCEL]
    a_max_dt = a_max * dt
    hurry_on = c[HURRY] != 0.0
    pairs_on = n > 1 and c[PED_STRENGTH] != 0.0
    out_positions[0, :, 0] = px
    out_positions[0, :, 1] = py
    for k in range(out_positions.shape[0] - 1):
        for j in range(m):
            s_veh[j] = vehicles[j, POSITION] + vehicles[j, SPEED] * (k * dt)
        for a in range(n):
            lateral = sgn[a] * py[a]
            st = _transition(px[a], py[a], lateral, states[a], a, thresholds, intent[a],
                             vehicles, s_veh, c)
            states[a] = st
            # Yang et al. 2020: destination force towards the state's destination.
            gx = goals[a, 0] - px[a]
            gy = (goals[a, 1] if st >= CROSS else sgn[a] * -c[WAIT_DISTANCE]) - py[a]
            ex[a] = gx
            ey[a] = gy
            dist2[a] = gx * gx + gy * gy
            v0 = desired_speeds[a]
            if hurry_on and st == CROSS:
                # If 0 < TTC < time to clear the lane: v0 = remaining distance / TTC, against
                # the vehicle that needs the highest speed.
                fastest = -math.inf
                for j in range(m):
                    speed = vehicles[j, SPEED]
                    if speed <= 0.0:
                        continue
                    s, _ = _path_coordinates(px[a], py[a], vehicles[j])
                    d_lon = s - (r + (s_veh[j] + 0.5 * vehicles[j, LENGTH]))
                    if d_lon > 0.0:
                        d_rem = c[FINISH_AT] - lateral
                        if d_lon * desired_speeds[a] < d_rem * speed:
                            fastest = max(fastest, min(d_rem * speed / d_lon, v_max))
                if fastest > -math.inf:
                    v0 = fastest
            fac = v0 / math.sqrt(dist2[a] + c[SOFTENING2])
            ax[a] = (fac * gx - vx[a]) * gain
            ay[a] = (fac * gy - vy[a]) * gain
        if pairs_on:
            for a in range(n):
                bx, by = _pair_force(a, px, py, vx, vy, ex[a], ey[a], dist2[a], c)
                ax[a] += bx
                ay[a] += by
        for a in range(n):
            fx = ax[a]
            fy = ay[a]
            if c[VEHICLE_ON] != 0.0:
                for j in range(m):
                    cx, cy = _vehicle_force(px[a], py[a], sgn[a], vehicles[j], s_veh[j], c)
                    fx += cx
                    fy += cy
            # Semi-implicit Euler with |a| <= a_max and |v| <= v_max (Yang et al. 2020).
            scale = a_max_dt / max(math.sqrt(fx * fx + fy * fy), a_max)
            u = vx[a] + fx * scale
            w = vy[a] + fy * scale
            scale = v_max / max(math.sqrt(u * u + w * w), v_max)
            u *= scale
            w *= scale
            vx[a] = u
            vy[a] = w
            px[a] = px[a] + u * dt
            py[a] = py[a] + w * dt
        out_positions[k + 1, :, 0] = px
        out_positions[k + 1, :, 1] = py
    out_velocities[:, 0] = vx
    out_velocities[:, 1] = vy
    out_states[:] = states
