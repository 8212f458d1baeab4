"""A pedestrian driven by a person at a keyboard: key presses set speed, heading and signals.

Pure logic, no window: the play app (``negotiation.apps.play``) feeds the agent the
names of the pressed keys as ``pygame.key.name`` spells them, and the env asks
it for an action through the ordinary ``Agent`` protocol, so env, levels and
recording see a pedestrian like any other.

| key                  | effect                                             |
|----------------------|----------------------------------------------------|
| Up / Down            | walking speed +/- ``speed_step`` [m/s]             |
| Left / Right         | turn left / right by ``heading_step`` [deg]        |
| Space                | stop (speed 0)                                     |
| 0 ... 9              | intention ``I_ped`` 0.0 ... 0.9                    |
| + / -                | intention +/- ``intention_step``                   |
| C                    | strategic CROSS on / off                           |
| W                    | strategic WAIT on / off                            |

The heading is measured counter-clockwise from +x (the vehicle's direction):
90 deg walks along +y, across the road from the start side (``y < 0``) of the
crossing. Every action sent is logged; ``timeline()`` returns the log as a
``PedestrianScript`` whose replay reproduces the run exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from enum import Enum
from typing import Any

import numpy as np

from negotiation.agents.protocol import Action, pedestrian_action, straight_path
from negotiation.agents.scripted import PedestrianScript
from negotiation.levels.signals import PedestrianDecision
from negotiation.scenarios.base import Scenario
from negotiation.validation import require_in_range, require_positive

START_HEADING = 90.0  # [deg] along +y: towards and across the road from y < 0
DIGITS = 10  # number keys 0 ... 9 set the intention to digit / DIGITS


class KeyCommand(Enum):
    """What a key does to the keyboard pedestrian (number keys aside)."""

    FASTER = "walk faster"
    SLOWER = "walk slower"
    TURN_LEFT = "turn left"
    TURN_RIGHT = "turn right"
    STOP = "stop"
    INTENTION_UP = "raise intention"
    INTENTION_DOWN = "lower intention"
    TOGGLE_CROSS = "toggle CROSS"
    TOGGLE_WAIT = "toggle WAIT"


KEY_COMMANDS: dict[str, KeyCommand] = {
    "up": KeyCommand.FASTER,
    "down": KeyCommand.SLOWER,
    "left": KeyCommand.TURN_LEFT,
    "right": KeyCommand.TURN_RIGHT,
    "space": KeyCommand.STOP,
    "=": KeyCommand.INTENTION_UP,  # the unshifted "+" key of US layouts
    "+": KeyCommand.INTENTION_UP,
    "[+]": KeyCommand.INTENTION_UP,  # keypad
    "-": KeyCommand.INTENTION_DOWN,
    "[-]": KeyCommand.INTENTION_DOWN,
    "c": KeyCommand.TOGGLE_CROSS,
    "w": KeyCommand.TOGGLE_WAIT,
}
"""Key names (as ``pygame.key.name`` spells them) of the commands; keypad keys too."""

INTENTION_KEYS: dict[str, float] = {
    **{str(d): d / DIGITS for d in range(DIGITS)},
    **{f"[{d}]": d / DIGITS for d in range(DIGITS)},
}
"""Key names that set the intention directly, to ``digit / 10``."""


class KeyboardPedestrian:
    """A pedestrian whose velocity and signals follow the keys a person presses.

    Attributes:
        speed: walking speed [m/s], in ``[0, max_speed]``.
        heading: walking direction [deg], counter-clockwise from +x, in ``[0, 360)``.
        intention: intention ``I_ped`` [-] shown on the cooperation level, in ``[0, 1]``.
        decision: strategic decision sent (NONE, CROSS or WAIT).

    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        speed_step: float = 0.2,
        heading_step: float = 15.0,
        intention_step: float = 0.05,
    ) -> None:
        """Build the agent standing still, facing the road, showing intention 0.

        Args:
            scenario: the scenario the agent walks in (speed cap, dt, plan horizon).
            speed_step: change of walking speed per Up / Down press [m/s].
            heading_step: turn per Left / Right press [deg].
            intention_step: change of intention per + / - press [-].

        """
        require_positive("KeyboardPedestrian.speed_step", speed_step, "m/s")
        require_in_range("KeyboardPedestrian.heading_step", heading_step, 1e-6, 180.0, "deg")
        require_in_range("KeyboardPedestrian.intention_step", intention_step, 1e-6, 1.0, "-")
        self.scenario = scenario
        self.speed_step = speed_step
        self.heading_step = heading_step
        self.intention_step = intention_step
        self.reset()

    # -- Agent protocol ---------------------------------------------------------------

    def reset(self, seed: int | None = None) -> None:
        """Stand still facing the road, intention 0, no decision; forget the log."""
        self.speed = 0.0
        self.heading = START_HEADING
        self.intention = 0.0
        self.decision = PedestrianDecision.NONE
        self._times: list[float] = []
        self._velocities: list[tuple[float, float]] = []
        self._intentions: list[float] = []
        self._decisions: list[int] = []

    def act(self, observation: Mapping[str, Any]) -> Action:
        """Walk with the current velocity, send intention and decision, log what was sent."""
        velocity = self.velocity
        horizon = self.scenario.plan_horizon
        self._times.append(float(observation["time"][0]))
        self._velocities.append((float(velocity[0]), float(velocity[1])))
        self._intentions.append(self.intention)
        self._decisions.append(int(self.decision))
        return pedestrian_action(
            velocity,
            intention=self.intention,
            decision=self.decision,
            plan=straight_path(observation["self"][0:2], velocity, self.scenario.dt, horizon),
            horizon=horizon,
        )

    # -- keys -------------------------------------------------------------------------

    def press(self, key: str) -> bool:
        """Apply the key named ``key`` (``pygame.key.name`` spelling); False if it does nothing."""
        if key in INTENTION_KEYS:
            self.intention = INTENTION_KEYS[key]
            return True
        command = KEY_COMMANDS.get(key)
        if command is None:
            return False
        self.apply(command)
        return True

    def apply(self, command: KeyCommand) -> None:
        """Change speed, heading, intention or decision as ``command`` says."""
        max_speed = self.scenario.pedestrian.max_speed
        if command is KeyCommand.FASTER:
            self.speed = _rounded(min(self.speed + self.speed_step, max_speed))
        elif command is KeyCommand.SLOWER:
            self.speed = _rounded(max(self.speed - self.speed_step, 0.0))
        elif command is KeyCommand.STOP:
            self.speed = 0.0
        elif command is KeyCommand.TURN_LEFT:
            self.heading = _rounded((self.heading + self.heading_step) % 360.0)
        elif command is KeyCommand.TURN_RIGHT:
            self.heading = _rounded((self.heading - self.heading_step) % 360.0)
        elif command is KeyCommand.INTENTION_UP:
            self.intention = _rounded(min(self.intention + self.intention_step, 1.0))
        elif command is KeyCommand.INTENTION_DOWN:
            self.intention = _rounded(max(self.intention - self.intention_step, 0.0))
        elif command is KeyCommand.TOGGLE_CROSS:
            self.decision = _toggled(self.decision, PedestrianDecision.CROSS)
        elif command is KeyCommand.TOGGLE_WAIT:
            self.decision = _toggled(self.decision, PedestrianDecision.WAIT)

    # -- views ------------------------------------------------------------------------

    @property
    def velocity(self) -> np.ndarray:
        """The velocity ``(vx, vy)`` [m/s] the agent walks with."""
        angle = math.radians(self.heading)
        # rounding keeps exact zeros (cos 90 deg) and short numbers in the saved log
        return np.array(
            [_rounded(self.speed * math.cos(angle)), _rounded(self.speed * math.sin(angle))]
        )

    def timeline(self) -> PedestrianScript:
        """Every action sent since ``reset``, one entry per step, as a replayable script.

        Raises:
            ValueError: if no action has been sent yet.

        """
        if not self._times:
            raise ValueError("the keyboard pedestrian has sent no action yet: nothing to save")
        return PedestrianScript(
            times=np.array(self._times, dtype=np.float64),
            velocities=np.array(self._velocities, dtype=np.float64).reshape(-1, 2),
            intentions=np.array(self._intentions, dtype=np.float64),
            decisions=np.array(self._decisions, dtype=np.int64),
        )


def _rounded(value: float) -> float:
    """``value`` rounded to 1e-9, so repeated steps do not drift (0.1 + 0.2 -> 0.3)."""
    return round(value, 9) + 0.0  # + 0.0 turns -0.0 into 0.0


def _toggled(current: PedestrianDecision, wanted: PedestrianDecision) -> PedestrianDecision:
    return PedestrianDecision.NONE if current is wanted else wanted
