"""The signal bus: delivers each signal only while its level is open on the channel.

The channel between the vehicle and pedestrian ``k`` follows pedestrian ``k``'s
zone at the moment the signal is sent. What is not delivered is dropped: the
receiver sees the silent value (NONE, OFF, intention 0, no plan) and
``channel_open`` tells it the level was closed.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from negotiation.actions import PedestrianSignals, VehicleSignals
from negotiation.levels.signals import Level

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

    """

    channel_open: NDArray[np.int8]
    intention: NDArray[np.float64]
    pedestrian_decision: NDArray[np.int64]
    pedestrian_plan: NDArray[np.float64]
    pedestrian_plan_length: NDArray[np.int64]
    ehmi: NDArray[np.integer]
    vehicle_decision: NDArray[np.integer]
    vehicle_plan_length: NDArray[np.integer]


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
) -> Delivery:
    """Route one step's signals through the channels.

    Args:
        gating_table: ``[zone, level] -> open (1) or closed (0)``, shape ``(3, 4)``.
        zones: ``(N,)`` zones of the pedestrians when the signals were sent.
        vehicle: the vehicle's signals.
        pedestrians: the pedestrians' signals.

    """
    open_ = gating_table.take(zones, axis=0)  # take: a third of the cost of fancy indexing
    # every level open on every channel: everything is delivered (.all() without its wrapper)
    if np.logical_and.reduce(open_, axis=None):
        return Delivery(
            channel_open=open_,
            intention=pedestrians.intention,
            pedestrian_decision=pedestrians.decision,
            pedestrian_plan=pedestrians.plan,
            pedestrian_plan_length=pedestrians.plan_length,
            ehmi=_broadcast(zones.size, vehicle.ehmi),
            vehicle_decision=_broadcast(zones.size, vehicle.decision),
            vehicle_plan_length=_broadcast(zones.size, vehicle.plan_length),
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
    )
