"""Sampling pedestrians and building a checked ``SfmState``."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from negotiation.agents.social_force.params import SocialForceParams
from negotiation.agents.social_force.state import (
    CrossingState,
    FloatArray,
    SfmState,
)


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


def crossing_directions(goals_y: FloatArray) -> FloatArray:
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
        lateral = crossing_directions(gl[:, 1]) * pos[:, 1]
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
