"""Check the agents' actions against their spaces and gather them into arrays.

The fields of an action, the operational command and the bounds come from the signal
table (``negotiation.levels.table``). A signal field may be left out of an action (it is
then silent: NONE, OFF, intention 0, no plan); the operational command may not. Anything
else outside the space, NaN included, is a ``ValueError`` naming the agent, the field and
the value. Scalars are checked per agent in plain Python (cheapest for small values);
tactical plans are stacked and checked at once. The signals the env itself reads
(commands, eHMI, decisions, plans) land in named fields; rows a table adds are checked
from their spaces and land in ``added``, by name.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from negotiation.levels.table import SIGNALS, Role, Signal, SignalTable
from negotiation.scenarios.base import Scenario

VEHICLE = "vehicle"

VEHICLE_FIELDS = SIGNALS.fields(Role.VEHICLE)
PEDESTRIAN_FIELDS = SIGNALS.fields(Role.PEDESTRIAN)

NO_SIGNALS: Mapping[str, Any] = {}
"""The ``added`` signals of a table that adds none (typed read-only; a plain dict pickles)."""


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
    added: Mapping[str, Any] = NO_SIGNALS  # rows a table adds: an int or the Box's array

    def value(self, name: str) -> Any:
        """The sent value of the signal ``name``."""
        return self.added[name] if name in self.added else getattr(self, name)


class PedestrianSignals(NamedTuple):
    """The pedestrians' checked actions, stacked over pedestrians (a named tuple, see above)."""

    velocity: NDArray[np.float64]  # (N, 2) [m/s]
    intention: NDArray[np.float64]  # (N,) [-]
    decision: NDArray[np.int64]  # (N,) PedestrianDecision
    plan: NDArray[np.float64]  # (N, H, 2) rows (x, y) [m]; rows past plan_length are 0
    plan_length: NDArray[np.int64]  # (N,)
    added: Mapping[str, Any] = NO_SIGNALS  # rows a table adds, stacked: (N,) or (N, *shape)

    def value(self, name: str, k: int) -> Any:
        """The value of the signal ``name`` pedestrian ``k`` sent."""
        return (self.added[name] if name in self.added else getattr(self, name))[k]


BUILT_IN = {Role.VEHICLE: frozenset(VehicleSignals._fields) - {"added"},
            Role.PEDESTRIAN: frozenset(PedestrianSignals._fields) - {"added"}}
"""The signals the env reads itself: every table must hold them."""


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


def _bounds(space: spaces.Box) -> tuple[float, float]:
    """The bounds of a Box whose entries share one range."""
    return float(np.min(space.low)), float(np.max(space.high))


class ActionCheck:
    """Checks the actions of the vehicle and of all pedestrians of one scenario.

    Built once per env from the scenario and the signal table: the fields, the commands
    and every bound come from the table's rows.
    """

    __slots__ = ("acceleration", "horizon", "intention", "n_ehmi", "n_emergency_brake",
                 "n_pedestrian_decisions", "n_pedestrians", "n_vehicle_decisions",
                 "pedestrian_added", "pedestrian_fields", "seats", "speed_limit", "vehicle_added",
                 "vehicle_fields", "vehicles")

    def __init__(self, scenario: Scenario, signals: SignalTable = SIGNALS) -> None:
        """Read the fields and bounds of ``signals`` in ``scenario``."""
        for role, needed in BUILT_IN.items():
            missing = sorted(needed - signals.fields(role))
            if missing:
                raise ValueError(
                    f"the signal table lacks the {role.value} signals {missing}; "
                    "the env reads them itself"
                )
        for row in signals.rows:  # the bus silences the built-in signals by multiplying
            if row.name in BUILT_IN[row.sender] and row.silent != 0:
                raise ValueError(
                    f"the built-in {row.sender.value} signal {row.name} must be silent at 0, "
                    f"got {row.silent!r}"
                )
        for role, command in ((Role.VEHICLE, "acceleration"), (Role.PEDESTRIAN, "velocity")):
            if signals.command(role) != command:
                raise ValueError(
                    f"the {role.value}'s command must be {command!r}, got "
                    f"{signals.command(role)!r}"
                )
        rows = {(row.sender, row.name): row.space_of(scenario) for row in signals.rows}
        self.n_pedestrians = scenario.n_pedestrians
        self.vehicles = vehicle_names(scenario.n_vehicles)
        self.seats = _seat_names(self.n_pedestrians, self.vehicles)  # vehicles, then pedestrians
        self.horizon = scenario.plan_horizon
        self.vehicle_fields = signals.fields(Role.VEHICLE)
        self.pedestrian_fields = signals.fields(Role.PEDESTRIAN)
        self.acceleration = _bounds(rows[Role.VEHICLE, "acceleration"])
        self.speed_limit = _bounds(rows[Role.PEDESTRIAN, "velocity"])[1]
        self.intention = _bounds(rows[Role.PEDESTRIAN, "intention"])
        choices = {key: int(space.n) for key, space in rows.items()
                   if isinstance(space, spaces.Discrete)}
        self.n_emergency_brake = choices[Role.VEHICLE, "emergency_brake"]
        self.n_ehmi = choices[Role.VEHICLE, "ehmi"]
        self.n_vehicle_decisions = choices[Role.VEHICLE, "decision"]
        self.n_pedestrian_decisions = choices[Role.PEDESTRIAN, "decision"]
        self.vehicle_added = tuple(
            AddedField.of(row, rows[Role.VEHICLE, row.name]) for row in signals.of(Role.VEHICLE)
            if row.name not in BUILT_IN[Role.VEHICLE])
        self.pedestrian_added = tuple(
            AddedField.of(row, rows[Role.PEDESTRIAN, row.name])
            for row in signals.of(Role.PEDESTRIAN) if row.name not in BUILT_IN[Role.PEDESTRIAN])

    def __call__(
        self, actions: Mapping[str, Mapping[str, Any]]
    ) -> tuple[VehicleSignals, PedestrianSignals]:
        """Check ``actions`` of a scene with one vehicle (see ``every_vehicle``)."""
        (vehicle,), pedestrians = self.every_vehicle(actions)
        return vehicle, pedestrians

    def every_vehicle(
        self, actions: Mapping[str, Mapping[str, Any]]
    ) -> tuple[tuple[VehicleSignals, ...], PedestrianSignals]:
        """Check ``actions``; every scalar before any plan, so a bad scalar is reported first.

        The plans of all seats are stacked and checked in one go. Returns one
        ``VehicleSignals`` per vehicle (in ``vehicle_names`` order) and the pedestrians'.
        """
        horizon = self.horizon
        vehicles = self.vehicles
        m = len(vehicles)
        scalars = list(map(self._vehicle_scalars, vehicles, map(actions.__getitem__, vehicles)))
        v_max = self.speed_limit
        low, high = self.intention
        n_decisions = self.n_pedestrian_decisions
        names = self.seats
        given = list(map(actions.__getitem__, names))
        motions = []  # (vx, vy, intention) of each pedestrian: one array for all three
        decisions = []
        for name, action in zip(names[m:], given[m:], strict=True):
            _check_fields(name, action, self.pedestrian_fields, "velocity")
            vx, vy = _velocity(name, action["velocity"], v_max)
            motions.append(
                (vx, vy, _number(name, "intention", action.get("intention", 0.0), low, high))
            )
            decisions.append(_choice(name, "decision", action.get("decision", 0), n_decisions))
        vehicle_added = (
            [self._vehicle_added(name, actions[name]) for name in vehicles]
            if self.vehicle_added else [NO_SIGNALS] * m
        )
        pedestrian_added = (self._pedestrian_added(names[m:], given[m:])
                            if self.pedestrian_added else NO_SIGNALS)
        lengths = []  # plain loops here, not comprehensions: no frame of their own per step
        for name, action in zip(names, given, strict=True):
            lengths.append(_choice(name, "plan_length", action.get("plan_length", 0), horizon + 1))
        plans = _plans(names, given, horizon, lengths)
        motion = np.array(motions)
        codes = np.array((decisions, lengths[m:]), dtype=np.int64)
        checked = []
        for i in range(m):
            checked.append(VehicleSignals(*scalars[i], plans[i], lengths[i], vehicle_added[i]))
        return (
            tuple(checked),
            PedestrianSignals(motion[:, :2], motion[:, 2], codes[0], plans[m:], codes[1],
                              pedestrian_added),
        )

    def _vehicle_scalars(self, name: str, vehicle: Any) -> tuple[float, bool, int, int]:
        """The checked acceleration, emergency flag, eHMI and decision of one vehicle."""
        _check_fields(name, vehicle, self.vehicle_fields, "acceleration")
        get = vehicle.get
        acceleration = _number(name, "acceleration", vehicle["acceleration"],
                               *self.acceleration)
        emergency_brake = bool(_choice(name, "emergency_brake", get("emergency_brake", 0),
                                       self.n_emergency_brake))
        ehmi = _choice(name, "ehmi", get("ehmi", 0), self.n_ehmi)
        decision = _choice(name, "decision", get("decision", 0), self.n_vehicle_decisions)
        return acceleration, emergency_brake, ehmi, decision

    def _vehicle_added(self, name: str, action: Mapping[str, Any]) -> Mapping[str, Any]:
        return {field.row.name: _signal(name, field, action) for field in self.vehicle_added}

    def _pedestrian_added(
        self, names: Sequence[str], actions: Sequence[Mapping[str, Any]]
    ) -> Mapping[str, Any]:
        added = {}
        for field in self.pedestrian_added:
            values = [_signal(name, field, action)
                      for name, action in zip(names, actions, strict=True)]
            added[field.row.name] = _stacked(values, field.space)
        return added


class AddedField(NamedTuple):
    """A row the env does not read itself, with what checking its value needs (built once)."""

    row: Signal
    space: spaces.Box | spaces.Discrete
    silent: Any  # the silent value, read-only: a value left out is this very object
    low: float  # the bounds of a Box (0 for a Discrete)
    high: float

    @classmethod
    def of(cls, row: Signal, space: spaces.Box | spaces.Discrete) -> AddedField:
        """The field of ``row``, whose space is ``space``."""
        silent = silent_of(row, space)
        if isinstance(silent, np.ndarray):
            silent.flags.writeable = False
        low, high = _bounds(space) if isinstance(space, spaces.Box) else (0.0, 0.0)
        return cls(row, space, silent, low, high)


def silent_of(row: Signal, space: spaces.Box | spaces.Discrete) -> Any:
    """The silent value of ``row`` in the form of ``space``."""
    if isinstance(space, spaces.Discrete):
        return int(row.silent)
    return np.full(space.shape, row.silent, dtype=np.float64)


def _signal(name: str, field: AddedField, action: Mapping[str, Any]) -> Any:
    """The checked value of an added signal: an ``int``, or an array of the Box's shape."""
    row, space, silent, low, high = field
    value = action.get(row.name, silent)
    if value is silent:  # left out: nothing to check
        return silent
    if isinstance(space, spaces.Discrete):
        return _choice(name, row.name, value, int(space.n))
    if space.shape == (1,):
        return np.array([_number(name, row.name, value, low, high)])
    try:  # a copy: the sender may change its own array after sending it
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}.{row.name} must hold numbers, got {repr(value)[:60]}") from None
    if array.shape != space.shape:
        raise ValueError(f"{name}.{row.name} must have shape {space.shape}, got {array.shape}")
    inside = (array >= space.low) & (array <= space.high)  # also rejects NaN
    if not np.logical_and.reduce(inside, axis=None):  # .all() without its Python wrapper
        raise ValueError(f"{name}.{row.name} must lie in [{low}, {high}], got {array.tolist()}")
    return array


def _stacked(values: Sequence[Any], space: spaces.Box | spaces.Discrete) -> NDArray[Any]:
    """Values of all pedestrians: ``(N,)`` for a choice or one number, else ``(N, *shape)``."""
    if isinstance(space, spaces.Discrete):
        return np.array(values, dtype=np.int64)
    stacked = np.stack(values)
    return stacked[:, 0] if space.shape == (1,) else stacked


def stacked_silent(row: Signal, space: spaces.Box | spaces.Discrete, n: int) -> NDArray[Any]:
    """The silent value of ``row`` for ``n`` senders, stacked as ``_stacked`` stacks them."""
    return _stacked([silent_of(row, space)] * n, space)


def silent_signals(
    scenario: Scenario, signals: SignalTable = SIGNALS
) -> tuple[VehicleSignals, PedestrianSignals]:
    """Everybody silent: every signal at its silent value (the env's reset)."""
    n = scenario.n_pedestrians
    vehicle = {row.name: silent_of(row, row.space_of(scenario))
               for row in signals.of(Role.VEHICLE)}
    pedestrians = {row.name: stacked_silent(row, row.space_of(scenario), n)
                   for row in signals.of(Role.PEDESTRIAN)}
    vehicle["acceleration"] = float(vehicle["acceleration"][0])
    vehicle_added = {name: vehicle.pop(name) for name in list(vehicle)
                     if name not in BUILT_IN[Role.VEHICLE]}
    pedestrian_added = {name: pedestrians.pop(name) for name in list(pedestrians)
                        if name not in BUILT_IN[Role.PEDESTRIAN]}
    return (VehicleSignals(**vehicle, added=vehicle_added or NO_SIGNALS),
            PedestrianSignals(**pedestrians, added=pedestrian_added or NO_SIGNALS))


def check_actions(
    actions: Mapping[str, Mapping[str, Any]], scenario: Scenario,
    signals: SignalTable = SIGNALS,
) -> tuple[VehicleSignals, PedestrianSignals]:
    """Check the actions of the vehicle and of all pedestrians (in pedestrian order).

    Builds an :class:`ActionCheck` per call; the env builds one once.
    """
    return ActionCheck(scenario, signals)(actions)
