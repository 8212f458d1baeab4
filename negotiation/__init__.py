"""Negotiation of automated vehicles and pedestrians in shared spaces.

The core package: world, zones, dynamics, metrics, the PettingZoo env,
recording and the command line. Agents, levels and scenarios install as
``negotiation.agents``, ``negotiation.levels`` and ``negotiation.scenarios``.
"""

__version__ = "0.1.0"
