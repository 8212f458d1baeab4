"""Find agents by name: the built-in registries, entry points, or ``module:attribute``.

A name resolves, in this order, to a factory in the built-in registry, to an
entry point of the group (``negotiation.vehicles`` or ``negotiation.pedestrians``),
or, if it contains a colon, to ``module:attribute``. The attribute is a factory
``(agent_name, scenario) -> Agent`` (a class with that constructor works too).
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from negotiation.agents.protocol import AgentFactory
from negotiation.agents.simple import ConstantSpeedPedestrian, CruiseVehicle
from negotiation.scenarios.base import Scenario

VEHICLE_GROUP = "negotiation.vehicles"
PEDESTRIAN_GROUP = "negotiation.pedestrians"


def _cruise(agent_name: str, scenario: Scenario) -> CruiseVehicle:
    return CruiseVehicle(scenario)


def _constant_speed(agent_name: str, scenario: Scenario) -> ConstantSpeedPedestrian:
    return ConstantSpeedPedestrian(scenario)


VEHICLES: dict[str, AgentFactory] = {"cruise": _cruise}
"""Built-in vehicle controllers by name."""

PEDESTRIANS: dict[str, AgentFactory] = {"constant-speed": _constant_speed}
"""Built-in pedestrian policies by name."""


def resolve(name: str, registry: dict[str, AgentFactory], group: str) -> AgentFactory:
    """The factory called ``name``: built-in, entry point, or ``module:attribute``."""
    if name in registry:
        return registry[name]
    for entry in entry_points(group=group):
        if entry.name == name:
            loaded: AgentFactory = entry.load()
            return loaded
    if ":" in name:
        module_name, _, attribute = name.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as error:
            raise ValueError(f"cannot import module {module_name!r} of {name!r}: {error}") from None
        try:
            factory: AgentFactory = getattr(module, attribute)
        except AttributeError:
            raise ValueError(f"module {module_name!r} has no attribute {attribute!r}") from None
        if not callable(factory):
            raise ValueError(f"{name!r} is not callable; expected a factory (name, scenario)")
        return factory
    known = sorted({*registry, *(entry.name for entry in entry_points(group=group))})
    raise ValueError(
        f"unknown agent {name!r}; known: {', '.join(known)} (or an entry point of group "
        f"{group!r}, or module:attribute)"
    )


def vehicle_factory(name: str) -> AgentFactory:
    """The vehicle controller called ``name``."""
    return resolve(name, VEHICLES, VEHICLE_GROUP)


def pedestrian_factory(name: str) -> AgentFactory:
    """The pedestrian policy called ``name``."""
    return resolve(name, PEDESTRIANS, PEDESTRIAN_GROUP)
