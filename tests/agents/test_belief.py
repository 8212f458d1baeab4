"""The behaviour belief: hypotheses win on their motion, with and without sensor noise."""

from __future__ import annotations

import numpy as np
import pytest

from negotiation.agents.belief import (
    HYPOTHESES,
    INTERACTIVE,
    NON_REACTIVE,
    WAITING,
    BeliefParams,
    PedestrianBelief,
)

DT = 0.1
STOP_LINE = 2.0  # [m]


def walker(steps: int, speed: float = 1.4, y0: float = -3.5) -> list[tuple[float, float]]:
    """(y, vy) of a constant-velocity walker towards the road."""
    return [(y0 + speed * DT * i, speed) for i in range(steps)]


def slower(steps: int, speed: float = 1.4, decel: float = 0.4, y0: float = -4.5,
           ) -> list[tuple[float, float]]:
    """(y, vy) of a pedestrian slowing gently (``decel`` [m/s^2]) towards the road."""
    out, y, v = [], y0, speed
    for _ in range(steps):
        out.append((y, v))
        v_next = max(v - decel * DT, 0.0)
        y += 0.5 * (v + v_next) * DT
        v = v_next
    return out


def stopper(steps: int, speed: float = 1.4, y0: float = -3.5) -> list[tuple[float, float]]:
    """(y, vy) of a pedestrian braking uniformly to stand at the stop line."""
    return slower(steps, speed, speed**2 / (2.0 * (abs(y0) - STOP_LINE)), y0)


def run(track: list[tuple[float, float]], noise: float = 0.0, seed: int = 0,
        intention: float = 0.5, interactive: float | None = None,
        filtered: bool = False) -> np.ndarray:
    """Feed a track to a one-pedestrian belief; return the final (3,) probabilities."""
    rng = np.random.default_rng(seed)
    params = BeliefParams(observation_std=max(0.02, noise), velocity_filter=filtered)
    belief = PedestrianBelief(1, DT, params, stop_line=STOP_LINE)
    out = belief.probabilities
    for y, vy in track:
        pos = np.array([[0.0, y]]) + noise * rng.standard_normal((1, 2))
        vel = np.array([[0.0, vy]]) + noise * rng.standard_normal((1, 2))
        nxt = None if interactive is None else np.array([[0.0, interactive]])
        out = belief.update(pos, vel, np.array([intention]), nxt)
    return out[0]


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_a_constant_walker_is_believed_non_reactive(noise: float) -> None:
    # the interactive model expects this pedestrian to slow down to 0.5 m/s: it does not
    probs = [run(walker(15), noise, seed, intention=0.1, interactive=0.5) for seed in range(10)]
    assert all(p[NON_REACTIVE] > 0.8 for p in probs), probs


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_a_pedestrian_stopping_at_the_kerb_is_believed_waiting(noise: float) -> None:
    probs = [run(stopper(15), noise, seed, intention=0.9, interactive=1.4) for seed in range(10)]
    assert all(p[WAITING] > 0.6 for p in probs), probs


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_the_filtered_belief_tells_walkers_from_stoppers(noise: float) -> None:
    walkers = [run(walker(15), noise, seed, 0.1, 0.5, filtered=True) for seed in range(10)]
    assert all(p[NON_REACTIVE] > 0.8 for p in walkers), walkers
    stoppers = [run(stopper(15), noise, seed, 0.9, 1.4, filtered=True) for seed in range(10)]
    assert all(p[WAITING] > 0.6 for p in stoppers), stoppers


def test_the_filter_sees_a_gentle_deceleration_through_the_noise() -> None:
    # 0.04 m/s per step, below the 0.07 m/s noise of one velocity difference: each step
    # alone is no evidence, the constant-velocity filter's growing lag is
    def non_reactive(filtered: bool) -> np.ndarray:
        return np.array([run(slower(12), 0.05, seed, interactive=1.4, filtered=filtered)
                         for seed in range(20)])
    filtered, plain = non_reactive(True), non_reactive(False)
    assert filtered[:, NON_REACTIVE].max() < 0.2, filtered
    assert filtered[:, WAITING].min() > 0.75, filtered
    assert filtered[:, NON_REACTIVE].mean() < 0.5 * plain[:, NON_REACTIVE].mean()


def test_a_pedestrian_following_the_interactive_model_is_believed_interactive() -> None:
    # the model predicts (and the pedestrian walks) a speed the other hypotheses do not
    track = [(-3.5 + 0.1 * i, 1.4 - 0.1 * (i + 1)) for i in range(8)]
    rng_free = PedestrianBelief(1, DT, stop_line=STOP_LINE)
    out = rng_free.probabilities
    for i, (y, vy) in enumerate(track):
        nxt = np.array([[0.0, 1.4 - 0.1 * (i + 2)]])
        out = rng_free.update(np.array([[0.0, y]]), np.array([[0.0, vy]]), np.array([0.5]), nxt)
    assert out[0, INTERACTIVE] > 0.8


def test_no_hypothesis_dies_and_rows_sum_to_one() -> None:
    params = BeliefParams()
    p = run(walker(40), interactive=0.0)
    assert p.min() >= params.floor - 1e-12
    assert p.sum() == pytest.approx(1.0)
    assert len(HYPOTHESES) == p.shape[0]


def test_a_walker_who_stops_is_picked_up_again() -> None:
    # walks at constant speed, then brakes to stand at the stop line
    track = walker(10, y0=-5.0) + stopper(20, y0=-3.6)
    assert run(track)[WAITING] > 0.6


def test_intention_is_only_a_cue() -> None:
    # a walker signalling "I wait" (intention 0) is still believed non-reactive by its motion
    assert run(walker(10), intention=0.0, interactive=0.7)[NON_REACTIVE] > 0.8
    # before any evidence, intention shifts the prior between waiting and interactive
    low = PedestrianBelief(1, DT).prior(np.array([0.0]))[0]
    high = PedestrianBelief(1, DT).prior(np.array([1.0]))[0]
    assert low[WAITING] > high[WAITING] and high[INTERACTIVE] > low[INTERACTIVE]


def test_reset_forgets() -> None:
    belief = PedestrianBelief(1, DT)
    for y, vy in walker(5):
        belief.update(np.array([[0.0, y]]), np.array([[0.0, vy]]), np.array([0.5]))
    belief.reset()
    assert np.allclose(belief.probabilities, 1.0 / 3.0)


def test_probabilities_are_read_only() -> None:
    with pytest.raises(ValueError):
        PedestrianBelief(2, DT).probabilities[0, 0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"floor": 0.5}, r"BeliefParams.floor must lie in \[0.0, 0.3\]"),
        ({"process_std": 0.0}, "BeliefParams.process_std must be a finite number > 0"),
        ({"prior_interactive": 0.9}, "BeliefParams priors must sum to 1"),
        ({"cue_weight": 0.35}, "BeliefParams.cue_weight must lie in"),
        ({"velocity_filter": 1}, "BeliefParams.velocity_filter must be a bool"),
    ],
)
def test_bad_params_are_rejected(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        BeliefParams(**kwargs)


def test_bad_observations_are_rejected() -> None:
    belief = PedestrianBelief(1, DT)
    with pytest.raises(ValueError, match="velocities must be finite with shape"):
        belief.update(np.zeros((1, 2)), np.array([[np.nan, 0.0]]), np.array([0.5]))
    with pytest.raises(ValueError, match="positions must be finite with shape"):
        belief.update(np.zeros((2, 2)), np.zeros((1, 2)), np.array([0.5]))
    with pytest.raises(ValueError, match="n_pedestrians must be an integer >= 0"):
        PedestrianBelief(-1, DT)
