"""Signals of the four Flemisch levels (cooperation, strategic, tactical, operational).

Every signal is a field of an agent's action. ``negotiation.levels.table`` lists them,
one row each (sender, level, space, silent value, text); the env's bus delivers a field
only while its level is open on the channel (see ``negotiation.levels.gating``).

| level       | vehicle sends                         | pedestrian sends                 |
|-------------|---------------------------------------|----------------------------------|
| cooperation | ``ehmi``: OFF / READY ("I see you")   | ``intention`` ``I_ped`` in [0, 1] |
| strategic   | ``decision``: NONE / YIELD / GO       | ``decision``: NONE / CROSS / WAIT |
| tactical    | ``plan``: rows ``(x [m], v [m/s])``    | ``plan``: rows ``(x [m], y [m])`` |
| operational | ``acceleration`` [m/s^2], ``emergency_brake`` | ``velocity`` ``(vx, vy)`` [m/s] |

Row ``i`` of a tactical plan is the sender's planned state at ``t + (i + 1) dt``;
``plan_length`` rows are valid (0 means no plan is sent).
"""

from __future__ import annotations

from enum import IntEnum


class Level(IntEnum):
    """The four levels of the Flemisch cooperative-control framework."""

    COOPERATION = 0
    STRATEGIC = 1
    TACTICAL = 2
    OPERATIONAL = 3

    @property
    def label(self) -> str:
        """Lower-case name used in entity paths and messages."""
        return self.name.lower()


class Ehmi(IntEnum):
    """The vehicle's external human-machine interface on the cooperation level."""

    OFF = 0
    READY = 1  # "I see you, I am ready to cooperate"


class VehicleDecision(IntEnum):
    """The vehicle's strategic decision: who goes first."""

    NONE = 0
    YIELD = 1
    GO = 2


class PedestrianDecision(IntEnum):
    """The pedestrian's strategic decision: who goes first."""

    NONE = 0
    CROSS = 1
    WAIT = 2
