"""Check the agents' actions against their spaces and gather them into arrays.

A signal field may be left out of an action (it is then silent: NONE, OFF, no
plan); the operational command may not. Anything else outside the space,
NaN included, is a ``ValueError`` naming the agent, the field and the value.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from negotiation.levels.signals import Ehmi, PedestrianDecision, VehicleDecision
from negotiation.scenarios.base import Scenario

VEHICLE = "vehicle"

VEHICLE_FIELDS = frozenset(
    {"acceleration", "emergency_brake", "ehmi", "decision", "plan", "plan_length"}
)
PEDESTRIAN_FIELDS = frozenset({"velocity", "intention", "decision", "plan", "plan_length"})


def pedestrian_name(index: int) -> str:
    """Agent name of pedestrian ``index``."""
    return f"pedestrian_{index}"


@dataclass(frozen=True, slots=True)
class VehicleSignals:
    """The vehicle's checked action."""

    acceleration: float  # [m/s^2]
    emergency_brake: bool
    ehmi: int  # Ehmi
    decision: int  # VehicleDecision
    plan: NDArray[np.float64]  # (H, 2) rows (x [m], v [m/s]); rows past plan_length are 0
    plan_length: int


@dataclass(frozen=True, slots=True)
class PedestrianSignals:
    """The pedestrians' checked actions, stacked over pedestrians."""

    velocity: NDArray[np.float64]  # (N, 2) [m/s]
    intention: NDArray[np.float64]  # (N,) [-]
    decision: NDArray[np.int64]  # (N,) PedestrianDecision
    plan: NDArray[np.float64]  # (N, H, 2) rows (x, y) [m]
    plan_length: NDArray[np.int64]  # (N,)


def _reject_unknown(agent: str, action: Mapping[str, Any], allowed: frozenset[str]) -> None:
    unknown = set(action) - allowed
    if unknown:
        raise ValueError(
            f"action of {agent} has unknown fields {sorted(unknown)}; allowed: {sorted(allowed)}"
        )


def _scalar(agent: str, name: str, value: Any, low: float, high: float) -> float:
    array = np.asarray(value, dtype=np.float64)
    if array.size != 1:
        raise ValueError(f"{agent}.{name} must hold one number, got shape {array.shape}")
    number = float(array.reshape(-1)[0])
    if not low <= number <= high:  # also rejects NaN
        raise ValueError(f"{agent}.{name} must lie in [{low}, {high}], got {number!r}")
    return number


def _choice(agent: str, name: str, value: Any, n: int) -> int:
    array = np.asarray(value)
    if array.size != 1 or not np.issubdtype(array.dtype, np.integer):
        if array.size == 1 and np.issubdtype(array.dtype, np.bool_):
            return int(array.reshape(-1)[0])
        raise ValueError(f"{agent}.{name} must be an integer in [0, {n - 1}], got {value!r}")
    number = int(array.reshape(-1)[0])
    if not 0 <= number < n:
        raise ValueError(f"{agent}.{name} must be an integer in [0, {n - 1}], got {number!r}")
    return number


def _plan(
    agent: str, action: Mapping[str, Any], horizon: int
) -> tuple[NDArray[np.float64], int]:
    length = _choice(agent, "plan_length", action.get("plan_length", 0), horizon + 1)
    plan = np.zeros((horizon, 2))
    if length:
        given = np.asarray(action.get("plan"), dtype=np.float64)
        if given.shape != (horizon, 2):
            raise ValueError(
                f"{agent}.plan must have shape ({horizon}, 2), got {given.shape}"
            )
        rows = given[:length]
        if not np.isfinite(rows).all():
            raise ValueError(f"{agent}.plan holds a non-finite value in its first {length} rows")
        plan[:length] = rows
    return plan, length


def check_vehicle_action(action: Mapping[str, Any], scenario: Scenario) -> VehicleSignals:
    """Check the vehicle's action and return it as typed signals."""
    if not isinstance(action, Mapping):
        raise ValueError(f"action of {VEHICLE} must be a mapping of fields, got {action!r}")
    _reject_unknown(VEHICLE, action, VEHICLE_FIELDS)
    if "acceleration" not in action:
        raise ValueError(f"action of {VEHICLE} lacks its operational command 'acceleration'")
    v = scenario.vehicle
    plan, length = _plan(VEHICLE, action, scenario.plan_horizon)
    return VehicleSignals(
        acceleration=_scalar(
            VEHICLE, "acceleration", action["acceleration"], v.min_acceleration,
            v.max_acceleration,
        ),
        emergency_brake=bool(_choice(VEHICLE, "emergency_brake", action.get("emergency_brake", 0), 2)),
        ehmi=_choice(VEHICLE, "ehmi", action.get("ehmi", Ehmi.OFF), len(Ehmi)),
        decision=_choice(
            VEHICLE, "decision", action.get("decision", VehicleDecision.NONE), len(VehicleDecision)
        ),
        plan=plan,
        plan_length=length,
    )


def check_pedestrian_actions(
    actions: Mapping[str, Mapping[str, Any]], indices: list[int], scenario: Scenario
) -> PedestrianSignals:
    """Check the live pedestrians' actions; absent (finished) pedestrians stand still."""
    n = scenario.n_pedestrians
    horizon = scenario.plan_horizon
    v_max = scenario.pedestrian.max_speed
    velocity = np.zeros((n, 2))
    intention = np.zeros(n)
    decision = np.zeros(n, dtype=np.int64)
    plan = np.zeros((n, horizon, 2))
    plan_length = np.zeros(n, dtype=np.int64)
    for k in indices:
        agent = pedestrian_name(k)
        action = actions[agent]
        if not isinstance(action, Mapping):
            raise ValueError(f"action of {agent} must be a mapping of fields, got {action!r}")
        _reject_unknown(agent, action, PEDESTRIAN_FIELDS)
        if "velocity" not in action:
            raise ValueError(f"action of {agent} lacks its operational command 'velocity'")
        commanded = np.asarray(action["velocity"], dtype=np.float64)
        if commanded.shape != (2,):
            raise ValueError(f"{agent}.velocity must have shape (2,), got {commanded.shape}")
        if not (np.abs(commanded) <= v_max).all():  # also rejects NaN
            raise ValueError(
                f"{agent}.velocity components must lie in [{-v_max}, {v_max}] m/s, "
                f"got {commanded.tolist()}"
            )
        velocity[k] = commanded
        intention[k] = _scalar(agent, "intention", action.get("intention", 0.0), 0.0, 1.0)
        decision[k] = _choice(
            agent, "decision", action.get("decision", PedestrianDecision.NONE),
            len(PedestrianDecision),
        )
        plan[k], plan_length[k] = _plan(agent, action, horizon)
    return PedestrianSignals(velocity, intention, decision, plan, plan_length)
