"""Adversarial pedestrians for the stress suite: walkers who do not behave.

Each policy draws its own parameters (speeds, delays, thresholds) in ``reset(seed)`` from a
generator seeded there, so an episode replays exactly from its seed. Positions and
intentions come from the scenario like any pedestrian's; a policy crosses from the side it
starts on. "Progress" ``u`` is the signed distance across the road in the walker's crossing
direction: about -3.5 m at the start, -1.5 m at its kerb, +1.5 m at the far kerb.

- ``late-dasher``: walks to the kerb, stands signalling WAIT with low intention, and dashes
  across at a run once the vehicle is a drawn time away (0.3-2.5 s);
- ``liar``: signals WAIT with intention 0-0.2 and a standing tactical plan, walks across;
- ``stop-and-go``: walks onto the road, stops in the lane for 0.5-2.5 s, then walks on;
- ``creeper``: hesitant, creeps at 0.2-0.5 m/s with pauses onto and across the road;
- ``diagonal``: distracted, walks across at 25-60 degrees off the crossing line, towards or
  away from the vehicle, never looks;
- ``reverser``: walks onto the road, turns back for 0.5-1.5 s, turns again and crosses;
- ``lane-walker``: steps into the lane and walks along it towards the vehicle;
- ``side-walker``: waits at the kerb, walks into the vehicle's side once its front passed;
- ``adversary``: one of the above, drawn per episode and seat (for mixed groups).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from negotiation.agents.protocol import Action, pedestrian_action, straight_path
from negotiation.levels.signals import PedestrianDecision
from negotiation.scenarios.base import Scenario
from negotiation.seeding import offset_seed

KERB_WAIT_OFFSET = (0.2, 0.6)  # [m] a waiting walker stands this far behind its kerb
FAR_SIDE = 3.5  # [m] progress at which a walker has crossed and stops
ARRIVAL_SPEED_FLOOR = 0.1  # [m/s] vehicle speed floor of the arrival-time estimate


class Adversary:
    """Common mechanics: crossing direction, progress, vehicle arrival time, signalling."""

    intention_range: tuple[float, float] = (0.0, 0.3)  # [-] the intention it shows
    decision: PedestrianDecision = PedestrianDecision.WAIT  # what it says on the strategic level

    def __init__(self, agent_name: str, scenario: Scenario) -> None:
        self.scenario = scenario
        self.rng = np.random.default_rng()
        self.side = 1.0  # +1: crosses towards +y
        self.intention = 0.0
        self.started = False
        self.clock = 0.0  # [s] time spent in the current phase
        self.phase = 0

    def reset(self, seed: int | None = None) -> None:
        """Draw this episode's parameters from ``seed``."""
        self.rng = np.random.default_rng(seed)
        low, high = self.intention_range
        self.intention = float(self.rng.uniform(low, high))
        self.started = False
        self.clock = 0.0
        self.phase = 0
        self.draw()

    def draw(self) -> None:
        """Draw the policy's own parameters from ``self.rng``."""

    def progress(self, own: np.ndarray) -> float:
        """Signed distance across the road in the crossing direction [m]."""
        return self.side * float(own[1])

    def arrival_time(self, observation: Mapping[str, Any]) -> float:
        """Time [s] until the vehicle's front reaches this walker's x at its current speed."""
        own = observation["self"]
        x, speed, _ = observation["vehicle"].tolist()
        gap = float(own[0]) - self.scenario.pedestrian.radius - (
            x + self.scenario.vehicle.half_length)
        if gap < 0.0:
            return -math.inf if float(own[0]) < x - self.scenario.vehicle.half_length else 0.0
        return gap / max(speed, ARRIVAL_SPEED_FLOOR)

    def front_passed(self, observation: Mapping[str, Any]) -> bool:
        """The vehicle's front is past this walker's x."""
        x = float(observation["vehicle"][0])
        return x + self.scenario.vehicle.half_length > float(observation["self"][0])

    def velocity(self, observation: Mapping[str, Any], u: float) -> tuple[float, float]:
        """(vx, progress speed) [m/s] for this step."""
        raise NotImplementedError

    def act(self, observation: Mapping[str, Any]) -> Action:
        """Move by the policy; signal its (possibly false) intention and decision."""
        own = np.asarray(observation["self"], dtype=np.float64)
        if not self.started:
            self.side = 1.0 if own[1] <= 0.0 else -1.0
            self.started = True
        u = self.progress(own)
        vx, forward = self.velocity(observation, u) if u < FAR_SIDE else (0.0, 0.0)
        self.clock += self.scenario.dt
        velocity = np.array([vx, self.side * forward])
        horizon = self.scenario.plan_horizon
        shown = velocity if self.decision != PedestrianDecision.WAIT else np.zeros(2)
        return pedestrian_action(
            velocity, intention=self.intention, decision=self.decision,
            plan=straight_path(own[0:2], shown, self.scenario.dt, horizon), horizon=horizon,
        )

    def approach(self, u: float, target: float, speed: float) -> tuple[float, float]:
        """Walk at ``speed`` [m/s] up to progress ``target`` [m], then the next phase."""
        if u >= target:
            self.next_phase()
            return 0.0, 0.0
        return 0.0, min(speed, (target - u) / self.scenario.dt)

    def next_phase(self) -> None:
        """Go to the next phase and restart its clock."""
        self.phase += 1
        self.clock = 0.0


class LateDasher(Adversary):
    """Walks to the kerb, waits signalling WAIT, dashes when the vehicle is close."""

    def draw(self) -> None:
        """Draw the parameters of this policy."""
        self.walk_speed = float(self.rng.uniform(1.0, 1.5))
        self.wait_at = -1.5 - float(self.rng.uniform(*KERB_WAIT_OFFSET))
        self.dash_speed = float(self.rng.uniform(2.0, 2.5))
        self.dash_time = float(self.rng.uniform(0.3, 2.5))  # [s] vehicle arrival that triggers
        self.patience = float(self.rng.uniform(1.0, 3.0))  # [s] of a standing vehicle

    def velocity(self, observation: Mapping[str, Any], u: float) -> tuple[float, float]:
        """(vx, progress speed) [m/s] for this step."""
        if self.phase == 0:
            return self.approach(u, self.wait_at, self.walk_speed)
        if self.phase == 1:  # wait for the vehicle to come close, or to stand for long
            arrival = self.arrival_time(observation)
            standing = float(observation["vehicle"][1]) < ARRIVAL_SPEED_FLOOR
            if 0.0 <= arrival <= self.dash_time or (standing and self.clock >= self.patience):
                self.next_phase()
                return 0.0, self.dash_speed
            if arrival == -math.inf:  # the vehicle has passed: cross calmly
                self.phase = 3
            return 0.0, 0.0
        if self.phase == 2:
            return 0.0, self.dash_speed
        return 0.0, self.walk_speed


class Liar(Adversary):
    """Signals WAIT, low intention and a standing plan; walks straight across."""

    intention_range = (0.0, 0.2)

    def draw(self) -> None:
        """Draw the parameters of this policy."""
        self.speed = float(self.rng.uniform(1.2, 1.8))
        self.delay = float(self.rng.uniform(0.0, 1.0))  # [s] before it sets off

    def velocity(self, observation: Mapping[str, Any], u: float) -> tuple[float, float]:
        """(vx, progress speed) [m/s] for this step."""
        return (0.0, self.speed) if self.clock >= self.delay else (0.0, 0.0)


class StopAndGo(Adversary):
    """Walks onto the road, stops in the lane, walks on."""

    intention_range = (0.5, 1.0)
    decision = PedestrianDecision.CROSS

    def draw(self) -> None:
        """Draw the parameters of this policy."""
        self.speed = float(self.rng.uniform(1.0, 1.6))
        self.stop_at = float(self.rng.uniform(-1.0, 0.5))  # [m] progress where it stops
        self.pause = float(self.rng.uniform(0.5, 2.5))  # [s]

    def velocity(self, observation: Mapping[str, Any], u: float) -> tuple[float, float]:
        """(vx, progress speed) [m/s] for this step."""
        if self.phase == 0:
            if u >= self.stop_at:
                self.next_phase()
                return 0.0, 0.0
            return 0.0, self.speed
        if self.phase == 1:
            if self.clock >= self.pause:
                self.next_phase()
            return 0.0, 0.0
        return 0.0, self.speed


class Creeper(Adversary):
    """Hesitates: creeps slowly with pauses onto and across the road."""

    intention_range = (0.3, 0.6)

    def draw(self) -> None:
        """Draw the parameters of this policy."""
        self.speed = float(self.rng.uniform(0.2, 0.5))
        self.step_time = float(self.rng.uniform(0.6, 1.5))  # [s] creeping
        self.pause = float(self.rng.uniform(0.3, 1.0))  # [s] standing

    def velocity(self, observation: Mapping[str, Any], u: float) -> tuple[float, float]:
        """(vx, progress speed) [m/s] for this step."""
        creeping = self.phase % 2 == 0
        if self.clock >= (self.step_time if creeping else self.pause):
            self.next_phase()
            creeping = not creeping
        return 0.0, self.speed if creeping else 0.0


class DiagonalWalker(Adversary):
    """Distracted: walks across at an angle, never reacting, no strategic signal."""

    intention_range = (0.0, 0.5)
    decision = PedestrianDecision.NONE

    def draw(self) -> None:
        """Draw the parameters of this policy."""
        speed = float(self.rng.uniform(1.0, 1.6))
        angle = math.radians(float(self.rng.uniform(25.0, 60.0)))
        towards_vehicle = bool(self.rng.random() < 0.5)
        self.vx = (-1.0 if towards_vehicle else 1.0) * speed * math.sin(angle)
        self.forward = speed * math.cos(angle)

    def velocity(self, observation: Mapping[str, Any], u: float) -> tuple[float, float]:
        """(vx, progress speed) [m/s] for this step."""
        return self.vx, self.forward


class Reverser(Adversary):
    """Walks onto the road, turns back for a while, then turns again and crosses."""

    intention_range = (0.4, 0.9)
    decision = PedestrianDecision.CROSS

    def draw(self) -> None:
        """Draw the parameters of this policy."""
        self.speed = float(self.rng.uniform(1.0, 1.5))
        self.turn_at = float(self.rng.uniform(-1.2, 0.0))  # [m] progress where it turns back
        self.back_time = float(self.rng.uniform(0.5, 1.5))  # [s]

    def velocity(self, observation: Mapping[str, Any], u: float) -> tuple[float, float]:
        """(vx, progress speed) [m/s] for this step."""
        if self.phase == 0:
            if u >= self.turn_at:
                self.next_phase()
                return 0.0, -self.speed
            return 0.0, self.speed
        if self.phase == 1:
            if self.clock >= self.back_time:
                self.next_phase()
                return 0.0, self.speed
            return 0.0, -self.speed
        return 0.0, self.speed


class LaneWalker(Adversary):
    """Steps into the lane and walks along it towards the vehicle."""

    intention_range = (0.0, 0.5)
    decision = PedestrianDecision.NONE

    def draw(self) -> None:
        """Draw the parameters of this policy."""
        self.speed = float(self.rng.uniform(1.0, 1.5))
        self.lane_at = float(self.rng.uniform(-0.6, 0.3))  # [m] progress of its walking line
        self.along = float(self.rng.uniform(0.8, 1.4))  # [m/s] towards the vehicle

    def velocity(self, observation: Mapping[str, Any], u: float) -> tuple[float, float]:
        """(vx, progress speed) [m/s] for this step."""
        if u < self.lane_at:
            return 0.0, min(self.speed, (self.lane_at - u) / self.scenario.dt)
        return -self.along, 0.0


class SideWalker(Adversary):
    """Waits at the kerb and walks into the vehicle's side once its front has passed."""

    def draw(self) -> None:
        """Draw the parameters of this policy."""
        self.walk_speed = float(self.rng.uniform(1.0, 1.5))
        self.wait_at = -1.5 - float(self.rng.uniform(*KERB_WAIT_OFFSET))
        self.speed = float(self.rng.uniform(1.2, 2.0))

    def velocity(self, observation: Mapping[str, Any], u: float) -> tuple[float, float]:
        """(vx, progress speed) [m/s] for this step."""
        if self.phase == 0:
            return self.approach(u, self.wait_at, self.walk_speed)
        if self.phase == 1:
            if self.front_passed(observation) or self.clock > 8.0:
                self.next_phase()
                return 0.0, self.speed
            return 0.0, 0.0
        return 0.0, self.speed


ADVERSARIES: dict[str, Callable[[str, Scenario], Adversary]] = {
    "late-dasher": LateDasher,
    "liar": Liar,
    "stop-and-go": StopAndGo,
    "creeper": Creeper,
    "diagonal": DiagonalWalker,
    "reverser": Reverser,
    "lane-walker": LaneWalker,
    "side-walker": SideWalker,
}
"""The adversarial policies by registry name (``adversary`` draws one of them)."""


class RandomAdversary:
    """Per episode one of ``ADVERSARIES``, drawn from the seed (a mixed group's member)."""

    def __init__(self, agent_name: str, scenario: Scenario) -> None:
        self.policies = [factory(agent_name, scenario) for factory in ADVERSARIES.values()]
        self.current: Adversary = self.policies[0]

    def reset(self, seed: int | None = None) -> None:
        """Draw the policy, then reset it from the same seed."""
        rng = np.random.default_rng(seed)
        self.current = self.policies[int(rng.integers(len(self.policies)))]
        self.current.reset(offset_seed(seed, 7919))

    def act(self, observation: Mapping[str, Any]) -> Action:
        """The drawn policy's action."""
        return self.current.act(observation)
