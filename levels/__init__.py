"""The four Flemisch levels: their signal vocabulary and the zones that open them."""

from negotiation.levels.gating import GatingRule, open_levels
from negotiation.levels.signals import (
    SIGNAL_LEVEL,
    Ehmi,
    Level,
    PedestrianDecision,
    VehicleDecision,
)

__all__ = [
    "SIGNAL_LEVEL",
    "Ehmi",
    "GatingRule",
    "Level",
    "PedestrianDecision",
    "VehicleDecision",
    "open_levels",
]
