"""One shared social-force step per env step for all SFM seats of an env.

Every ``SocialForcePedestrian`` seat needs the same thing each step: the SFM stepped over
everyone it observes, of which it keeps its own row. Stepping the whole crowd once per seat
costs O(N) seats x O(N^2) pairs; a ``Crowd`` steps it once per env step for all its member
seats (one ``sfm_step`` with each member's goal, speed, intent, gap and crossing state in
its row) and predicts every member's path in one call, so an env step costs O(N^2).

Why each seat's row is exactly what it computed alone: in one SFM step a row's result
depends on its own inputs and on the other rows' positions and velocities only (the pair
force on ``a`` reads ``a``'s desired direction and ``b``'s position and velocity), and the
compiled kernel sums the pairs in the same order either way. Rows of non-members
(constant-speed walkers, scripted pedestrians) are stepped as obstacles and ignored. The
path prediction is each member walking alone (as before): one ``predict_positions`` call
over the members with the pair forces switched off, which computes every row exactly as a
one-pedestrian call does.

Which seats share a crowd: those that observe the same observation arrays (the env hands
every seat the same read-only ``pedestrians`` array each step). A seat joins at its first
``act`` after ``reset``; the first member to act in a new env step computes the step. A
member whose inputs differ from the ones its row was computed with (its first step, or a
YIELD it received that the others did not, when ``reacts_to_yield`` is on) recomputes the
step with its inputs; so sharing is an optimisation that never changes a result. Without
shared arrays (a caller copying observations per seat) every seat is a crowd of its own.
"""

from __future__ import annotations

import dataclasses
import weakref
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from negotiation.agents.social_force import (
    CrossingState,
    SfmState,
    SocialForceParams,
    VehicleSnapshot,
    predict_positions,
    sfm_step,
)
from negotiation.levels.signals import VehicleDecision
from negotiation.paths import observed_vehicles
from negotiation.scenarios.base import Scenario

FloatArray = NDArray[np.float64]


class SeatInputs(NamedTuple):
    """What one member seat puts into its row of the crowd step."""

    goal_x: float  # [m]
    goal_y: float  # [m]
    desired_speed: float  # [m/s], already floored at the model's minimum
    crossing_intent: bool
    gap_threshold: float  # [s]
    crossing_state: int  # CrossingState value before the step
    yielding: tuple[bool, ...]  # per vehicle: YIELD received and the model reacts to it


class SeatOutputs(NamedTuple):
    """One member's row of the crowd step."""

    velocity: FloatArray  # (2,) [m/s] after the step (unclipped)
    crossing_state: int  # CrossingState value after the step
    path: FloatArray  # (horizon, 2) [m] predicted positions of the member walking alone


def vehicles_seen(observation: Any, scenario: Scenario) -> tuple[VehicleSnapshot, ...]:
    """Every vehicle of a pedestrian's observation, each on its own path (``scenario.paths``)."""
    body = scenario.vehicle
    seen = []
    for path, (x, y, _, speed, _) in zip(
        scenario.paths, observed_vehicles(observation, scenario.paths).tolist(), strict=True
    ):
        s = float(path.local_coordinates(np.array([[x, y]]))[0, 0])
        seen.append(VehicleSnapshot(s, speed, body.length, body.width, path.origin, path.direction))
    return tuple(seen)


def yields_seen(observation: Any, scenario: Scenario) -> tuple[bool, ...]:
    """Per vehicle, whether it signals YIELD to this pedestrian (``decision``: ``(M,)`` or one)."""
    decisions = np.asarray(observation["decision"]).reshape(-1)
    if decisions.shape[0] != scenario.n_vehicles:
        raise ValueError(
            f"a pedestrian observes one decision per vehicle ({scenario.n_vehicles}), "
            f"got {decisions.shape[0]}"
        )
    return tuple(bool(d == VehicleDecision.YIELD) for d in decisions.tolist())


def vehicle_key(observation: Any) -> str:
    """The key of the vehicles in a pedestrian's observation: ``vehicle`` or ``vehicles``."""
    return "vehicles" if "vehicles" in observation else "vehicle"


_OPEN: weakref.WeakValueDictionary[int, Crowd] = weakref.WeakValueDictionary()
"""Crowds by ``id`` of the ``pedestrians`` observation array of their current step."""


def crowd_for(
    observation: Any, params: SocialForceParams, scenario: Scenario
) -> Crowd:
    """The crowd of the seats that observe ``observation``'s arrays (a new one if none)."""
    states = observation["pedestrians"]
    crowd = _OPEN.get(id(states))
    if crowd is not None and crowd.serves(states, params, scenario):
        return crowd
    crowd = Crowd(params, scenario)
    _OPEN[id(states)] = crowd
    return crowd


class Crowd:
    """The shared SFM step of one env's SFM seats (see the module docstring)."""

    def __init__(self, params: SocialForceParams, scenario: Scenario) -> None:
        self.params = params
        self.scenario = scenario
        # the prediction walks each member alone: the same model without pair forces
        self._alone = dataclasses.replace(params, ped_strength=0.0)
        self._states: FloatArray | None = None  # observation array of the current step
        self._vehicle: FloatArray | None = None  # observation array of the vehicles
        self._seen: tuple[VehicleSnapshot, ...] = ()  # the vehicles of the current step
        self._inputs: dict[int, SeatInputs] = {}  # members' inputs of the current step
        self._used: dict[int, SeatInputs] = {}  # inputs the current results were made with
        self._rows: dict[int, SeatOutputs] = {}
        self.steps = 0  # shared steps computed (new env steps plus recomputations)

    def serves(self, states: FloatArray, params: SocialForceParams, scenario: Scenario) -> bool:
        """Whether a seat with these parameters, observing ``states``, belongs here."""
        return (
            states is self._states
            and (params is self.params or params == self.params)
            and (scenario is self.scenario or scenario == self.scenario)
        )

    def row(self, index: int, inputs: SeatInputs, observation: Any) -> SeatOutputs:
        """Member ``index``'s row of this env step's crowd step, computed once per step."""
        states = observation["pedestrians"]
        vehicle = observation[vehicle_key(observation)]
        if states is not self._states or vehicle is not self._vehicle:
            self._next_step(states, vehicle, vehicles_seen(observation, self.scenario))
        if self._used.get(index) != inputs:
            self._inputs[index] = inputs
            self._compute()
        return self._rows[index]

    def _next_step(
        self, states: FloatArray, vehicle: FloatArray, seen: tuple[VehicleSnapshot, ...]
    ) -> None:
        """Roll every member's inputs forward to the new step and compute it."""
        previous = self._states
        if previous is not None and _OPEN.get(id(previous)) is self:
            del _OPEN[id(previous)]
        self._states = states
        self._vehicle = vehicle
        self._seen = seen
        _OPEN[id(states)] = self
        self._inputs = {
            index: used._replace(crossing_state=self._rows[index].crossing_state)
            for index, used in self._used.items()
        }
        self._used = {}
        self._rows = {}
        if self._inputs:  # a new crowd has no members yet: its first seat computes the step
            self._compute()

    def _compute(self) -> None:
        """One SFM step over everyone with the members' rows; every member's path."""
        states = self._states
        assert states is not None and self._vehicle is not None
        p = self.params
        n = states.shape[0]
        members = sorted(self._inputs)
        # obstacle rows: standing still at their place; only their positions and
        # velocities reach the members' rows
        goals = states[:, 0:2].copy()
        speeds = np.full(n, p.desired_speed_min)
        intent = np.zeros(n, dtype=bool)
        gaps = np.full(n, p.gap_mean)
        crossing = np.full(n, int(CrossingState.FINISH), dtype=np.int64)
        yielding = np.zeros((len(self._seen), n), dtype=bool)  # (M, N)
        for index in members:
            seat = self._inputs[index]
            goals[index] = (seat.goal_x, seat.goal_y)
            speeds[index] = seat.desired_speed
            intent[index] = seat.crossing_intent
            gaps[index] = seat.gap_threshold
            crossing[index] = seat.crossing_state
            yielding[:, index] = seat.yielding
        snapshot = self._seen
        now = SfmState(states[:, 0:2], states[:, 2:4], crossing, goals, speeds, gaps, intent)
        dt = self.scenario.dt
        after = sfm_step(now, snapshot, p, dt, yield_signal=yielding)
        rows = np.array(members, dtype=np.int64)
        alone = SfmState(
            after.positions[rows], after.velocities[rows], after.crossing_states[rows],
            goals[rows], speeds[rows], gaps[rows], intent[rows],
        )
        paths = predict_positions(
            alone, snapshot, self._alone, dt, self.scenario.plan_horizon, yielding[:, rows]
        )
        states_after = after.crossing_states.tolist()
        self._rows = {
            index: SeatOutputs(after.velocities[index], states_after[index], paths[1:, column])
            for column, index in enumerate(members)
        }
        self._used = dict(self._inputs)
        self.steps += 1
