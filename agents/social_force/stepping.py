"""Stepping and prediction: ``sfm_step``, ``vectorised_step``, ``predict_positions``."""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike

from negotiation.agents.social_force.decisions import effective_thresholds, transition
from negotiation.agents.social_force.forces import (
    DEGENERATE_BB2,
    DEGENERATE_DIST,
    FOCUS_FLOOR_M2,
    accelerations,
    pairs_to_array,
)
from negotiation.agents.social_force.params import SocialForceParams
from negotiation.agents.social_force.population import crossing_directions
from negotiation.agents.social_force.state import (
    BoolArray,
    FloatArray,
    IntArray,
    SfmState,
    Vehicles,
    vehicle_rows,
)
from negotiation.agents.social_force.vehicles import vehicle_log_amplitude
from negotiation.validation import require_positive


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
    vehicles: FloatArray,
    p: SocialForceParams,
    dt: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, IntArray]:
    """One vectorised step on component arrays; see ``sfm_step``."""
    states = transition(px, py, states, sgn, thresholds, intent, vehicles, p)
    ax, ay = accelerations(px, py, vx, vy, states, gx, gy, sgn, v0, vehicles, p)
    px, py, vx, vy = _integrate(px, py, vx, vy, ax, ay, dt, p)
    return px, py, vx, vy, states


@functools.lru_cache(maxsize=64)
def _kernel_constants(p: SocialForceParams) -> FloatArray:
    """The parameters in the slots ``kernel.rollout`` reads, read-only."""
    from negotiation.agents.social_force import kernel  # compiles on first use (numba)

    c = np.empty(kernel.N_CONSTANTS)
    c[kernel.RADIUS] = p.radius
    c[kernel.GAIN] = p.destination_gain / p.mass
    c[kernel.SOFTENING2] = p.destination_softening**2
    c[kernel.MAX_SPEED] = p.max_speed
    c[kernel.MAX_ACCEL] = p.max_accel
    c[kernel.PED_STRENGTH] = p.ped_strength
    c[kernel.PED_RANGE] = p.ped_range
    c[kernel.ELLIPSE_STEP] = p.ellipse_step_time
    c[kernel.FOV_LIMIT] = -math.cos(math.radians(0.5 * p.fov_deg))
    c[kernel.FOV_WEIGHT] = p.fov_weight_outside
    vehicle_on = p.vehicle_strength != 0.0
    c[kernel.VEHICLE_ON] = float(vehicle_on)
    c[kernel.VEHICLE_RANGE] = p.vehicle_range
    c[kernel.VEHICLE_LOG_AMPLITUDE] = vehicle_log_amplitude(p) if vehicle_on else 0.0
    c[kernel.WAIT_DISTANCE] = p.wait_distance
    c[kernel.ARRIVE_AT] = -(p.wait_distance + p.arrival_tolerance)
    c[kernel.FINISH_AT] = p.road_half_width + p.radius
    c[kernel.HURRY] = float(p.hurry_when_threatened)
    c[kernel.DEGENERATE_BB2] = DEGENERATE_BB2
    c[kernel.DEGENERATE_DIST] = DEGENERATE_DIST
    c[kernel.FOCUS_FLOOR_M2] = FOCUS_FLOOR_M2
    c.flags.writeable = False
    return c


def _rollout(
    state: SfmState,
    vehicle: Vehicles,
    params: SocialForceParams,
    dt: float,
    horizon: int,
    yield_signal: ArrayLike | None,
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Run the compiled model: ``(positions (horizon + 1, N, 2), velocities, states)``."""
    from negotiation.agents.social_force import kernel  # compiles on first use (numba)

    n = state.positions.shape[0]
    vehicles = vehicle_rows(vehicle)
    positions = np.empty((horizon + 1, n, 2))
    velocities = np.empty((n, 2))
    states = np.empty(n, dtype=np.int64)
    kernel.rollout(
        np.asarray(state.positions, dtype=np.float64),
        np.asarray(state.velocities, dtype=np.float64),
        np.asarray(state.crossing_states, dtype=np.int64),
        np.asarray(state.goals, dtype=np.float64),
        np.asarray(state.desired_speeds, dtype=np.float64),
        np.asarray(
            effective_thresholds(state.gap_thresholds, yield_signal, params, vehicles.shape[0]),
            dtype=np.float64,
        ),
        np.asarray(state.intent, dtype=np.bool_),
        vehicles,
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
    vehicle: Vehicles,
    params: SocialForceParams,
    dt: float,
    yield_signal: ArrayLike | None = None,
) -> SfmState:
    """Advance all pedestrians by one step.

    Updates the crossing states from the current positions and vehicle, then
    integrates the social forces of the new states with semi-implicit Euler
    (``|a| <= max_accel``, ``|v| <= max_speed``). Inputs are not modified.
    Runs the compiled model (``kernel``); ``vectorised_step`` is the same
    step in numpy.

    Args:
        state: pedestrians now (N of them).
        vehicle: the vehicle (or vehicles) now.
        params: model parameters.
        dt: time step [s], ``> 0`` (Yang et al. use 0.1 s).
        yield_signal: bool, ``(N,)`` or ``(M, N)`` bool, the vehicles signal YIELD;
            used only if ``params.reacts_to_yield``.

    Returns:
        The pedestrians after ``dt``; goals, desired speeds, thresholds and
        intent are shared with ``state``.

    """
    require_positive("dt", dt, "s")
    if state.positions.shape[0] == 0:
        return state
    positions, velocities, states = _rollout(state, vehicle, params, dt, 1, yield_signal)
    return _advanced(state, positions[1], velocities, states)


def vectorised_step(
    state: SfmState,
    vehicle: Vehicles,
    params: SocialForceParams,
    dt: float,
    yield_signal: ArrayLike | None = None,
) -> SfmState:
    """``sfm_step`` in vectorised numpy: the model's reference definition, ``(N,)`` arrays."""
    require_positive("dt", dt, "s")
    if state.positions.shape[0] == 0:
        return state
    pos = state.positions
    vel = state.velocities
    gy = state.goals[:, 1]
    vehicles = vehicle_rows(vehicle)
    px, py, vx, vy, states = _step_arrays(
        pos[:, 0],
        pos[:, 1],
        vel[:, 0],
        vel[:, 1],
        state.crossing_states,
        state.goals[:, 0],
        gy,
        crossing_directions(gy),
        state.desired_speeds,
        effective_thresholds(state.gap_thresholds, yield_signal, params, vehicles.shape[0]),
        state.intent,
        vehicles,
        params,
        dt,
    )
    return _advanced(state, pairs_to_array(px, py), pairs_to_array(vx, vy), states)


def predict_positions(
    state: SfmState,
    vehicle: Vehicles,
    params: SocialForceParams,
    dt: float,
    horizon: int,
    yield_signal: ArrayLike | None = None,
) -> FloatArray:
    """Predict pedestrian positions with the vehicle keeping its current speed.

    The same model as repeated ``sfm_step`` calls with each vehicle at
    ``x + v (k dt)`` along its path in step ``k`` (for an implicit MPC's pedestrian
    prediction), without building intermediate states.

    Args:
        state: pedestrians now (N of them).
        vehicle: the vehicle (or vehicles) now; each keeps its speed over the horizon.
        params: model parameters.
        dt: time step [s], ``> 0``.
        horizon: number of steps, ``>= 0``.
        yield_signal: bool, ``(N,)`` or ``(M, N)`` bool, held over the horizon.

    Returns:
        ``(horizon + 1, N, 2)`` positions [m]; index 0 is the current one.

    """
    require_positive("dt", dt, "s")
    if horizon < 0:
        raise ValueError(f"horizon must be >= 0, got {horizon!r}")
    positions, _, _ = _rollout(state, vehicle, params, dt, horizon, yield_signal)
    return positions
