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
    """The paper's first evaluation (Table I): pedestrians follow the social force model."""
    return Scenario(
        name="paper-sfm",
        description="Table I: the crossing with SFM pedestrians and the paper's perturbations.",
        pedestrian_model="social-force",
        # tuned: negotiation tune --controller NAME --scenario paper-sfm --trials 50 --seed 0
        controller_overrides={
            "explicit-mpc": {"w_acc": 0.3378684968835466, "w_speed": 0.08283466420360791,
                             "w_dist": 131.81439290831884},
            "implicit-mpc": {"w_acc": 0.45134018206952436, "w_speed": 0.05825597698606011,
                             "w_dist": 62.8634439476438},
            "rule-based": {"target_speed": 5.706222403459903, "high_intention": 0.9947481037335199,
                           "medium_intention": 0.18138335035897551,
                           "stop_gain": 2.3128059433797348},
        },
    )


def paper_mixed() -> Scenario:
    """The paper's second evaluation (Table II): SFM or constant-speed pedestrian per episode."""
    return Scenario(
        name="paper-mixed",
        description="Table II: per episode an SFM pedestrian or a constant-speed walker.",
        pedestrian_model="mixed",
        initial=InitialStateDistribution(constant_speed_probability=0.5),
        # both MPCs keep a contingency branch against a constant-speed prediction of each
        # pedestrian the belief still holds plausibly non-reactive (paper Sec. IV-B). Weights:
        # paper-sfm's (a 10-trial re-tune on paper-mixed training seeds did not beat them);
        # comfort bound and an emergency-stop contingency for unlikely non-reactive pedestrians
        # chosen on training seeds (base 1000, 40 runs: explicit -4.95 -> -4.49, implicit
        # -6.30 -> -6.14)
        controller_overrides={
            "explicit-mpc": {"mixed": 1.0, "w_acc": 0.3378684968835466,
                             "w_speed": 0.08283466420360791, "w_dist": 131.81439290831884,
                             "a_comfort": -2.5, "contingency_emergency_belief": 0.5},
            "implicit-mpc": {"mixed": 1.0, "w_acc": 0.45134018206952436,
                             "w_speed": 0.05825597698606011, "w_dist": 62.8634439476438,
                             "a_comfort": -2.5, "contingency_emergency_belief": 0.5},
            "rule-based": {"target_speed": 9.114044618430679, "high_intention": 0.9052164216791279,
                           "medium_intention": 0.025071179278694886,
                           "stop_gain": 3.243823443301982},
        },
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
