import dataclasses

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.mpc.controller import MpcControllerParams, MpcVehicle
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.problem import MpcProblem
from negotiation.agents.mpc.relevance import (
    INERT_OFFSET,
    WALL_MARGIN,
    WALL_SPEED,
    Relevance,
    RelevanceParams,
    earliest_reach,
    lowest_reach,
    reachable_interval,
)
from negotiation.agents.mpc.solution import PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.agents.protocol import Seat
from negotiation.agents.registry import vehicle_factory
from negotiation.scenarios import get_scenario
from negotiation.scenarios.setup import get_setup

SCENARIO = get_scenario("crowd")
PARAMS = ProblemSpec.for_scenario(SCENARIO, MpcParams())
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


def test_the_smallest_problem_that_holds_every_relevant_pedestrian_is_chosen() -> None:
    relevance = Relevance(50, PARAMS, MAX_SPEED, RelevanceParams(max_pedestrians=3,
                                                                larger_blocks=(5, 12)))
    assert relevance.block_counts == (3, 5, 12)
    positions = np.array([[30.0, 0.0], [1.0, 4.0], [3.0, 0.5], [200.0, 0.0], [5.0, 9.0],
                          [2.0, -2.0]])
    first = earliest_reach(0.0, 6.0, positions, PARAMS, MAX_SPEED)
    assert not np.isfinite(first[3])  # 200 m ahead: out of reach
    selection = relevance.select(0.0, 6.0, positions)
    assert selection.blocks == 5 and selection.x_cap is None and not selection.brake
    assert selection.chosen.tolist() == np.flatnonzero(np.isfinite(first)).tolist()
    assert (relevance.enlarged, relevance.overflows) == (1, 0)
    assert relevance.select(0.0, 6.0, positions[[0, 1, 3]]).blocks == 3
    assert relevance.enlarged == 1
    relevance.reset()
    assert (relevance.enlarged, relevance.overflows, relevance.uncovered) == (0, 0, 0)


def test_an_overflow_keeps_the_lowest_reaching_and_walls_off_the_rest() -> None:
    relevance = Relevance(50, PARAMS, MAX_SPEED, RelevanceParams(max_pedestrians=3,
                                                                larger_blocks=()))
    positions = np.array([[30.0, 0.0], [1.0, 4.0], [3.0, 0.5], [200.0, 0.0], [5.0, 9.0],
                          [2.0, -2.0]])
    selection = relevance.select(-20.0, 6.0, positions)
    lowest = lowest_reach(-20.0, 6.0, positions, PARAMS, MAX_SPEED)
    assert np.isfinite(lowest).tolist() == np.isfinite(
        earliest_reach(-20.0, 6.0, positions, PARAMS, MAX_SPEED)).tolist()
    assert relevance.overflows == 1 and selection.blocks == 3 and not selection.brake
    assert selection.chosen.tolist() == [1, 5]  # the two with the lowest reach
    relevant = np.flatnonzero(np.isfinite(lowest))
    left_out = np.setdiff1d(relevant, selection.chosen)
    assert left_out.tolist() == [2, 4]
    assert selection.x_cap == pytest.approx(lowest[left_out].min() - WALL_MARGIN)
    assert lowest[selection.chosen].max() <= lowest[left_out].min()
    # more pedestrians than blocks beside the vehicle: no wall can stand ahead of it
    beside = np.array([[0.5, 1.0], [1.0, -1.0], [-0.5, 1.5], [0.0, 2.0]])
    stuck = relevance.select(0.0, 6.0, beside)
    assert stuck.brake and stuck.x_cap == pytest.approx(-WALL_MARGIN)
    assert relevance.uncovered == 1


@pytest.mark.parametrize("seed", range(5))
def test_a_pedestrian_left_out_by_an_overflow_cannot_reach_a_plan_below_the_wall(
    seed: int,
) -> None:
    rng = np.random.default_rng(seed)
    relevance = Relevance(1000, PARAMS, MAX_SPEED, RelevanceParams(max_pedestrians=20))
    x0, v0 = rng.uniform(-22.0, -15.0), rng.uniform(2.0, 8.0)
    positions = np.column_stack([rng.uniform(0.0, 40.0, 1000), rng.uniform(-12.0, 12.0, 1000)])
    selection = relevance.select(x0, v0, positions)
    first = earliest_reach(x0, v0, positions, PARAMS, MAX_SPEED)
    assert relevance.overflows == 1 and not selection.brake and selection.x_cap is not None
    assert selection.chosen.shape[0] == 19
    left_out = np.setdiff1d(np.flatnonzero(np.isfinite(first)), selection.chosen)
    assert left_out.shape[0] > 20  # the test is not trivial
    # every position up to the cap plus (nearly) its margin, which covers the solver's
    # tolerance and the soft violation a controller accepts, that the vehicle can take at
    # step i, on a grid, against a pedestrian walking
    # straight at its top speed: the gap stays above d_min
    x_lo, x_hi = reachable_interval(x0, v0, PARAMS)
    assert WALL_MARGIN > MpcControllerParams().max_soft_violation
    top = np.minimum(x_hi, selection.x_cap + 0.99 * WALL_MARGIN)
    assert (x_lo <= selection.x_cap).all()  # full braking stays below the cap
    grid = x_lo[:, None] + (top - x_lo)[:, None] * np.linspace(0.0, 1.0, 201)[None]  # (N+1, G)
    t = PARAMS.dt * np.arange(PARAMS.horizon_steps + 1)
    gap = np.hypot(positions[left_out, 0, None, None] - grid[None],
                   positions[left_out, 1, None, None]) - MAX_SPEED * t[None, :, None]
    assert gap.min() > PARAMS.d_min


@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_the_wall_keeps_the_solved_plan_below_the_cap(kind: str) -> None:
    relevance = Relevance(12, PARAMS, MAX_SPEED, RelevanceParams(max_pedestrians=4,
                                                                larger_blocks=()))
    # one step's step cannot jump past the wall
    assert PARAMS.v_max * PARAMS.dt < 2.0 * relevance.wall_distance()
    # three off the road with the lowest reach are kept; nine on the road ahead are left out
    x = np.r_[-12.0, -10.0, -8.0, np.linspace(0.0, 20.0, 9)]
    y = np.r_[-9.0, 9.0, -9.5, np.tile([0.0, -1.5, 1.5], 3)]
    predicted = np.repeat(np.column_stack((x, y))[:, None, :], PARAMS.horizon_steps + 1, axis=1)
    every = PedestrianInputs(x=x, y=y, predicted=predicted if kind == "implicit" else None)
    picked = relevance.pick(every, -25.0, 8.0)
    selection = relevance.last
    assert selection is not None and selection.x_cap is not None and not selection.brake
    assert selection.chosen.tolist() == [0, 1, 2]
    assert np.asarray(picked.x).shape == (4,)
    assert np.asarray(picked.x)[3] == pytest.approx(selection.x_cap + relevance.wall_distance())
    assert np.asarray(picked.v_ref)[3] == WALL_SPEED
    problem = MpcProblem(PARAMS, kind, 4)
    solution = problem.solve(-25.0, 8.0, picked)
    assert solution.success
    # the solver's tolerance and an accepted soft violation stay within the wall's margin
    reach = solution.vehicle_states[:, 0].max()
    assert reach <= selection.x_cap + MpcControllerParams().max_soft_violation
    # without the wall the plan would pass the cap
    problem.reset()
    far = np.full((1, PARAMS.horizon_steps + 1, 2), -INERT_OFFSET)
    unwalled = dataclasses.replace(
        picked, x=np.r_[np.asarray(picked.x)[:3], -INERT_OFFSET],
        y=np.r_[np.asarray(picked.y)[:3], -INERT_OFFSET],
        predicted=None if picked.predicted is None else np.concatenate(
            [np.asarray(picked.predicted)[:3], far]),
    )
    assert problem.solve(-25.0, 8.0, unwalled).vehicle_states[:, 0].max() > selection.x_cap + 1.0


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
    assert {k: p.n_pedestrians for k, p in vehicle.problems.items()} == {6: 6, 8: 8, 12: 12, 20: 20}
    observations, _ = env.reset(seed=0)
    vehicle.reset(0)
    action = vehicle.act(observations[VEHICLE])
    assert np.isfinite(action["acceleration"]).all()
    assert vehicle.last_solution is not None


@pytest.mark.parametrize(("field", "value", "message"), [
    ("max_pedestrians", 0, r"max_pedestrians must be an integer in \[1, 20\], got 0"),
    ("max_pedestrians", 21, r"max_pedestrians must be an integer in \[1, 20\], got 21"),
    ("max_speed", -1.0, "max_speed must be a finite speed > 0 m/s or None, got -1.0"),
    ("larger_blocks", (12, 6), r"larger_blocks must be a strictly ascending tuple of integers "
                               r"in \[2, 20\], got \(12, 6\)"),
    ("larger_blocks", (12, 21), r"larger_blocks must be .* got \(12, 21\)"),
    ("larger_blocks", [12], r"larger_blocks must be .* got \[12\]"),
])
def test_bad_relevance_params_are_rejected(field: str, value: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(RelevanceParams(), **{field: value})


def test_block_counts_stay_within_the_crowd_and_start_with_the_default() -> None:
    assert RelevanceParams(max_pedestrians=6).block_counts(50) == (6, 8, 12, 20)
    assert RelevanceParams(max_pedestrians=6).block_counts(10) == (6, 8, 10)
    assert RelevanceParams(max_pedestrians=6).block_counts(1) == (1,)
    assert RelevanceParams().block_counts(50) == (20,)
    assert RelevanceParams(max_pedestrians=14).block_counts(50) == (14, 20)


def test_an_uncovered_overflow_brakes_without_solving() -> None:
    from negotiation.env import SharedSpaceEnv

    env = SharedSpaceEnv(SCENARIO)
    config = dataclasses.replace(
        get_setup("crowd").config_for("explicit-mpc"),
        relevance=RelevanceParams(max_pedestrians=3, larger_blocks=()),
    )
    vehicle = vehicle_factory("explicit-mpc")(Seat(VEHICLE, SCENARIO, config))
    assert isinstance(vehicle, MpcVehicle)
    assert sorted(vehicle.problems) == [3]
    observations, _ = env.reset(seed=0)
    vehicle.reset(0)
    observation = dict(observations[VEHICLE])
    x = float(observation["vehicle"][0])
    crowd = np.array(observation["pedestrians"], dtype=np.float64)
    crowd[:, 0] += 500.0  # all far ahead but four beside the vehicle
    crowd[:4, 0:2] = [[x + 0.5, 3.0], [x + 1.0, -3.0], [x - 0.5, 3.5], [x, -4.0]]
    observation["pedestrians"] = crowd
    action = vehicle.act(observation)
    selection = vehicle.relevance.last
    assert selection is not None and selection.brake
    assert (vehicle.relevance.overflows, vehicle.relevance.uncovered) == (1, 1)
    assert vehicle.last_solution is None and vehicle.fallbacks == 1
    assert float(np.asarray(action["acceleration"]).reshape(-1)[0]) <= (
        SCENARIO.vehicle.min_acceleration + 1e-12)
