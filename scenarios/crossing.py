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


def paper_sfm() -> Scenario:
    """The paper's first evaluation (Table I): pedestrians follow the social force model."""
    return Scenario(
        name="paper-sfm",
        description="Table I: the crossing with SFM pedestrians and the paper's perturbations.",
        pedestrian_model="social-force",
    )


def paper_mixed() -> Scenario:
    """The paper's second evaluation (Table II): SFM or constant-speed pedestrian per episode."""
    return Scenario(
        name="paper-mixed",
        description="Table II: per episode an SFM pedestrian or a constant-speed walker.",
        pedestrian_model="mixed",
        initial=InitialStateDistribution(constant_speed_probability=0.5),
        # both MPCs add a constant-speed prediction of each pedestrian (paper Sec. IV-B)
        controller_overrides={"explicit-mpc": {"mixed": 1.0}, "implicit-mpc": {"mixed": 1.0}},
    )
