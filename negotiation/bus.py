"""The signal bus: delivers each signal only while its level is open on the channel.

There is one channel per (vehicle, pedestrian) pair; the channel between vehicle ``m``
and pedestrian ``k`` follows pedestrian ``k``'s zone at the moment the signal is sent
(``deliver_each``: one ``Delivery`` per vehicle, over its channels to every pedestrian).
What is not delivered is dropped: the receiver sees the silent value (NONE, OFF,
intention 0, no plan) and ``channel_open`` tells it the level was closed. Each signal goes
on the level its row of the signal table names: the built-in ones by the fields below, the
rows a table adds by name in ``to_vehicle`` and ``to_pedestrians``.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from negotiation.actions import NO_SIGNALS, PedestrianSignals, VehicleSignals
from negotiation.levels.signals import Level
from negotiation.levels.table import Role, Signal

COOPERATION = int(Level.COOPERATION)
STRATEGIC = int(Level.STRATEGIC)
TACTICAL = int(Level.TACTICAL)
OPERATIONAL = int(Level.OPERATIONAL)


class Delivery(NamedTuple):
    """What reached each side in one step (a named tuple: built on every step).

    Attributes:
        channel_open: ``(N, 4)`` levels open (1) on each vehicle-pedestrian channel.
        intention: ``(N,)`` intentions that reached the vehicle [-].
        pedestrian_decision: ``(N,)`` pedestrian decisions that reached the vehicle.
        pedestrian_plan: ``(N, H, 2)`` pedestrian plans that reached the vehicle.
        pedestrian_plan_length: ``(N,)`` valid rows of those plans.
        ehmi: ``(N,)`` the vehicle's eHMI state as each pedestrian received it.
        vehicle_decision: ``(N,)`` the vehicle's decision as each pedestrian received it.
        vehicle_plan_length: ``(N,)`` valid rows of the vehicle's plan as received.
        to_vehicle: the pedestrians' added signals that reached the vehicle, by name:
            ``(N,)`` or ``(N, *shape)``.
        to_pedestrians: the vehicle's added signals as each pedestrian received them, by
            name: ``(N,)`` or ``(N, *shape)``.

    """

    channel_open: NDArray[np.int8]
    intention: NDArray[np.float64]
    pedestrian_decision: NDArray[np.int64]
    pedestrian_plan: NDArray[np.float64]
    pedestrian_plan_length: NDArray[np.int64]
    ehmi: NDArray[np.integer]
    vehicle_decision: NDArray[np.integer]
    vehicle_plan_length: NDArray[np.integer]
    to_vehicle: Mapping[str, NDArray[Any]] = NO_SIGNALS
    to_pedestrians: Mapping[str, NDArray[Any]] = NO_SIGNALS


@functools.lru_cache(maxsize=256)
def _broadcast(n: int, value: int) -> NDArray[np.int64]:
    """``(n,)`` read-only copies of ``value``, built once: a vehicle's signals change seldom."""
    array = np.full(n, value, dtype=np.int64)
    array.flags.writeable = False
    return array


def deliver(
    gating_table: NDArray[np.int8],
    zones: NDArray[np.int64],
    vehicle: VehicleSignals,
    pedestrians: PedestrianSignals,
    added: Sequence[Signal] = (),
) -> Delivery:
    """Route one step's signals through the channels.

    Args:
        gating_table: ``[zone, level] -> open (1) or closed (0)``, shape ``(3, 4)``.
        zones: ``(N,)`` zones of the pedestrians when the signals were sent.
        vehicle: the vehicle's signals.
        pedestrians: the pedestrians' signals.
        added: the rows a signal table adds to the built-in ones (both roles).

    """
    open_ = gating_table.take(zones, axis=0)  # take: a third of the cost of fancy indexing
    # every level open on every channel: everything is delivered (.all() without its wrapper)
    every_level = bool(np.logical_and.reduce(open_, axis=None))
    to_vehicle, to_pedestrians = (
        _gated(added, open_, vehicle, pedestrians, every_level) if added
        else (NO_SIGNALS, NO_SIGNALS)
    )
    if every_level:
        return Delivery(
            channel_open=open_,
            intention=pedestrians.intention,
            pedestrian_decision=pedestrians.decision,
            pedestrian_plan=pedestrians.plan,
            pedestrian_plan_length=pedestrians.plan_length,
            ehmi=_broadcast(zones.size, vehicle.ehmi),
            vehicle_decision=_broadcast(zones.size, vehicle.decision),
            vehicle_plan_length=_broadcast(zones.size, vehicle.plan_length),
            to_vehicle=to_vehicle,
            to_pedestrians=to_pedestrians,
        )
    cooperation = open_[:, COOPERATION]
    strategic = open_[:, STRATEGIC]
    tactical = open_[:, TACTICAL]
    # multiplying by the open mask silences what a closed level would carry
    return Delivery(
        channel_open=open_,
        intention=pedestrians.intention * cooperation,
        pedestrian_decision=pedestrians.decision * strategic,
        pedestrian_plan=pedestrians.plan * tactical[:, None, None],
        pedestrian_plan_length=pedestrians.plan_length * tactical,
        ehmi=cooperation * vehicle.ehmi,
        vehicle_decision=strategic * vehicle.decision,
        vehicle_plan_length=tactical * vehicle.plan_length,
        to_vehicle=to_vehicle,
        to_pedestrians=to_pedestrians,
    )


def deliver_each(
    gating_table: NDArray[np.int8],
    zones: NDArray[np.int64],
    vehicles: Sequence[VehicleSignals],
    pedestrians: PedestrianSignals,
    added: Sequence[Signal] = (),
) -> tuple[Delivery, ...]:
    """Route one step's signals of every vehicle: one ``Delivery`` per vehicle, in order.

    Delivery ``m`` holds the channels between vehicle ``m`` and each pedestrian: what
    reached vehicle ``m`` and what each pedestrian received from it (see ``deliver``).
    """
    return tuple([
        deliver(gating_table, zones, vehicle, pedestrians, added) for vehicle in vehicles
    ])


def _gated(
    rows: Sequence[Signal],
    open_: NDArray[np.int8],
    vehicle: VehicleSignals,
    pedestrians: PedestrianSignals,
    every_level: bool,
) -> tuple[dict[str, NDArray[Any]], dict[str, NDArray[Any]]]:
    """The added signals per channel: sent where their level is open, silent elsewhere.

    ``every_level``: every level is open on every channel (nothing to silence).
    """
    n = open_.shape[0]
    to_vehicle: dict[str, NDArray[Any]] = {}
    to_pedestrians: dict[str, NDArray[Any]] = {}
    for row in rows:
        if row.sender is Role.VEHICLE:
            sent = np.asarray(vehicle.added[row.name])
            # a per-pedestrian row holds each channel's entry; any other goes to every channel
            value = sent if row.per_pedestrian else np.broadcast_to(sent, (n, *sent.shape))
            received = to_pedestrians
        else:
            value = pedestrians.added[row.name]
            received = to_vehicle
        level_open = open_[:, row.level]
        if every_level or np.logical_and.reduce(level_open):  # open on every channel
            received[row.name] = value
            continue
        is_open = level_open.astype(bool).reshape((n,) + (1,) * (value.ndim - 1))
        received[row.name] = np.where(is_open, value, np.asarray(row.silent, dtype=value.dtype))
    return to_vehicle, to_pedestrians
