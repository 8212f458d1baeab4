"""Several vehicles: the spaces of a scene with M > 1 vehicles.

With one vehicle the spaces are those of ``negotiation.spaces``, unchanged. With several,
every vehicle observes as a single vehicle does, in its own path frame, plus ``vehicles``:
the world rows of all vehicles. A pedestrian sees ``vehicles`` instead of ``vehicle``, and
each signal it receives from the vehicles (and ``channel_open``) gains a leading axis of
length M: one entry per (vehicle, pedestrian) channel.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

POSE_FIELDS = ("x", "y", "heading", "speed", "acceleration")
"""Columns of a vehicle's world row: [m], [m], [rad], [m/s], [m/s^2]."""

PER_VEHICLE = ("channel_open", "ehmi", "decision", "plan", "plan_length", "emergency_brake")
"""The fields of a pedestrian's observation that come from each vehicle's channel."""


def poses_space(m: int) -> spaces.Box:
    """``(M, 5)`` world rows of the vehicles (``POSE_FIELDS``)."""
    return spaces.Box(low=-np.inf, high=np.inf, shape=(m, len(POSE_FIELDS)), dtype=np.float64)


def stacked(space: spaces.Space[Any], m: int) -> spaces.Space[Any]:
    """``space`` repeated over ``m`` vehicles along a new leading axis.

    ``Discrete(n)`` becomes ``MultiDiscrete([n] * m)``, ``MultiBinary(shape)`` becomes
    ``MultiBinary((m, *shape))`` and a ``Box`` gains the axis on its bounds.
    """
    if isinstance(space, spaces.Discrete):
        return spaces.MultiDiscrete(np.full(m, space.n))
    if isinstance(space, spaces.MultiBinary):
        return spaces.MultiBinary((m, *np.atleast_1d(space.n).tolist()))
    if isinstance(space, spaces.MultiDiscrete):
        return spaces.MultiDiscrete(np.broadcast_to(space.nvec, (m, *space.nvec.shape)).copy())
    if isinstance(space, spaces.Box):
        return spaces.Box(
            low=np.broadcast_to(space.low, (m, *space.shape)).copy(),
            high=np.broadcast_to(space.high, (m, *space.shape)).copy(),
            dtype=space.dtype,
        )
    raise ValueError(f"cannot stack a space over vehicles: {space!r}")


def fleet_vehicle_space(single: spaces.Dict, m: int) -> spaces.Dict:
    """A vehicle's observation space among ``m > 1`` vehicles, from the single one's."""
    return spaces.Dict({**single.spaces, "vehicles": poses_space(m)})


def fleet_pedestrian_space(
    single: spaces.Dict, m: int, per_vehicle: tuple[str, ...] = PER_VEHICLE
) -> spaces.Dict:
    """A pedestrian's observation space among ``m > 1`` vehicles, from the single one's.

    ``vehicle`` becomes ``vehicles`` (``poses_space``); each field of ``per_vehicle``
    is ``stacked`` over the vehicles.
    """
    fields: dict[str, spaces.Space[Any]] = {}
    for name, space in single.spaces.items():
        if name == "vehicle":
            fields["vehicles"] = poses_space(m)
        elif name in per_vehicle:
            fields[name] = stacked(space, m)
        else:
            fields[name] = space
    return spaces.Dict(fields)
