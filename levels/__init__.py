"""The four Flemisch levels: their signals (vocabulary and table) and the zones that open them."""

from negotiation.levels.gating import GatingRule, open_levels
from negotiation.levels.signals import Ehmi, Level, PedestrianDecision, VehicleDecision
from negotiation.levels.table import SIGNALS, Role, Signal, SignalTable

__all__ = [
    "SIGNALS",
    "Ehmi",
    "GatingRule",
    "Level",
    "PedestrianDecision",
    "Role",
    "Signal",
    "SignalTable",
    "VehicleDecision",
    "open_levels",
]
