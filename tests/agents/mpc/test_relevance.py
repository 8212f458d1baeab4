import dataclasses

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.mpc.controller import MpcVehicle, mpc_params_for
from negotiation.agents.mpc.problem import PedestrianInputs
from negotiation.agents.mpc.relevance import (
    INERT_OFFSET,
    Relevance,
    RelevanceParams,
    earliest_reach,
)
from negotiation.agents.protocol import Seat
from negotiation.agents.registry import vehicle_factory
from negotiation.scenarios import get_scenario
from negotiation.scenarios.setup import get_setup

SCENARIO = get_scenario("crowd")
PARAMS = mpc_params_for(SCENARIO)
MAX_SPEED = SCENARIO.pedestrian.max_speed


def vehicle_plans(x0: float, v0: float, rng: np.random.Generator, count: int) -> np.ndarray:
    """Centre positions ``(count, N+1)`` of admissible plans: extremes, bang-bang and random."""
    p = PARAMS
    n = p.horizon_steps
    inputs = [np.full(n, p.a_max), np.full(n, p.a_min), np.zeros(n)]
    for switch in range(0, n + 1, 5):
        inputs.append(np.r_[np.full(switch, p.a_max), np.full(n - switch, p.a_min)])
        inputs.append(np.r_[np.full(switch, p.a_min), np.full(n - switch, p.a_max)])
    inputs += list(rng.uniform(p.a_min, p.a_max, size=(count, n)))
    paths = []
    for u in inputs:
        x, v, path = x0, v0, [x0]
        for a in u:
            a = min(max(a, (p.v_min - v) / p.dt), (p.v_max - v) / p.dt)  # speed bounds hold
            x, v = x + v * p.dt + 0.5 * a * p.dt**2, v + a * p.dt
            path.append(x)
        paths.append(path)
    return np.array(paths)


@pytest.mark.parametrize("seed", range(5))
def test_a_pedestrian_left_out_cannot_reach_the_path_band_within_the_horizon(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x0, v0 = rng.uniform(-20.0, 5.0), rng.uniform(0.0, PARAMS.v_max)
    positions = np.column_stack([rng.uniform(-40.0, 60.0, 400), rng.uniform(-15.0, 15.0, 400)])
    first = earliest_reach(x0, v0, positions, PARAMS, MAX_SPEED)
    left_out = ~np.isfinite(first)
    assert 20 < left_out.sum() < 380  # the test is not trivial either way
    # walking straight at its top speed to where the vehicle's centre is at step i, a
    # pedestrian gets no closer than |p0 - c_i| - v_max t_i; for every admissible plan
    # and every step that stays above d_min (the band's half-width)
    centres = vehicle_plans(x0, v0, rng, 300)  # (plans, N+1)
    t = PARAMS.dt * np.arange(PARAMS.horizon_steps + 1)
    gap = np.hypot(positions[left_out, 0, None, None] - centres[None],
                   positions[left_out, 1, None, None]) - MAX_SPEED * t
    assert gap.min() > PARAMS.d_min
    # and each selected pedestrian can reach it at its first step under one of the extremes
    chosen = np.flatnonzero(~left_out)
    steps = first[chosen].astype(int)
    reach = np.hypot(
        np.maximum(np.abs(positions[chosen, 0, None] - centres[:, steps].T) - 0.0, 0.0),
        positions[chosen, 1, None],
    ).min(axis=1) - MAX_SPEED * t[steps]
    assert (reach <= np.sqrt(2.0) * PARAMS.d_min + 1e-9).all()


def test_selection_fills_the_slots_and_keeps_the_earliest_when_they_overflow() -> None:
    relevance = Relevance(50, PARAMS, MAX_SPEED, RelevanceParams(max_pedestrians=3))
    positions = np.array([[30.0, 0.0], [1.0, 4.0], [3.0, 0.5], [200.0, 0.0], [5.0, 9.0],
                          [2.0, -2.0]])
    chosen = relevance.select(0.0, 6.0, positions)
    first = earliest_reach(0.0, 6.0, positions, PARAMS, MAX_SPEED)
    assert not np.isfinite(first[3])  # 200 m ahead: out of reach
    assert relevance.overflows == 1
    assert chosen.tolist() == sorted(np.argsort(first, kind="stable")[:3].tolist())
    assert (first[chosen].max() <= np.sort(first)[3])


def test_unused_slots_hold_inert_pedestrians_and_a_full_selection_passes_through() -> None:
    relevance = Relevance(4, PARAMS, MAX_SPEED)
    assert relevance.slots == 4
    near = PedestrianInputs(x=[2.0, 3.0, 4.0, 5.0], y=[-3.0, -2.0, 2.0, 3.0])
    assert relevance.pick(near, 0.0, 6.0) is near
    far = PedestrianInputs(x=[2.0, 500.0, 4.0, 600.0], y=[-3.0, -2.0, 2.0, 3.0],
                           predicted=np.zeros((4, PARAMS.horizon_steps + 1, 2)))
    picked = relevance.pick(far, 0.0, 6.0)
    assert np.asarray(picked.x).tolist() == [2.0, 4.0, -INERT_OFFSET, -INERT_OFFSET]
    assert np.asarray(picked.y).tolist() == [-3.0, 2.0, -INERT_OFFSET, -INERT_OFFSET]
    assert np.asarray(picked.d_min).tolist() == [PARAMS.d_min] * 2 + [0.0] * 2
    assert np.asarray(picked.w3_scale)[2:].max() < 1e-9
    assert np.asarray(picked.predicted)[2:, :, 1].max() == -INERT_OFFSET


@pytest.mark.parametrize("kind", ["explicit-mpc", "implicit-mpc"])
def test_an_mpc_for_the_50_pedestrian_crowd_solves_with_its_slots(kind: str) -> None:
    from negotiation.env import SharedSpaceEnv

    env = SharedSpaceEnv(SCENARIO)
    vehicle = vehicle_factory(kind)(Seat(VEHICLE, SCENARIO, get_setup("crowd").config_for(kind)))
    assert isinstance(vehicle, MpcVehicle)
    assert vehicle.problem.n_pedestrians == 6
    observations, _ = env.reset(seed=0)
    vehicle.reset(0)
    action = vehicle.act(observations[VEHICLE])
    assert np.isfinite(action["acceleration"]).all()
    assert vehicle.last_solution is not None


@pytest.mark.parametrize(("field", "value", "message"), [
    ("max_pedestrians", 0, r"max_pedestrians must be an integer in \[1, 20\], got 0"),
    ("max_pedestrians", 21, r"max_pedestrians must be an integer in \[1, 20\], got 21"),
    ("max_speed", -1.0, "max_speed must be a finite speed > 0 m/s or None, got -1.0"),
])
def test_bad_relevance_params_are_rejected(field: str, value: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(RelevanceParams(), **{field: value})
