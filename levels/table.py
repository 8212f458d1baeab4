"""The signal table: one row per signal, the one place that lists them.

A row names the signal, its sender's role, its level, its gymnasium space (bounds may
come from the scenario: the vehicle's acceleration limits, the pedestrian's top speed,
the plan horizon), its silent value, how a value reads in a recording and whether it is
the sender's operational command (which may not be left out of an action). The action
check, the spaces, the silent values, the bus's zone masking, the recorder's text and
the play HUD are derived from the table; a new signal is a new row::

    horn = Signal("horn", Role.VEHICLE, Level.COOPERATION, flag_space, reads=horn_text)
    env = SharedSpaceEnv("crossing", signals=SIGNALS.with_rows(horn))

(Give rows module-level functions, not lambdas, if the env must pickle: Ray, copies.)

A receiver observes every signal of the other role except the operational command
(which it sees as motion in the states), under the signal's name: a vehicle's signal as
the row's space, the pedestrians' signals stacked over the pedestrians. A vehicle row
marked ``per_pedestrian`` says something different to each pedestrian: its value holds
one entry per pedestrian along the first axis, the channel to pedestrian ``k`` carries
entry ``k``, and a pedestrian observes one entry (``Signal.received_space_of``). The
built-in ``belief`` is one: the vehicle's belief about each pedestrian's behaviour.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces

from negotiation.levels.signals import Ehmi, Level, PedestrianDecision, VehicleDecision

if TYPE_CHECKING:
    from negotiation.scenarios.base import Scenario

SpaceOf = Callable[["Scenario"], spaces.Space[Any]]
"""The signal's space for a scenario (``Box`` or ``Discrete``)."""
ReadsAs = Callable[[Any, "Scenario"], str]
"""The text of one sent value; ``""`` says nothing (it is left out of the line)."""


class Role(Enum):
    """Who sends a signal."""

    VEHICLE = "vehicle"
    PEDESTRIAN = "pedestrian"

    @property
    def other(self) -> Role:
        """The role that receives this role's signals."""
        return Role.PEDESTRIAN if self is Role.VEHICLE else Role.VEHICLE


@dataclass(frozen=True, slots=True)
class Signal:
    """One signal: a field of its sender's action and of its receivers' observations.

    Attributes:
        name: the field's name in the action and in the receivers' observations.
        sender: the role that sends it.
        level: the level that carries it (the bus delivers it while that level is open).
        space: its space for a scenario; a ``Box`` or a ``Discrete``.
        silent: the value of every entry when it is not sent or the bus dropped it.
        reads: the text of a sent value in a recording and the play HUD; ``None``: the
            signal has no text of its own (a plan's rows: its length tells).
        command: the sender's operational command: it may not be left out of an action
            and is observed as motion, not as a signal.
        per_pedestrian: a vehicle's row whose value holds one entry per pedestrian along
            the first axis of its ``Box``; the channel to pedestrian ``k`` carries entry
            ``k`` (``False``: every pedestrian receives the whole value).
    """

    name: str
    sender: Role
    level: Level
    space: SpaceOf
    silent: float = 0.0
    reads: ReadsAs | None = None
    command: bool = False
    per_pedestrian: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise ValueError(f"Signal.name must be an identifier, got {self.name!r}")
        if not isinstance(self.sender, Role):
            raise ValueError(f"Signal.sender of {self.name} must be a Role, got {self.sender!r}")
        if not isinstance(self.level, Level):
            raise ValueError(f"Signal.level of {self.name} must be a Level, got {self.level!r}")
        if self.command and self.level is not Level.OPERATIONAL:
            raise ValueError(
                f"Signal {self.name} is a command on the {self.level.label} level; "
                "a command must be on the operational level"
            )
        if not np.isfinite(self.silent):
            raise ValueError(f"Signal.silent of {self.name} must be finite, got {self.silent!r}")
        if self.per_pedestrian and (self.sender is not Role.VEHICLE or self.command):
            raise ValueError(
                f"Signal {self.name} is per_pedestrian: only a vehicle's signal that is not "
                "its command can say something different to each pedestrian"
            )

    def space_of(self, scenario: Scenario) -> spaces.Box | spaces.Discrete:
        """The signal's space in ``scenario`` (``ValueError`` for another kind of space).

        A ``per_pedestrian`` row's space must be a ``Box`` of ``N`` entries along its first
        axis, ``N`` the scenario's pedestrians.
        """
        space = self.space(scenario)
        if not isinstance(space, (spaces.Box, spaces.Discrete)):
            raise ValueError(
                f"the space of signal {self.name} must be a Box or a Discrete, got {space!r}"
            )
        n = scenario.n_pedestrians
        if self.per_pedestrian and not (
            isinstance(space, spaces.Box) and len(space.shape) >= 2 and space.shape[0] == n
        ):
            raise ValueError(
                f"the space of per_pedestrian signal {self.name} must be a Box of shape "
                f"({n}, ...): one entry per pedestrian, got {space!r}"
            )
        return space

    def received_space_of(self, scenario: Scenario) -> spaces.Box | spaces.Discrete:
        """What one receiver observes of the signal: one entry of a ``per_pedestrian`` row."""
        space = self.space_of(scenario)
        if not self.per_pedestrian:
            return space
        assert isinstance(space, spaces.Box)  # space_of holds it
        return spaces.Box(low=space.low[0], high=space.high[0], dtype=space.dtype)

    def silent_value(self, scenario: Scenario) -> Any:
        """The silent value in the space's form: an ``int`` or an array of the Box's shape."""
        space = self.space_of(scenario)
        if isinstance(space, spaces.Discrete):
            return int(self.silent)
        return np.full(space.shape, self.silent, dtype=space.dtype)


@dataclass(frozen=True)
class SignalTable:
    """The signals of both roles, one row each; derived views are computed once."""

    rows: tuple[Signal, ...]

    def __post_init__(self) -> None:
        seen: set[tuple[Role, str]] = set()
        for row in self.rows:
            if not isinstance(row, Signal):
                raise ValueError(f"SignalTable rows must be Signal rows, got {row!r}")
            key = (row.sender, row.name)
            if key in seen:
                raise ValueError(
                    f"SignalTable has two {row.sender.value} signals named {row.name!r}"
                )
            seen.add(key)
        for role in Role:
            commands = [row.name for row in self.rows if row.sender is role and row.command]
            if len(commands) != 1:
                raise ValueError(
                    f"SignalTable must give the {role.value} exactly one command, got {commands}"
                )

    def with_rows(self, *rows: Signal) -> SignalTable:
        """This table with ``rows`` added."""
        return SignalTable((*self.rows, *rows))

    def of(self, role: Role) -> tuple[Signal, ...]:
        """The rows ``role`` sends, in table order."""
        return self._by_role[role]

    def fields(self, role: Role) -> frozenset[str]:
        """The field names of ``role``'s action."""
        return self._fields[role]

    def command(self, role: Role) -> str:
        """The name of ``role``'s operational command."""
        return self._commands[role]

    def received(self, role: Role) -> tuple[Signal, ...]:
        """The rows ``role`` observes: the other role's signals but its command."""
        return tuple(row for row in self.of(role.other) if not row.command)

    def on_level(self, role: Role, level: Level) -> tuple[Signal, ...]:
        """The rows ``role`` sends on ``level``, in table order."""
        return tuple(row for row in self.of(role) if row.level is level)

    def readers(self, role: Role, level: Level) -> tuple[tuple[str, ReadsAs], ...]:
        """``(name, reads)`` of the rows with text ``role`` sends on ``level``, in table order."""
        return tuple((row.name, row.reads) for row in self.on_level(role, level)
                     if row.reads is not None)

    def text(
        self, role: Role, level: Level, value: Callable[[str], Any], scenario: Scenario
    ) -> str:
        """What a ``role`` sender sent on ``level``: its rows' texts joined by ``", "``.

        ``value(name)`` gives the sender's value of the signal ``name``.
        """
        return read_out(self.readers(role, level), value, scenario)

    @functools.cached_property
    def _by_role(self) -> dict[Role, tuple[Signal, ...]]:
        return {role: tuple(row for row in self.rows if row.sender is role) for role in Role}

    @functools.cached_property
    def _fields(self) -> dict[Role, frozenset[str]]:
        return {role: frozenset(row.name for row in self.of(role)) for role in Role}

    @functools.cached_property
    def _commands(self) -> dict[Role, str]:
        return {role: next(row.name for row in self.of(role) if row.command) for role in Role}


def read_out(
    readers: tuple[tuple[str, ReadsAs], ...], value: Callable[[str], Any], scenario: Scenario
) -> str:
    """The texts of ``readers`` (see ``SignalTable.readers``) for one sender, joined by ", "."""
    if len(readers) == 1:  # the usual case: one row on the level
        name, reads = readers[0]
        return reads(value(name), scenario)
    texts = [reads(value(name), scenario) for name, reads in readers]
    return ", ".join([text for text in texts if text])


def number_space(low: float, high: float) -> spaces.Box:
    """One number in ``[low, high]``: a ``Box`` of shape ``(1,)``."""
    return spaces.Box(low=low, high=high, shape=(1,), dtype=np.float64)


def choice_space(choices: Iterable[Any]) -> spaces.Discrete:
    """One of ``choices`` (an ``IntEnum``): a ``Discrete`` of their number."""
    return spaces.Discrete(len(list(choices)))


def plan_space(scenario: Scenario) -> spaces.Box:
    """A tactical plan: ``(H, 2)`` unbounded rows, ``H`` the scenario's plan horizon."""
    return spaces.Box(low=-np.inf, high=np.inf, shape=(scenario.plan_horizon, 2),
                      dtype=np.float64)


def plan_length_space(scenario: Scenario) -> spaces.Discrete:
    """The valid rows of a tactical plan: ``0 … H``."""
    return spaces.Discrete(scenario.plan_horizon + 1)


def signed(value: float) -> str:
    """``+0.3``, ``-1.2``; never ``-0.0``."""
    return f"{round(float(value), 1) + 0.0:+.1f}"


VEHICLE_DECISION_TEXT = {VehicleDecision.NONE: "no decision",
                         VehicleDecision.YIELD: "YIELD (I yield)",
                         VehicleDecision.GO: "GO (I go)"}
PEDESTRIAN_DECISION_TEXT = {PedestrianDecision.NONE: "no decision",
                            PedestrianDecision.CROSS: "CROSS (I cross)",
                            PedestrianDecision.WAIT: "WAIT (I wait)"}


def _ehmi_space(scenario: Scenario) -> spaces.Discrete:
    return choice_space(Ehmi)


def _ehmi(value: Any, scenario: Scenario) -> str:
    return f"eHMI {Ehmi(int(value)).name}"


def _intention_space(scenario: Scenario) -> spaces.Box:
    return number_space(0.0, 1.0)  # I_ped [-]


def _intention(value: Any, scenario: Scenario) -> str:
    return f"intention {float(value):.2f}"


def _vehicle_decision_space(scenario: Scenario) -> spaces.Discrete:
    return choice_space(VehicleDecision)


def _vehicle_decision(value: Any, scenario: Scenario) -> str:
    return VEHICLE_DECISION_TEXT[VehicleDecision(int(value))]


def _pedestrian_decision_space(scenario: Scenario) -> spaces.Discrete:
    return choice_space(PedestrianDecision)


def _pedestrian_decision(value: Any, scenario: Scenario) -> str:
    return PEDESTRIAN_DECISION_TEXT[PedestrianDecision(int(value))]


def _speed_plan(length: Any, scenario: Scenario) -> str:
    steps = int(length)
    return f"speed plan, {steps} steps ({steps * scenario.dt:.1f} s)" if steps else "no plan"


def _path(length: Any, scenario: Scenario) -> str:
    points = int(length)
    return f"path, {points} points ({points * scenario.dt:.1f} s)" if points else "no path"


BELIEF_HYPOTHESES = ("interactive", "non-reactive", "waiting")
"""The hypotheses of the vehicle's belief about a pedestrian's behaviour, in column order:
it reacts to the vehicle, it keeps its velocity whatever the vehicle does, it waits at
the kerb (``negotiation.agents.belief``)."""


def _belief_space(scenario: Scenario) -> spaces.Box:
    # [-] per pedestrian, the probability of each hypothesis
    shape = (scenario.n_pedestrians, len(BELIEF_HYPOTHESES))
    return spaces.Box(low=0.0, high=1.0, shape=shape, dtype=np.float64)


def _belief(value: Any, scenario: Scenario) -> str:
    """``belief pedestrian_0: waiting``: per entry, its most probable hypothesis.

    The leader changes seldom, so a recording's cooperation line changes only when the
    vehicle's reading of a pedestrian does; the probabilities are plotted per pedestrian
    (``series/belief``). Silent entries (all 0) say nothing.
    """
    rows = np.asarray(value).tolist()  # plain floats: a row of three is faster in Python
    return ", ".join([
        f"belief pedestrian_{k}: {BELIEF_HYPOTHESES[row.index(max(row))]}"  # the first max
        for k, row in enumerate(rows) if any(row)
    ])


def _acceleration_space(scenario: Scenario) -> spaces.Box:
    vehicle = scenario.vehicle
    return number_space(vehicle.min_acceleration, vehicle.max_acceleration)  # [m/s^2]


def _acceleration(value: Any, scenario: Scenario) -> str:
    return f"acceleration {signed(value)} m/s²"


def flag_space(scenario: Scenario) -> spaces.Discrete:
    """A flag: 0 (off) or 1 (on)."""
    return spaces.Discrete(2)


def _emergency_brake(value: Any, scenario: Scenario) -> str:
    return "EMERGENCY BRAKE" if value else ""


def _velocity_space(scenario: Scenario) -> spaces.Box:
    limit = scenario.pedestrian.max_speed
    return spaces.Box(-limit, limit, shape=(2,), dtype=np.float64)  # (vx, vy) [m/s]


def _velocity(value: Any, scenario: Scenario) -> str:
    vx, vy = value
    return f"velocity ({signed(vx)}, {signed(vy)}) m/s"


SIGNALS = SignalTable((
    # cooperation: "I see you", how the vehicle reads each pedestrian (all 0: it says
    # nothing, told apart from a uniform belief) and the pedestrian's intention I_ped
    Signal("ehmi", Role.VEHICLE, Level.COOPERATION, _ehmi_space, reads=_ehmi),
    Signal("belief", Role.VEHICLE, Level.COOPERATION, _belief_space, reads=_belief,
           per_pedestrian=True),
    Signal("intention", Role.PEDESTRIAN, Level.COOPERATION, _intention_space, reads=_intention),
    # strategic: who goes first
    Signal("decision", Role.VEHICLE, Level.STRATEGIC, _vehicle_decision_space,
           reads=_vehicle_decision),
    Signal("decision", Role.PEDESTRIAN, Level.STRATEGIC, _pedestrian_decision_space,
           reads=_pedestrian_decision),
    # tactical: rows (x [m], v [m/s]) of the vehicle, (x, y) [m] of a pedestrian
    Signal("plan", Role.VEHICLE, Level.TACTICAL, plan_space),
    Signal("plan_length", Role.VEHICLE, Level.TACTICAL, plan_length_space, reads=_speed_plan),
    Signal("plan", Role.PEDESTRIAN, Level.TACTICAL, plan_space),
    Signal("plan_length", Role.PEDESTRIAN, Level.TACTICAL, plan_length_space, reads=_path),
    # operational: the commands, and the vehicle's emergency-brake flag
    Signal("acceleration", Role.VEHICLE, Level.OPERATIONAL, _acceleration_space,
           reads=_acceleration, command=True),
    Signal("emergency_brake", Role.VEHICLE, Level.OPERATIONAL, flag_space,
           reads=_emergency_brake),
    Signal("velocity", Role.PEDESTRIAN, Level.OPERATIONAL, _velocity_space, reads=_velocity,
           command=True),
))
"""The built-in signals of the four levels (see ``negotiation.levels.signals``)."""
