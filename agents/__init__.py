"""Plug-in agents: vehicle controllers and pedestrian policies, behind one protocol."""

from negotiation.agents.protocol import (
    Action,
    Agent,
    AgentFactory,
    Seat,
    pedestrian_action,
    vehicle_action,
)

__all__ = ["Action", "Agent", "AgentFactory", "Seat", "pedestrian_action", "vehicle_action"]
