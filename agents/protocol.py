"""The one protocol every decision maker follows, and helpers to build actions.

An agent is any object with ``reset(seed)`` and ``act(observation) -> action``:
an MPC, a rule set, a social-force walker, a script, a person at a keyboard or a
user's plug-in. A factory ``(agent_name, scenario) -> Agent`` builds one for a
given seat in the env.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from negotiation.levels.signals import Ehmi, PedestrianDecision, VehicleDecision
from negotiation.scenarios.base import Scenario

Action = dict[str, Any]


@runtime_checkable
class Agent(Protocol):
    """A decision maker for one seat of the env."""

    def reset(self, seed: int | None = None) -> None:
        """Forget the last episode; seed any randomness of the agent's own."""

    def act(self, observation: Mapping[str, Any]) -> Action:
        """The action for this step's observation."""


@runtime_checkable
class BeliefHolder(Protocol):
    """A vehicle controller that keeps a belief over each pedestrian's behaviour."""

    @property
    def belief(self) -> tuple[tuple[str, ...], np.ndarray]:
        """Hypothesis names and the ``(N, H)`` probabilities, one row per pedestrian."""


AgentFactory = Callable[[str, Scenario], Agent]
"""Builds an agent for the seat ``agent_name`` of an env running ``scenario``."""


def vehicle_action(
    acceleration: float,
    *,
    emergency_brake: bool = False,
    ehmi: Ehmi = Ehmi.OFF,
    decision: VehicleDecision = VehicleDecision.NONE,
    plan: ArrayLike | None = None,
    horizon: int,
    **added: Any,
) -> Action:
    """A vehicle action: acceleration [m/s^2] and signals; ``plan`` rows are (x [m], v [m/s]).

    ``added``: values of the signals a signal table adds, by name (the env checks them).
    """
    rows, length = _plan_rows(plan, horizon)
    return {
        "acceleration": np.array([acceleration], dtype=np.float64),
        "emergency_brake": int(emergency_brake),
        "ehmi": int(ehmi),
        "decision": int(decision),
        "plan": rows,
        "plan_length": length,
        **added,
    }


def pedestrian_action(
    velocity: ArrayLike,
    *,
    intention: float,
    decision: PedestrianDecision = PedestrianDecision.NONE,
    plan: ArrayLike | None = None,
    horizon: int,
    **added: Any,
) -> Action:
    """A pedestrian action: velocity (vx, vy) [m/s] and signals; ``plan`` rows are (x, y) [m].

    ``added``: values of the signals a signal table adds, by name (the env checks them).
    """
    rows, length = _plan_rows(plan, horizon)
    return {
        "velocity": np.asarray(velocity, dtype=np.float64).reshape(2),
        "intention": np.array([intention], dtype=np.float64),
        "decision": int(decision),
        "plan": rows,
        "plan_length": length,
        **added,
    }


def straight_path(
    position: ArrayLike, velocity: ArrayLike, dt: float, horizon: int
) -> np.ndarray:
    """Tactical path of a walker keeping ``velocity`` [m/s] from ``position`` [m].

    Returns:
        ``(horizon, 2)`` positions at ``t + dt, …, t + horizon dt`` [m].
    """
    times = dt * np.arange(1, horizon + 1)
    start = np.asarray(position, dtype=np.float64).reshape(1, 2)
    return start + times[:, None] * np.asarray(velocity, dtype=np.float64).reshape(1, 2)


def _plan_rows(plan: ArrayLike | None, horizon: int) -> tuple[np.ndarray, int]:
    rows = np.zeros((horizon, 2))
    if plan is None:
        return rows, 0
    given = np.asarray(plan, dtype=np.float64).reshape(-1, 2)[:horizon]
    rows[: given.shape[0]] = given
    return rows, given.shape[0]
