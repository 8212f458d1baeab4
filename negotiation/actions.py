"""Check the agents' actions against their spaces and gather them into arrays.

A signal field may be left out of an action (it is then silent: NONE, OFF,
intention 0, no plan); the operational command may not. Anything else outside
the space, NaN included, is a ``ValueError`` naming the agent, the field and
the value. Scalars are checked per agent in plain Python (cheapest for small
values); tactical plans are stacked and checked at once.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from negotiation.levels.signals import Ehmi, PedestrianDecision, VehicleDecision
from negotiation.scenarios.base import Scenario

VEHICLE = "vehicle"

VEHICLE_FIELDS = frozenset(
    {"acceleration", "emergency_brake", "ehmi", "decision", "plan", "plan_length"}
)
PEDESTRIAN_FIELDS = frozenset({"velocity", "intention", "decision", "plan", "plan_length"})

_N_DECISIONS = len(PedestrianDecision)
_N_EHMI = len(Ehmi)
_N_VEHICLE_DECISIONS = len(VehicleDecision)


def pedestrian_name(index: int) -> str:
    """Agent name of pedestrian ``index``."""
    return f"pedestrian_{index}"


@functools.cache
def vehicle_names(count: int) -> tuple[str, ...]:
    """Agent names of ``count`` vehicles: ``vehicle`` for one, ``vehicle_0`` … for several."""
    if not isinstance(count, int) or count < 1:
        raise ValueError(f"the number of vehicles must be an integer >= 1, got {count!r}")
    return (VEHICLE,) if count == 1 else tuple(f"{VEHICLE}_{m}" for m in range(count))


@functools.cache
def _seat_names(n: int, vehicles: tuple[str, ...] = (VEHICLE,)) -> tuple[str, ...]:
    """The vehicles, then pedestrians ``0 … n-1`` (cached: built once, not on every step)."""
    return (*vehicles, *(pedestrian_name(k) for k in range(n)))


class VehicleSignals(NamedTuple):
    """The vehicle's checked action.

    Built on every step, so a named tuple: immutable and typed like a frozen
    dataclass at a quarter of the construction cost.
    """

    acceleration: float  # [m/s^2]
    emergency_brake: bool
    ehmi: int  # Ehmi
    decision: int  # VehicleDecision
    plan: NDArray[np.float64]  # (H, 2) rows (x [m], v [m/s]); rows past plan_length are 0
    plan_length: int


class PedestrianSignals(NamedTuple):
    """The pedestrians' checked actions, stacked over pedestrians (a named tuple, see above)."""

    velocity: NDArray[np.float64]  # (N, 2) [m/s]
    intention: NDArray[np.float64]  # (N,) [-]
    decision: NDArray[np.int64]  # (N,) PedestrianDecision
    plan: NDArray[np.float64]  # (N, H, 2) rows (x, y) [m]; rows past plan_length are 0
    plan_length: NDArray[np.int64]  # (N,)


def _check_fields(name: str, action: Any, allowed: frozenset[str], command: str) -> None:
    if not (type(action) is dict or isinstance(action, Mapping)):
        raise ValueError(f"action of {name} must be a mapping of fields, got {action!r}")
    if not action.keys() <= allowed:
        unknown = sorted(set(action) - allowed)
        raise ValueError(
            f"action of {name} has unknown fields {unknown}; allowed: {sorted(allowed)}"
        )
    if command not in action:
        raise ValueError(f"action of {name} lacks its operational command {command!r}")


def _number(name: str, field: str, value: Any, low: float, high: float) -> float:
    """One number of a Box of shape (1,) (a bare scalar or a one-item list is accepted too)."""
    if type(value) is np.ndarray and value.shape == (1,) and value.dtype.kind == "f":
        number = value.item()  # the space's own form, the usual case: no more tests needed
    else:
        number = _any_number(name, field, value, low, high)
    if not low <= number <= high:  # also rejects NaN
        raise ValueError(f"{name}.{field} must lie in [{low}, {high}], got {number!r}")
    return number


def _any_number(name: str, field: str, value: Any, low: float, high: float) -> float:
    if isinstance(value, (list, tuple)):
        value = np.asarray(value)
    if isinstance(value, np.ndarray):
        if value.size != 1 or value.dtype.kind not in "fiub":
            raise ValueError(f"{name}.{field} must hold one number, got {value!r}")
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name}.{field} must be a number in [{low}, {high}], got {value!r}")
    return float(value)


def _choice(name: str, field: str, value: Any, n: int) -> int:
    """One value of a Discrete(n) space."""
    # a plain int, the usual case, is told apart by its type alone before the isinstance tests
    plain = type(value) is int
    if (
        not plain and isinstance(value, np.ndarray) and value.size == 1
        and value.dtype.kind in "iub"
    ):
        value = value.item()
    if not (plain or isinstance(value, (int, np.integer))) or not 0 <= value < n:
        raise ValueError(f"{name}.{field} must be an integer in [0, {n - 1}], got {value!r}")
    return int(value)


def _velocity(name: str, value: Any, limit: float) -> tuple[float, float]:
    """A velocity (vx, vy) inside the Box [-limit, limit]^2 [m/s]."""
    array = np.asarray(value, dtype=np.float64) if not isinstance(value, np.ndarray) else value
    if array.shape != (2,) or array.dtype.kind not in "fiu":
        raise ValueError(f"{name}.velocity must be two numbers (vx, vy), got {value!r}")
    vx, vy = array.tolist()
    if not (-limit <= vx <= limit and -limit <= vy <= limit):  # also rejects NaN
        raise ValueError(
            f"{name}.velocity components must lie in [{-limit}, {limit}] m/s, got {[vx, vy]}"
        )
    return vx, vy


def _plans(
    names: Sequence[str],
    actions: Sequence[Mapping[str, Any]],
    horizon: int,
    lengths: Sequence[int],
) -> NDArray[np.float64]:
    """Tactical plans ``(len, H, 2)`` with rows past ``plan_length`` zeroed.

    ``lengths`` are the checked ``plan_length`` of each action.
    """
    sending = [i for i, length in enumerate(lengths) if length]
    if not sending:
        return np.zeros((len(names), horizon, 2))
    given = [actions[i].get("plan", ()) for i in sending]
    try:  # stack first and look at each plan only if that fails: the usual case is valid
        stacked = np.array(given, dtype=np.float64)
    except (TypeError, ValueError):
        stacked = None
    if stacked is None or stacked.shape != (len(sending), horizon, 2):
        raise _bad_plan([names[i] for i in sending], given, [lengths[i] for i in sending], horizon)
    sent_lengths = lengths if len(sending) == len(lengths) else [lengths[i] for i in sending]
    if min(sent_lengths) < horizon:  # full plans (the usual case) need no zeroing
        valid = np.arange(horizon)[None, :, None] < np.array(sent_lengths)[:, None, None]
        stacked = np.where(valid, stacked, 0.0)
    finite = np.isfinite(stacked)
    if not np.logical_and.reduce(finite, axis=None):  # .all() without its Python wrapper
        bad = sending[int(np.flatnonzero(~finite.all(axis=(1, 2)))[0])]
        raise ValueError(
            f"{names[bad]}.plan holds a non-finite value in its first {lengths[bad]} rows"
        )
    if len(sending) == len(names):
        return stacked
    plans = np.zeros((len(names), horizon, 2))
    plans[sending] = stacked
    return plans


def _bad_plan(
    names: Sequence[str], plans: Sequence[Any], lengths: Sequence[int], horizon: int
) -> ValueError:
    """The error for the first of ``plans`` that is not an ``(H, 2)`` array of numbers."""
    for name, plan, length in zip(names, plans, lengths, strict=True):
        try:
            shape: object = np.shape(plan)
        except ValueError:  # rows of different lengths
            shape = "rows of different lengths"
        if shape != (horizon, 2):
            return ValueError(
                f"{name}.plan must have shape ({horizon}, 2) when plan_length is "
                f"{length}, got {shape}"
            )
        try:
            np.asarray(plan, dtype=np.float64)
        except (TypeError, ValueError):
            return ValueError(f"{name}.plan must hold numbers, got {repr(plan)[:60]}")
    raise AssertionError("no bad plan among the plans")  # pragma: no cover


def _vehicle_scalars(
    name: str, vehicle: Any, scenario: Scenario
) -> tuple[float, bool, int, int]:
    """The checked acceleration, emergency flag, eHMI and decision of one vehicle's action."""
    v = scenario.vehicle
    _check_fields(name, vehicle, VEHICLE_FIELDS, "acceleration")
    get = vehicle.get
    acceleration = _number(
        name, "acceleration", vehicle["acceleration"], v.min_acceleration, v.max_acceleration
    )
    emergency_brake = bool(_choice(name, "emergency_brake", get("emergency_brake", 0), 2))
    ehmi = _choice(name, "ehmi", get("ehmi", 0), _N_EHMI)
    decision = _choice(name, "decision", get("decision", 0), _N_VEHICLE_DECISIONS)
    return acceleration, emergency_brake, ehmi, decision


def check_actions(
    actions: Mapping[str, Mapping[str, Any]], scenario: Scenario
) -> tuple[VehicleSignals, PedestrianSignals]:
    """Check the actions of the vehicle and of all pedestrians (in pedestrian order).

    Every scalar is checked before any plan, so a bad scalar is reported first;
    the plans of all seats are stacked and checked in one go.
    """
    (vehicle,), pedestrians = check_fleet_actions(actions, scenario)
    return vehicle, pedestrians


def check_fleet_actions(
    actions: Mapping[str, Mapping[str, Any]], scenario: Scenario
) -> tuple[tuple[VehicleSignals, ...], PedestrianSignals]:
    """``check_actions`` for every vehicle of the scenario: one ``VehicleSignals`` each."""
    horizon = scenario.plan_horizon
    vehicles = vehicle_names(scenario.n_vehicles)
    m = len(vehicles)
    scalars = [_vehicle_scalars(name, actions[name], scenario) for name in vehicles]
    v_max = scenario.pedestrian.max_speed
    names = _seat_names(scenario.n_pedestrians, vehicles)
    given = [actions[name] for name in names]
    motions = []  # (vx, vy, intention) of each pedestrian: one array for all three
    decisions = []
    for name, action in zip(names[m:], given[m:], strict=True):
        _check_fields(name, action, PEDESTRIAN_FIELDS, "velocity")
        vx, vy = _velocity(name, action["velocity"], v_max)
        motions.append(
            (vx, vy, _number(name, "intention", action.get("intention", 0.0), 0.0, 1.0))
        )
        decisions.append(_choice(name, "decision", action.get("decision", 0), _N_DECISIONS))
    lengths = [
        _choice(name, "plan_length", action.get("plan_length", 0), horizon + 1)
        for name, action in zip(names, given, strict=True)
    ]
    plans = _plans(names, given, horizon, lengths)
    motion = np.array(motions)
    codes = np.array((decisions, lengths[m:]), dtype=np.int64)
    return (
        tuple(
            VehicleSignals(*scalar, plans[i], lengths[i]) for i, scalar in enumerate(scalars)
        ),
        PedestrianSignals(motion[:, :2], motion[:, 2], codes[0], plans[m:], codes[1]),
    )
