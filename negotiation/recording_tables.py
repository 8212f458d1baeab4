"""What a recording holds besides the scene: one table of time series, one of level messages.

A new series or a new message is one entry here. A series entry names its quantity (the
entity ``series/<quantity>`` and a view of its own), its unit, whose values it holds (the
vehicles, the pedestrians, or both) and, unless each owner's own colour is wanted, a colour.
A message entry names its level, its senders and what a sender sent; the messages of the
signals are derived from the signal table (each row says how its value reads), so a new
signal needs no entry here. The recorder adds the sender's name, to whom the message was
delivered or where it was dropped, and logs it only when it changes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any, TypeVar

import numpy as np

from negotiation.actions import pedestrian_name, vehicle_names
from negotiation.levels.signals import Level
from negotiation.levels.table import SIGNALS, ReadsAs, Role, SignalTable, read_out
from negotiation.observers import StepRecord
from negotiation.recording_layout import Rgba, pedestrian_colour, vehicle_colour
from negotiation.shield import REASON_NAMES

T = TypeVar("T")  # what ``Owners`` selects: names or colours


class Owners(Enum):
    """Whose values a series holds, or who sends a message."""

    VEHICLES = "vehicles"
    PEDESTRIANS = "pedestrians"
    AGENTS = "agents"  # the vehicles, then the pedestrians

    def names(self, n_pedestrians: int, n_vehicles: int = 1) -> list[str]:
        """Agent names in the order of the values."""
        return self._select(list(vehicle_names(n_vehicles)),
                            [pedestrian_name(k) for k in range(n_pedestrians)])

    def colours(self, n_pedestrians: int, n_vehicles: int = 1) -> list[Rgba]:
        """Each owner's own colour, in the order of :meth:`names`."""
        return self._select([vehicle_colour(m) for m in range(n_vehicles)],
                            [pedestrian_colour(k) for k in range(n_pedestrians)])

    def _select(self, vehicles: list[T], pedestrians: list[T]) -> list[T]:
        if self is Owners.VEHICLES:
            return vehicles
        if self is Owners.PEDESTRIANS:
            return pedestrians
        return vehicles + pedestrians


@dataclass(frozen=True, slots=True)
class Series:
    """One recorded quantity over time.

    Attributes:
        quantity: entity ``series/<quantity>`` and the name of its view.
        unit: the unit, shown in the view's and every series' name.
        owners: whose values ``values`` returns, in :meth:`Owners.names` order.
        values: a step's values, one per owner.
        colour: one colour for all its series; ``None``: each owner's own colour.
    """

    quantity: str
    unit: str
    owners: Owners
    values: Callable[[StepRecord], Sequence[float] | np.ndarray]
    colour: Rgba | None = None


def _speeds(record: StepRecord) -> list[float]:
    velocities = record.world.velocities
    return [*record.world.vehicles[:, 1].tolist(),
            *np.hypot(velocities[:, 0], velocities[:, 1]).tolist()]


SERIES: tuple[Series, ...] = (
    Series("speed", "m/s", Owners.AGENTS, _speeds),
    Series("acceleration", "m/s²", Owners.VEHICLES,
           lambda record: record.world.vehicles[:, 2].tolist()),
    Series("ttc", "s", Owners.PEDESTRIANS, lambda record: record.ttc),
    Series("clearance", "m", Owners.PEDESTRIANS, lambda record: record.clearance),
    Series("intention", "1", Owners.PEDESTRIANS, lambda record: record.pedestrians.intention),
)
"""The recorded time series; ``recording_layout.SERIES_VIEWS`` lists their views."""


@dataclass(frozen=True, slots=True)
class Message:
    """What one kind of sender sends on one level, as a line of text.

    Attributes:
        level: the level (its text panel, and whether the zones let it through).
        senders: ``VEHICLES`` (to every pedestrian) or ``PEDESTRIANS`` (each to the vehicles).
        content: what sender ``k`` sent this step (without its name); ``None``: nothing. A
            vehicle's message reads the record's single-vehicle fields (``vehicle``,
            ``delivery``, ``shield``): the recorder hands it that vehicle's view.
        gated: whether the line says to whom it was delivered and where it was dropped;
            ``False`` for notes that are not signals (nothing to deliver).
        alarm: whether this step's line is a warning even though it was delivered
            (``None``: never).
    """

    level: Level
    senders: Owners
    content: Callable[[StepRecord, int], str | None]
    gated: bool = True
    alarm: Callable[[StepRecord, int], bool] | None = None


SENDERS = {Role.VEHICLE: Owners.VEHICLES, Role.PEDESTRIAN: Owners.PEDESTRIANS}
"""The owners of each role's messages."""


def _sent_text(
    role: Role, readers: tuple[tuple[str, ReadsAs], ...]
) -> Callable[[StepRecord, int], str]:
    """What sender ``k`` of ``role`` sent, read by ``readers`` (``SignalTable.readers``)."""
    def vehicle(record: StepRecord, k: int) -> str:
        return read_out(readers, record.vehicle.value, record.scenario) or "nothing sent"

    def pedestrian(record: StepRecord, k: int) -> str:
        pedestrians = record.pedestrians

        def value(name: str) -> Any:
            return pedestrians.value(name, k)
        return read_out(readers, value, record.scenario) or "nothing sent"
    return vehicle if role is Role.VEHICLE else pedestrian


_SHIELD_REASONS = {"on_path": "a pedestrian is in the path band",
                   "constant_velocity": "a pedestrian's observed velocity brings it into the band",
                   "worst_case": "a pedestrian at worst-case speed would enter the band"}


def _shield(record: StepRecord, k: int) -> str:
    verdict = record.shield
    if not verdict.overridden:
        return "safety shield: command passed"
    brake = "EMERGENCY BRAKE" if verdict.emergency else "full braking"
    who = pedestrian_name(verdict.pedestrian) if verdict.pedestrian >= 0 else "a pedestrian"
    reason = _SHIELD_REASONS[REASON_NAMES[verdict.reason]].replace("a pedestrian", who, 1)
    return f"SAFETY SHIELD OVERRIDE: {brake}, {reason}"


SHIELD_MESSAGE = Message(Level.OPERATIONAL, Owners.VEHICLES, _shield, gated=False,
                         alarm=lambda record, k: record.shield.overridden)
"""The safety shield's note on the operational level (not a signal: nothing to deliver)."""


def messages(signals: SignalTable) -> tuple[Message, ...]:
    """The level messages of a signal table: per level, the vehicles' then the pedestrians'.

    A message joins the texts of the rows its sender sends on that level; the shield's
    note comes last.
    """
    sent = tuple(
        Message(level, SENDERS[role], _sent_text(role, signals.readers(role, level)))
        for level in Level for role in Role if signals.readers(role, level)
    )
    return (*sent, SHIELD_MESSAGE)


MESSAGES = messages(SIGNALS)
"""The recorded level messages of the built-in signals, one line per sender, logged when the
line changes."""
