"""The paper's pedestrian model (eq. 1-2) as functions generic over float, CasADi SX and MX.

The vehicle's model, the double integrator of eq. (3), is ``negotiation.dynamics``'s
``double_integrator``, the one the simulator uses too.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from negotiation.agents.mpc.spec import ProblemSpec


# ---------------------------------------------------------------------------
# model equations, generic over float / SX / MX
# ---------------------------------------------------------------------------
def sigmoid(z: Any) -> Any:
    """Numerically safe logistic function 1/(1+exp(-z)) = (1 + tanh(z/2))/2."""
    return 0.5 * (1.0 + ca.tanh(0.5 * z))


def pedestrian_step(
    y: Any,
    vy: Any,
    x_veh: Any,
    v_veh: Any,
    x_ped: Any,
    v_ref: Any,
    c: float,
    eps: float,
    dt: float,
) -> tuple[Any, Any]:
    """Sigmoid pedestrian of eq. (1)-(3), rows 3-4, in heading coordinates.

    ``TTC = (x_ped - x_veh)/sqrt(v_veh^2 + eps^2) - (0 - y)/v_ref`` [s] (eq. 2;
    the vehicle path is y = 0, the smooth speed floor replaces 1/v_veh).
    Returns y(i+1) [m] and vy(i+1) [m/s].
    """
    ttc = (x_ped - x_veh) / ca.sqrt(v_veh * v_veh + eps * eps) + y / v_ref
    return y + dt * vy, sigmoid(ttc - c) * v_ref


def simulate_pedestrian(
    spec: ProblemSpec,
    x_veh: float,
    v_veh: float,
    x_ped: float,
    y: float,
    vy: float,
    v_ref: float | None = None,
) -> tuple[float, float]:
    """One step of the explicit pedestrian model (eq. 1-2) in plain floats.

    Args:
        spec: the MPC problem (step dt, character c, TTC epsilon).
        x_veh: vehicle position at step i [m].
        v_veh: vehicle speed at step i [m/s].
        x_ped: pedestrian position along the road [m].
        y: pedestrian lateral position [m] (walking towards +y).
        vy: pedestrian lateral speed [m/s].
        v_ref: pedestrian reference speed [m/s]; default ``params.ped_v_ref``.

    Returns:
        (y, vy) at step i + 1.
    """
    params = spec.params
    vr = params.ped_v_ref if v_ref is None else v_ref
    y1, vy1 = pedestrian_step(
        y, vy, x_veh, v_veh, x_ped, vr, params.ped_character, params.ttc_speed_eps, spec.dt
    )
    return float(y1), float(vy1)
