"""Crossing decisions: Yang et al. 2020's state transitions, with one or several vehicles."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from negotiation.agents.social_force.params import SocialForceParams
from negotiation.agents.social_force.population import crossing_directions
from negotiation.agents.social_force.state import (
    APPROACH,
    CROSS,
    LENGTH,
    POSITION,
    SPEED,
    WAIT,
    BoolArray,
    FloatArray,
    IntArray,
    Vehicles,
    path_coordinates,
    vehicle_rows,
)


def effective_thresholds(
    gap_thresholds: FloatArray, yield_signal: ArrayLike | None, p: SocialForceParams,
    n_vehicles: int,
) -> FloatArray:
    """Gap thresholds towards each vehicle after the optional YIELD reaction, ``(M, N)`` [s].

    ``yield_signal`` is a bool, ``(N,)`` (every vehicle alike) or ``(M, N)`` (vehicle
    ``j`` yields to pedestrian ``k``).
    """
    shape = (n_vehicles, gap_thresholds.shape[0])
    if not p.reacts_to_yield or yield_signal is None:
        return np.broadcast_to(gap_thresholds, shape)
    signal = np.broadcast_to(np.asarray(yield_signal, dtype=np.bool_), shape)
    return np.where(signal, gap_thresholds * p.yield_gap_factor, gap_thresholds)


def transition(
    px: FloatArray,
    py: FloatArray,
    states: IntArray,
    sgn: FloatArray,
    thresholds: FloatArray,
    intent: BoolArray,
    vehicles: FloatArray,
    p: SocialForceParams,
) -> IntArray:
    """Return the new crossing states, ``(N,)`` int64.

    ``thresholds`` ``(M, N)`` include the yield factor; ``vehicles`` are ``(M, 8)``
    rows of ``vehicle_rows``.
    """
    r = p.radius
    lateral = sgn * py  # progress across the road: < 0 before the near-side kerb
    arrived = (states == APPROACH) & (lateral >= -(p.wait_distance + p.arrival_tolerance))
    waiting = (states == WAIT) | arrived
    go = waiting & intent
    for row, threshold in zip(vehicles, thresholds, strict=True):
        # Yang et al. 2020, per vehicle in its path frame: go if the vehicle has passed (rear
        # beyond the pedestrian) or the front's time gap to the pedestrian exceeds the
        # threshold. A gap above the threshold implies the front is not level with the
        # pedestrian, so "not blocked" is implied. Every vehicle must let the pedestrian go.
        s, _ = path_coordinates(px, py, row)
        half_length = 0.5 * row[LENGTH]
        front = row[POSITION] + half_length
        passed = s < (row[POSITION] - half_length) - r
        speed = row[SPEED]
        if speed > 0.0:
            clear = s > threshold * speed + (front + r)
        else:
            clear = s >= front + r  # standing or reversing: infinite gap unless blocked
        go = go & (passed | clear)
    finished = (states == CROSS) & (lateral >= p.road_half_width + r)
    # APPROACH -> WAIT (+1), WAIT -> CROSS (+1), both in one round (+2), CROSS -> FINISH (+1).
    return states + arrived + go + finished


def update_states(
    positions: FloatArray,
    crossing_states: IntArray,
    goals: FloatArray,
    gap_thresholds: FloatArray,
    intent: BoolArray,
    vehicle: Vehicles,
    params: SocialForceParams,
    yield_signal: ArrayLike | None = None,
) -> IntArray:
    """Apply one round of Yang's crossing-state transitions.

    ``APPROACH -> WAIT`` within ``arrival_tolerance`` of the waiting point;
    ``WAIT -> CROSS`` (also straight from ``APPROACH`` in the same round) with
    intent, when for every vehicle, in its path frame, the vehicle does not
    overlap the pedestrian along the path (blocked) and either its rear has
    passed the pedestrian or its front needs longer than the threshold to reach
    the pedestrian (infinite gap when ``v <= 0``);
    ``CROSS -> FINISH`` when the body has cleared the far road edge.
    Without intent a pedestrian stays in ``WAIT``. Overlaps use the body
    radius: passed means ``s_rear > s_ped + R``, the gap is
    ``(s_ped - R - s_front) / v``.

    Args:
        positions: ``(N, 2)`` [m].
        crossing_states: ``(N,)`` ``CrossingState`` values.
        goals: ``(N, 2)`` [m].
        gap_thresholds: ``(N,)`` accepted time gaps [s].
        intent: ``(N,)`` bool.
        vehicle: the vehicle (or vehicles) now.
        params: model parameters.
        yield_signal: bool, ``(N,)`` or ``(M, N)`` bool, the vehicles signal YIELD
            (to each pedestrian); used only if ``params.reacts_to_yield``.

    Returns:
        ``(N,)`` int64 new crossing states.

    """
    rows = vehicle_rows(vehicle)
    gy = goals[:, 1]
    return transition(
        positions[:, 0],
        positions[:, 1],
        np.asarray(crossing_states, dtype=np.int64),
        crossing_directions(gy),
        effective_thresholds(gap_thresholds, yield_signal, params, rows.shape[0]),
        intent,
        rows,
        params,
    )
