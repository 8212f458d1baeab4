"""Sensor noise on the vehicle's view of the pedestrians: off by default, seeded, bounded."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.env import SharedSpaceEnv
from negotiation.scenarios import ObservationNoise, get_scenario

NOISE = ObservationNoise(position_std=0.05, velocity_std=0.05)


def views(noise: ObservationNoise, seed: int, steps: int = 5) -> list[tuple[np.ndarray, ...]]:
    """(vehicle's view, pedestrian's own state) of the pedestrians for a few steps."""
    scenario = dataclasses.replace(get_scenario("crossing"), observation_noise=noise)
    env = SharedSpaceEnv(scenario)
    obs, _ = env.reset(seed=seed)
    out: list[tuple[np.ndarray, ...]] = []
    for _ in range(steps):
        out.append((obs[VEHICLE]["pedestrians"].copy(), obs["pedestrian_0"]["self"].copy(),
                    np.concatenate([env.world.positions, env.world.velocities], axis=1)))
        obs, *_ = env.step({VEHICLE: {"acceleration": 0.0},
                            "pedestrian_0": {"velocity": [0.0, 1.4]}})
    return out


def test_default_is_off_and_exact() -> None:
    assert not get_scenario("paper-mixed").observation_noise.active
    for seen, own, truth in views(ObservationNoise(), seed=3):
        assert np.array_equal(seen, truth) and np.array_equal(own[None], truth)


def test_noise_reaches_only_the_vehicle_and_has_its_size() -> None:
    errors = []
    for seed in range(40):
        for seen, own, truth in views(NOISE, seed):
            assert np.array_equal(own[None], truth)  # the pedestrian knows where it is
            errors.append(seen - truth)
    std = np.std(np.concatenate(errors), axis=0)
    assert std == pytest.approx([0.05] * 4, rel=0.2)


def test_seeded_noise_is_reproducible() -> None:
    first, again = views(NOISE, seed=7), views(NOISE, seed=7)
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(first, again, strict=True))
    other = views(NOISE, seed=8)
    assert not np.allclose(first[1][0] - first[1][2], other[1][0] - other[1][2])


def test_noisy_scenarios_are_registered() -> None:
    for name in ("paper-sfm-noisy", "paper-mixed-noisy"):
        assert get_scenario(name).observation_noise == NOISE


def test_bad_noise_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"ObservationNoise.velocity_std must lie in \[0.0, 5.0\]"):
        ObservationNoise(velocity_std=-0.1)
