"""Scenario definitions and their registry."""

from __future__ import annotations

from collections.abc import Callable

from negotiation.scenarios.base import InitialState, InitialStateDistribution, Scenario
from negotiation.scenarios.crossing import (
    crossing,
    crossing_deterministic,
    paper_mixed,
    paper_sfm,
)
from negotiation.scenarios.crowd import crowd

SCENARIOS: dict[str, Callable[[], Scenario]] = {
    "crossing": crossing,
    "crossing-deterministic": crossing_deterministic,
    "paper-sfm": paper_sfm,
    "paper-mixed": paper_mixed,
    "crowd": crowd,
}
"""Scenario name -> factory."""


def get_scenario(name: str) -> Scenario:
    """The scenario registered under ``name``."""
    try:
        factory = SCENARIOS[name]
    except KeyError:
        known = ", ".join(sorted(SCENARIOS))
        raise ValueError(f"unknown scenario {name!r}; known scenarios: {known}") from None
    return factory()


__all__ = [
    "SCENARIOS",
    "InitialState",
    "InitialStateDistribution",
    "Scenario",
    "get_scenario",
]
