"""The one protocol every decision maker follows, and helpers to build actions.

An agent is any object with ``reset(seed)`` and ``act(observation) -> action``:
an MPC, a rule set, a social-force walker, a script, a person at a keyboard or a
user's plug-in. A factory ``factory(seat) -> Agent`` builds one for a seat of the env
(``Seat``: the agent's name, the running scenario and its parameters from the set-up).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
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


@runtime_checkable
class Diagnostics(Protocol):
    """A vehicle controller that reports how its decisions went since its last ``reset``.

    Declared by a controller that solves a problem each step (both MPCs); the evaluation,
    stress suite and benchmarks read these instead of probing attributes.
    """

    @property
    def fallbacks(self) -> int:
        """Steps on which it fell back to a safe plan (failed or unusable solve) [steps]."""

    @property
    def solve_times(self) -> Sequence[float]:
        """Wall time of each solve [s]."""


@dataclass(frozen=True, slots=True)
class Seat:
    """What a factory builds an agent for: one seat of an env.

    Attributes:
        name: the agent's name in the env (``vehicle``, ``pedestrian_0``, …).
        scenario: the scenario the env runs.
        config: the parameters the experiment set-up gives this agent (e.g. a
            ``RuleParams``; ``negotiation.scenarios.setup``); ``None``: the agent's defaults.

    """

    name: str
    scenario: Scenario
    config: object | None = None


AgentFactory = Callable[[Seat], Agent]
"""Builds the agent of one seat: ``factory(seat)`` (a class with that constructor works too)."""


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
