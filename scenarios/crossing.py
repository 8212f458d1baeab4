"""The unsignalized crossing of the paper, with and without perturbations."""

from __future__ import annotations

import dataclasses

from negotiation.scenarios.base import InitialStateDistribution, ObservationNoise, Scenario

SENSOR_NOISE = ObservationNoise(position_std=0.05, velocity_std=0.05)
"""The noise of the ``-noisy`` variants: 0.05 m on positions, 0.05 m/s on velocities."""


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
    """The crossing of the paper's first evaluation (Table I; set-up: ``paper-sfm``)."""
    return Scenario(
        name="paper-sfm",
        description="Table I: the crossing with SFM pedestrians and the paper's perturbations.",
    )


def paper_mixed() -> Scenario:
    """The crossing of the paper's second evaluation (Table II; set-up: ``paper-mixed``).

    Half the pedestrians walk at constant speed, drawn per seat and episode.
    """
    return Scenario(
        name="paper-mixed",
        description="Table II: per episode an SFM pedestrian or a constant-speed walker.",
        initial=InitialStateDistribution(constant_speed_probability=0.5),
    )


def with_sensor_noise(scenario: Scenario) -> Scenario:
    """``scenario`` with :data:`SENSOR_NOISE` on the observed pedestrians, as ``<name>-noisy``."""
    return dataclasses.replace(
        scenario, name=f"{scenario.name}-noisy", observation_noise=SENSOR_NOISE,
        description=f"{scenario.description} Observed pedestrians: sensor noise.",
    )


def paper_sfm_noisy() -> Scenario:
    """Table I with sensor noise on the observed pedestrian states."""
    return with_sensor_noise(paper_sfm())


def paper_mixed_noisy() -> Scenario:
    """Table II with sensor noise on the observed pedestrian states."""
    return with_sensor_noise(paper_mixed())
