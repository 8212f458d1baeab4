"""Scenario definitions and their registry."""

from __future__ import annotations

from collections.abc import Callable

from negotiation.scenarios.base import (
    InitialState,
    InitialStateDistribution,
    ObservationNoise,
    Scenario,
)
from negotiation.scenarios.crossing import (
    crossing,
    crossing_deterministic,
    paper_mixed,
    paper_mixed_noisy,
    paper_sfm,
    paper_sfm_noisy,
)
from negotiation.scenarios.crowd import crowd, crowd_two_way
from negotiation.scenarios.two_way import two_way

SCENARIOS: dict[str, Callable[[], Scenario]] = {
    "crossing": crossing,
    "crossing-deterministic": crossing_deterministic,
    "paper-sfm": paper_sfm,
    "paper-mixed": paper_mixed,
    "crowd": crowd,
    "crowd-two-way": crowd_two_way,
    "paper-sfm-noisy": paper_sfm_noisy,
    "paper-mixed-noisy": paper_mixed_noisy,
    "two-way": two_way,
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
    "ObservationNoise",
    "Scenario",
    "get_scenario",
]
