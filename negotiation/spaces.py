"""Action and observation spaces of the vehicle and the pedestrians.

Every signal of every level is a field of the action, so learning agents can
negotiate too. The signal fields are the rows of a signal table
(``negotiation.levels.table``): an action holds its sender's rows, an observation the
other role's rows but the command (the vehicle's view stacked over the pedestrians).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from negotiation.levels.signals import Level
from negotiation.levels.table import SIGNALS, Role, SignalTable
from negotiation.scenarios.base import Scenario
from negotiation.zones import Zone

UNBOUNDED = np.inf


@dataclass(frozen=True, slots=True)
class Persona:
    """What a pedestrian knows about itself: the ``persona`` field of its observation."""

    desired_speed: float  # [m/s]
    intention: float  # I_ped [-] it shows
    crossing_intent: bool
    goal: tuple[float, float]  # [m]
    constant_speed: bool  # mixed model: walks at constant speed

    @classmethod
    def of(cls, observation: Mapping[str, Any]) -> Persona:
        """Read the persona out of a pedestrian observation."""
        speed, intention, intent, goal_x, goal_y, constant = observation["persona"].tolist()
        return cls(speed, intention, bool(intent), (goal_x, goal_y), bool(constant))


def _box(shape: tuple[int, ...], low: float = -UNBOUNDED, high: float = UNBOUNDED) -> spaces.Box:
    return spaces.Box(low=low, high=high, shape=shape, dtype=np.float64)


def stacked_space(space: spaces.Box | spaces.Discrete, n: int) -> spaces.Space[Any]:
    """A signal's space stacked over ``n`` senders (how the vehicle sees the pedestrians').

    One number gives ``(n,)``, a choice ``MultiDiscrete`` of ``n``, other Boxes ``(n, *shape)``.
    """
    if isinstance(space, spaces.Discrete):
        return spaces.MultiDiscrete(np.full(n, int(space.n)))
    if space.shape == (1,):
        return _box((n,), float(space.low[0]), float(space.high[0]))
    low = np.broadcast_to(space.low, (n, *space.shape))
    high = np.broadcast_to(space.high, (n, *space.shape))
    return spaces.Box(low=low, high=high, dtype=np.float64)


def _action_space(scenario: Scenario, signals: SignalTable, role: Role) -> spaces.Dict:
    return spaces.Dict({row.name: row.space_of(scenario) for row in signals.of(role)})


def vehicle_action_space(scenario: Scenario, signals: SignalTable = SIGNALS) -> spaces.Dict:
    """The vehicle's action: operational command plus its signals (rows of ``signals``)."""
    return _action_space(scenario, signals, Role.VEHICLE)


def pedestrian_action_space(scenario: Scenario, signals: SignalTable = SIGNALS) -> spaces.Dict:
    """A pedestrian's action: velocity plus its signals (rows of ``signals``)."""
    return _action_space(scenario, signals, Role.PEDESTRIAN)


def vehicle_observation_space(
    scenario: Scenario, signals: SignalTable = SIGNALS
) -> spaces.Dict:
    """What the vehicle observes: states, zones and the pedestrians' delivered signals."""
    n = scenario.n_pedestrians
    received = {row.name: stacked_space(row.space_of(scenario), n)
                for row in signals.received(Role.VEHICLE)}
    return spaces.Dict(
        {
            "time": _box((1,), 0.0),  # [s]
            "vehicle": _box((3,)),  # x [m], speed [m/s], acceleration [m/s^2]
            "pedestrians": _box((n, 4)),  # x, y [m], vx, vy [m/s]
            "zones": spaces.MultiDiscrete(np.full(n, len(Zone))),
            "channel_open": spaces.MultiBinary((n, len(Level))),
            **received,
        }
    )


def pedestrian_observation_space(
    scenario: Scenario, signals: SignalTable = SIGNALS
) -> spaces.Dict:
    """What a pedestrian observes: itself, the others, and the vehicle's delivered signals."""
    n = scenario.n_pedestrians
    received = {row.name: row.received_space_of(scenario)
                for row in signals.received(Role.PEDESTRIAN)}
    return spaces.Dict(
        {
            "time": _box((1,), 0.0),  # [s]
            "self": _box((4,)),  # x, y [m], vx, vy [m/s]
            # desired speed [m/s], intention I_ped [-], crossing intent {0, 1}, goal x, y [m],
            # constant-speed walker {0, 1} (mixed model)
            "persona": _box((6,)),
            "zone": spaces.Discrete(len(Zone)),
            "vehicle": _box((3,)),
            "pedestrians": _box((n, 4)),
            "zones": spaces.MultiDiscrete(np.full(n, len(Zone))),
            "channel_open": spaces.MultiBinary(len(Level)),
            **received,
        }
    )


STATE_HEAD = ("time", "vehicle_x", "vehicle_speed", "vehicle_acceleration")
"""The first entries of the global state (the vehicle triple once per vehicle); then one
row of ``STATE_ROW`` per pedestrian."""
STATE_ROW = (
    "x", "y", "vx", "vy", "zone", "desired_speed", "intention", "crossing_intent",
    "goal_x", "goal_y", "constant_speed",
)


def state_space(scenario: Scenario) -> spaces.Box:
    """The global state of ``SharedSpaceEnv.state()``: ``STATE_HEAD`` and a row per pedestrian.

    Bounds are finite where the model gives them (time, speed, zone codes, flags,
    intention, desired speed); positions, velocities and the applied acceleration
    are unbounded (the initial positions are Gaussian).
    """
    v = scenario.vehicle
    n = scenario.n_pedestrians
    m = scenario.n_vehicles  # a (s, speed, acceleration) triple per vehicle after the time
    head_low = [0.0] + [-UNBOUNDED, v.min_speed, -UNBOUNDED] * m
    head_high = [UNBOUNDED] + [UNBOUNDED, v.max_speed, UNBOUNDED] * m
    v_max = scenario.pedestrian.max_speed
    row_low = [-UNBOUNDED] * 4 + [0.0, 0.0, 0.0, 0.0, -UNBOUNDED, -UNBOUNDED, 0.0]
    row_high = [UNBOUNDED] * 4 + [len(Zone) - 1, v_max, 1.0, 1.0, UNBOUNDED, UNBOUNDED, 1.0]
    return spaces.Box(
        low=np.array(head_low + row_low * n),
        high=np.array(head_high + row_high * n),
        dtype=np.float64,
    )
