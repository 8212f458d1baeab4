"""Crossing decisions: Yang et al. 2020's state transitions."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from negotiation.agents.social_force.params import SocialForceParams
from negotiation.agents.social_force.population import _directions
from negotiation.agents.social_force.state import (
    _APPROACH,
    _CROSS,
    _WAIT,
    BoolArray,
    FloatArray,
    IntArray,
    VehicleSnapshot,
)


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
