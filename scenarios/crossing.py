"""The unsignalized crossing of the paper, with and without perturbations."""

from __future__ import annotations

from negotiation.scenarios.base import InitialStateDistribution, Scenario


def crossing() -> Scenario:
    """The paper's crossing with its initial-state perturbations (Sec. IV-B)."""
    return Scenario(
        name="crossing",
        description="Vehicle from (-12.5, 0) m meets pedestrians at x = 0; paper perturbations.",
    )


def crossing_deterministic() -> Scenario:
    """The paper's crossing at the perturbations' means: a pedestrian who intends to cross."""
    return Scenario(
        name="crossing-deterministic",
        description="The crossing without perturbations; intention 0.9, intends to cross.",
        initial=InitialStateDistribution(
            vehicle_speed_std=0.0,
            pedestrian_x_std=0.0,
            pedestrian_distance_std=0.0,
            pedestrian_speed_std=0.0,
            intent_probability=1.0,
            intention_with_intent=(0.9, 0.9),
        ),
    )
