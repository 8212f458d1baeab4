"""What every vehicle controller says on the levels above the operational one."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from negotiation.agents.protocol import Action, vehicle_action
from negotiation.dynamics import double_integrator
from negotiation.levels.signals import Ehmi, VehicleDecision
from negotiation.scenarios.base import Scenario


def constant_acceleration_plan(
    x: float, speed: float, acceleration: float, scenario: Scenario
) -> NDArray[np.float64]:
    """Tactical plan ``(H, 2)`` of rows (x [m], v [m/s]) holding ``acceleration`` [m/s^2].

    The double integrator within the vehicle's speed limits: each step applies the
    acceleration that realises the clipped speed change, as the simulator does.
    """
    v = scenario.vehicle
    horizon, dt = scenario.plan_horizon, scenario.dt
    speeds = np.clip(
        speed + acceleration * dt * np.arange(1, horizon + 1), v.min_speed, v.max_speed
    )
    before = np.concatenate(([speed], speeds[:-1]))
    moved, _ = double_integrator(0.0, before, (speeds - before) / dt, dt)  # per step [m]
    return np.column_stack([x + np.cumsum(moved), speeds])


def signalled_action(
    acceleration: float,
    plan: NDArray[np.float64],
    yielding: bool,
    engaged: bool,
    scenario: Scenario,
    emergency_brake: bool = False,
    belief: NDArray[np.float64] | None = None,
) -> Action:
    """The vehicle's action on all four levels.

    Args:
        acceleration: operational command [m/s^2].
        plan: tactical plan, rows (x [m], v [m/s]).
        yielding: strategic decision: YIELD if True, else GO.
        engaged: a pedestrian is within interaction range: the eHMI shows READY.
        scenario: the running scenario.
        emergency_brake: operational emergency flag.
        belief: cooperation level: ``(N, 3)`` probabilities of each pedestrian's behaviour
            (``BELIEF_HYPOTHESES``), row ``k`` to pedestrian ``k``; ``None``: not sent
            (a controller that holds no belief).
    """
    action = vehicle_action(
        acceleration,
        emergency_brake=emergency_brake,
        ehmi=Ehmi.READY if engaged else Ehmi.OFF,
        decision=VehicleDecision.YIELD if yielding else VehicleDecision.GO,
        plan=plan,
        horizon=scenario.plan_horizon,
    )
    if belief is not None:
        action["belief"] = belief
    return action
