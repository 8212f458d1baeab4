"""An example pedestrian plug-in: a bold walker who crosses without looking.

Use it from the command line with
``negotiation run --pedestrian negotiation.scenarios.example_plugin:BoldPedestrian``
or copy it into your own package and expose it through an entry point::

    [project.entry-points."negotiation.pedestrians"]
    bold = "mypkg.policies:BoldPedestrian"

Any object with ``reset(seed)`` and ``act(observation) -> action`` can drive a
pedestrian; a factory (or class) is called as ``factory(seat)`` with a
``negotiation.agents.Seat``: the agent's name, the scenario and the set-up's parameters.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from negotiation.agents.protocol import Action, Seat, pedestrian_action, straight_path
from negotiation.levels.signals import PedestrianDecision


class BoldPedestrian:
    """Walks straight to its goal at ``speed`` [m/s], signalling full intention to cross."""

    speed = 1.8  # [m/s] brisk walking

    def __init__(self, seat: Seat) -> None:
        self.agent_name = seat.name
        self.scenario = seat.scenario

    def reset(self, seed: int | None = None) -> None:
        """Nothing to forget."""

    def act(self, observation: Mapping[str, Any]) -> Action:
        """Head along +y at ``speed`` and say so on every level."""
        velocity = (0.0, self.speed)
        horizon = self.scenario.plan_horizon
        return pedestrian_action(
            velocity,
            intention=1.0,
            decision=PedestrianDecision.CROSS,
            plan=straight_path(observation["self"][0:2], velocity, self.scenario.dt, horizon),
            horizon=horizon,
        )
