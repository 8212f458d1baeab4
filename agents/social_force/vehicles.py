"""Yang et al. 2020's vehicle repulsion, from every vehicle in its own path frame [m/s^2]."""

from __future__ import annotations

import math

import numpy as np

from negotiation.agents.social_force.params import SocialForceParams
from negotiation.agents.social_force.state import (
    DIRECTION_X,
    DIRECTION_Y,
    LENGTH,
    POSITION,
    WIDTH,
    FloatArray,
    path_coordinates,
)


def vehicle_log_amplitude(p: SocialForceParams) -> float:
    """``B (d_margin + R) + ln(A / m)``, so that the repulsion is ``exp(c - B d)`` [-]."""
    return p.vehicle_range * (p.vehicle_margin + p.radius) + math.log(p.vehicle_strength / p.mass)


def one_vehicle_force(
    px: FloatArray, py: FloatArray, sgn: FloatArray, row: FloatArray, p: SocialForceParams
) -> tuple[FloatArray, FloatArray]:
    """Repulsion ``(ax, ay)`` [m/s^2], each ``(N,)``, of the vehicle in one ``vehicle_rows`` row.

    Computed in the vehicle's path frame ``(s, d)`` and turned back to the world frame.
    """
    ux = row[DIRECTION_X]
    uy = row[DIRECTION_Y]
    s, d_lat = path_coordinates(px, py, row)
    ds = s - row[POSITION]
    cs = np.abs(ds)
    cs -= 0.5 * row[LENGTH]
    np.maximum(cs, 0.0, out=cs)
    cd = np.abs(d_lat)
    cd -= 0.5 * row[WIDTH]
    np.maximum(cd, 0.0, out=cd)
    d = cs * cs
    d += cd * cd
    np.sqrt(d, out=d)  # distance to the nearest point of the rectangle
    # Yang et al. 2020: f = A exp(-B (d - d_margin - R)) n, divided by the mass.
    mag = d * -p.vehicle_range
    mag += vehicle_log_amplitude(p)
    np.exp(mag, out=mag)
    if d.min() > 0.0:
        mag /= d
        fs = mag * np.copysign(cs, ds)
        fd = mag * np.copysign(cd, d_lat)
    else:
        # On or inside the footprint: push away from the centre; at the centre, back
        # towards the pedestrian's own side of the road (world -sgn y, in the path frame).
        inside = d <= 0.0
        us = np.where(inside, ds, np.copysign(cs, ds))
        ud = np.where(inside, d_lat, np.copysign(cd, d_lat))
        centre = inside & (us == 0.0) & (ud == 0.0)
        us = np.where(centre, -sgn * uy, us)
        ud = np.where(centre, -sgn * ux, ud)
        mag /= np.sqrt(us * us + ud * ud)
        fs = mag * us
        fd = mag * ud
    return fs * ux - fd * uy, fs * uy + fd * ux


def vehicle_force(
    px: FloatArray, py: FloatArray, sgn: FloatArray, vehicles: FloatArray, p: SocialForceParams
) -> tuple[FloatArray, FloatArray]:
    """Sum of every vehicle's repulsion ``(ax, ay)``, each ``(N,)`` [m/s^2].

    ``vehicles`` are ``(M, 8)`` rows of ``vehicle_rows``.
    """
    if p.vehicle_strength == 0.0 or vehicles.shape[0] == 0:
        return np.zeros_like(px), np.zeros_like(px)
    ax, ay = one_vehicle_force(px, py, sgn, vehicles[0], p)
    for row in vehicles[1:]:
        fx, fy = one_vehicle_force(px, py, sgn, row, p)
        ax = ax + fx
        ay = ay + fy
    return ax, ay
