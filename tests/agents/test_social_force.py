"""Tests of the multi-state social force model (negotiation.agents.social_force)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from negotiation.agents.social_force import (
    CrossingState,
    SfmState,
    SocialForceParams,
    VehicleSnapshot,
    destinations,
    initial_state,
    pedestrian_repulsion,
    predict_positions,
    sample_pedestrians,
    sfm_step,
    social_forces,
    update_states,
    vectorised_step,
    vehicle_repulsion,
)

DT = 0.1
PARAMS = SocialForceParams()
FAR = VehicleSnapshot(x=-1.0e4, v=10.0)  # effectively no vehicle


def one_pedestrian(
    *,
    x: float = 0.0,
    y: float = -3.5,
    intent: bool = True,
    v0: float = 1.3,
    gap: float = 4.0,
    params: SocialForceParams = PARAMS,
) -> SfmState:
    return initial_state(
        [[x, y]], [[x, 6.0]], [intent], [v0], [gap], params, velocities=[[0.0, v0]]
    )


def simulate(
    state: SfmState,
    vehicle_x0: float,
    vehicle_v: float,
    steps: int,
    params: SocialForceParams = PARAMS,
    yield_signal: bool | None = None,
) -> tuple[list[SfmState], list[VehicleSnapshot]]:
    """Run sfm_step with a constant-speed vehicle; returns states after each step."""
    states, vehicles = [], []
    for k in range(steps):
        vehicle = VehicleSnapshot(vehicle_x0 + vehicle_v * (k * DT), vehicle_v)
        state = sfm_step(state, vehicle, params, DT, yield_signal=yield_signal)
        states.append(state)
        vehicles.append(vehicle)
    return states, vehicles


# ---------------------------------------------------------------------------
# Parameters, construction, sampling
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("radius", -0.1, "radius"),
        ("mass", 0.0, "mass"),
        ("max_speed", float("nan"), "max_speed"),
        ("desired_speed_max", 0.5, "desired_speed_max"),
        ("desired_speed_mean", 2.3, "desired_speed_mean"),
        ("gap_min", 0.0, "gap_min"),
        ("fov_deg", 400.0, "fov_deg"),
        ("fov_weight_outside", 1.5, "fov_weight_outside"),
        ("kerb_offset", 2.5, "kerb_offset"),
        ("yield_gap_factor", 0.0, "yield_gap_factor"),
        ("ellipse_step_time", -1.0, "ellipse_step_time"),
    ],
)
def test_params_validation_names_value_and_range(field: str, value: float, needle: str) -> None:
    with pytest.raises(ValueError, match=needle) as info:
        SocialForceParams(**{field: value})
    message = str(info.value)
    assert "[" in message or "(" in message  # the allowed range is stated
    assert repr(value) in message


def test_params_are_frozen_and_defaults_from_sources() -> None:
    p = SocialForceParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.radius = 1.0
    assert p.radius == 0.27 and p.mass == 80.0 and p.max_speed == 2.5 and p.max_accel == 5.0
    assert p.ped_strength == 2.1 and p.ped_range == 0.3 and p.fov_deg == 200.0
    assert p.gap_mean == 4.0 and p.gap_std == 2.5
    assert p.relaxation_time == pytest.approx(80.0 / 300.0)
    assert p.reacts_to_yield is False


def test_vehicle_snapshot_validation() -> None:
    with pytest.raises(ValueError, match="length"):
        VehicleSnapshot(0.0, 1.0, length=0.0)
    with pytest.raises(ValueError, match="x"):
        VehicleSnapshot(float("inf"), 1.0)


def test_sample_pedestrians_reproducible_and_truncated() -> None:
    state_before = np.random.get_state()[1].copy()  # type: ignore[index]
    v0_a, gap_a = sample_pedestrians(np.random.default_rng(7), 5000, PARAMS)
    v0_b, gap_b = sample_pedestrians(np.random.default_rng(7), 5000, PARAMS)
    np.testing.assert_array_equal(v0_a, v0_b)
    np.testing.assert_array_equal(gap_a, gap_b)
    assert v0_a.shape == gap_a.shape == (5000,)
    assert v0_a.min() >= PARAMS.desired_speed_min and v0_a.max() <= PARAMS.desired_speed_max
    assert gap_a.min() >= PARAMS.gap_min and gap_a.max() <= PARAMS.gap_max
    assert abs(v0_a.mean() - 1.4) < 0.02
    assert 3.8 < gap_a.mean() < 5.0  # truncation at 1 s lifts the mean of N(4, 2.5)
    # the global numpy generator was not touched
    np.testing.assert_array_equal(np.random.get_state()[1], state_before)  # type: ignore[index]
    assert sample_pedestrians(np.random.default_rng(0), 0)[0].shape == (0,)
    with pytest.raises(ValueError, match="n"):
        sample_pedestrians(np.random.default_rng(0), -1)


def test_initial_state_infers_states_and_checks_shapes() -> None:
    state = initial_state(
        [[0.0, -4.0], [1.0, -1.0], [2.0, 1.9], [3.0, 4.0]],
        [[0.0, 6.0], [1.0, 6.0], [2.0, 6.0], [3.0, -6.0]],
        [True, True, True, False],
        [1.4] * 4,
        [4.0] * 4,
    )
    assert state.crossing_states.tolist() == [
        CrossingState.APPROACH,
        CrossingState.CROSS,
        CrossingState.FINISH,
        CrossingState.APPROACH,  # goal at -y: it starts on the +y side
    ]
    assert state.n == 4
    with pytest.raises(ValueError, match="goals"):
        initial_state([[0.0, -4.0]], [[0.0, 6.0], [0.0, 6.0]], [True], [1.4], [4.0])
    with pytest.raises(ValueError, match="desired_speeds"):
        initial_state([[0.0, -4.0]], [[0.0, 6.0]], [True], [0.0], [4.0])
    with pytest.raises(ValueError, match="crossing_states"):
        initial_state([[0.0, -4.0]], [[0.0, 6.0]], [True], [1.4], [4.0], crossing_states=[7])


def test_destinations_wait_point_then_goal() -> None:
    goals = np.array([[1.0, 6.0], [2.0, -6.0], [3.0, 6.0]])
    dest = destinations(goals, np.array([0, 1, 2]), PARAMS)
    np.testing.assert_allclose(dest, [[1.0, -2.0], [2.0, 2.0], [3.0, 6.0]])


# ---------------------------------------------------------------------------
# Behaviour
# ---------------------------------------------------------------------------


def test_far_vehicle_pedestrian_crosses_at_desired_speed() -> None:
    v0 = 1.3
    states, _ = simulate(one_pedestrian(v0=v0), FAR.x, FAR.v, 120)
    ys = np.array([s.positions[0, 1] for s in states])
    codes = [int(s.crossing_states[0]) for s in states]
    assert codes[-1] == CrossingState.FINISH
    assert CrossingState.WAIT not in codes[codes.index(CrossingState.CROSS) :]
    on_road = np.abs(ys) <= PARAMS.road_half_width
    # time on the road ~ road width / desired speed
    time_on_road = on_road.sum() * DT
    assert time_on_road == pytest.approx(PARAMS.road_width / v0, rel=0.12)
    speeds = np.array([np.linalg.norm(s.velocities[0]) for s in states])[on_road]
    assert np.median(speeds) == pytest.approx(v0, rel=0.05)
    assert speeds.max() <= v0 * 1.05
    # it ends at its goal on the far side
    np.testing.assert_allclose(states[-1].positions[0], [0.0, 6.0], atol=0.05)


def test_close_fast_vehicle_waits_at_kerb_then_crosses_after_it_passed() -> None:
    state = one_pedestrian(gap=4.0)
    x0, v = -25.0, 10.0
    states, vehicles = simulate(state, x0, v, 150)
    codes = [int(s.crossing_states[0]) for s in states]
    assert CrossingState.WAIT in codes
    first_cross = codes.index(CrossingState.CROSS)
    assert codes.index(CrossingState.WAIT) < first_cross
    # the decision to cross was taken once the vehicle's rear had passed the pedestrian
    deciding = vehicles[first_cross]
    x_ped = states[first_cross - 1].positions[0, 0]
    assert deciding.x - 0.5 * deciding.length > x_ped + PARAMS.radius
    # while waiting it stays in the near zone, never on the road
    for s in states[:first_cross]:
        y = s.positions[0, 1]
        assert y < -PARAMS.road_half_width
        if s.crossing_states[0] == CrossingState.WAIT:
            assert -PARAMS.wait_distance - PARAMS.arrival_tolerance <= y
    assert codes[-1] == CrossingState.FINISH


def test_pedestrian_without_intent_waits_in_near_zone_forever() -> None:
    state = one_pedestrian(intent=False)
    # a stopped vehicle: infinite gap, the perfect chance to cross, and still it waits
    states, _ = simulate(state, -8.0, 0.0, 600)
    codes = {int(s.crossing_states[0]) for s in states[30:]}
    assert codes == {CrossingState.WAIT}
    ys = np.array([s.positions[0, 1] for s in states[30:]])
    road, near_edge = PARAMS.road_half_width, PARAMS.road_half_width + PARAMS.near_zone_depth
    assert np.all((-near_edge <= ys) & (ys < -road))
    np.testing.assert_allclose(states[-1].positions[0], [0.0, -PARAMS.wait_distance], atol=1e-3)
    assert np.linalg.norm(states[-1].velocities[0]) < 1e-3


def test_stopped_vehicle_in_front_blocks_the_way() -> None:
    state = one_pedestrian(x=0.0, gap=1.0)
    states, _ = simulate(state, 0.5, 0.0, 80)  # standing right in front of the pedestrian
    assert {int(s.crossing_states[0]) for s in states[20:]} == {CrossingState.WAIT}


@pytest.mark.parametrize("offset", [0.0, 0.05, 0.3])
@pytest.mark.parametrize("ellipse_step_time", [2.0, 0.0])
def test_counterflow_pedestrians_do_not_pass_through_each_other(
    offset: float, ellipse_step_time: float
) -> None:
    params = SocialForceParams(ellipse_step_time=ellipse_step_time)
    state = initial_state(
        [[0.0, -3.0], [offset, 3.0]],
        [[0.0, 6.0], [offset, -6.0]],
        [True, True],
        [1.4, 1.4],
        [4.0, 4.0],
        params,
        velocities=[[0.0, 1.4], [0.0, -1.4]],
    )
    states, _ = simulate(state, FAR.x, FAR.v, 120, params)
    gaps = [np.linalg.norm(s.positions[0] - s.positions[1]) for s in states]
    if ellipse_step_time > 0.0:
        # Helbing's elliptical potential anticipates the other's step: they sidestep
        assert min(gaps) > 0.45
        np.testing.assert_allclose(states[-1].positions, [[0.0, 6.0], [offset, -6.0]], atol=0.1)
    else:
        # the circular potential is weak head-on; it still never lets them coincide
        assert min(gaps) > 0.02
    assert all(np.all(np.isfinite(s.positions)) for s in states)


def test_hurry_rule_speeds_up_a_threatened_crossing_pedestrian() -> None:
    pos = np.array([[0.0, -1.0]])
    vel = np.array([[0.0, 1.3]])
    goals = np.array([[0.0, 6.0]])
    states = np.array([CrossingState.CROSS])
    v0 = np.array([1.3])
    vehicle = VehicleSnapshot(-10.0, 10.0)  # TTC ~ 0.7 s < time to clear ~ 2.2 s
    calm = social_forces(
        pos, vel, states, goals, v0, vehicle, SocialForceParams(hurry_when_threatened=False)
    )
    hurried = social_forces(pos, vel, states, goals, v0, vehicle, PARAMS)
    assert hurried[0, 1] > calm[0, 1] + 1.0


def test_yield_signal_lowers_the_threshold_only_when_enabled() -> None:
    # front reaches the pedestrian in (0 - 0.27 - (-30 + 2.25)) / 10 = 2.75 s: between 2 and 4 s
    vehicle = VehicleSnapshot(-30.0, 10.0)
    pos = np.array([[0.0, -2.0]])
    goals = np.array([[0.0, 6.0]])
    waiting = np.array([CrossingState.WAIT])
    gap = np.array([4.0])
    intent = np.array([True])
    reacting = SocialForceParams(reacts_to_yield=True, yield_gap_factor=0.5)
    args = (pos, waiting, goals, gap, intent, vehicle)
    assert update_states(*args, PARAMS, yield_signal=np.array([True]))[0] == CrossingState.WAIT
    assert update_states(*args, reacting, yield_signal=np.array([False]))[0] == CrossingState.WAIT
    assert update_states(*args, reacting)[0] == CrossingState.WAIT
    assert update_states(*args, reacting, yield_signal=True)[0] == CrossingState.CROSS


def test_caps_on_speed_and_acceleration() -> None:
    # a pedestrian touching the vehicle feels a repulsion well above a_max
    state = initial_state(
        [[0.0, -1.0], [0.0, -1.2]],
        [[0.0, 6.0], [0.0, 6.0]],
        [True, True],
        [2.2, 2.2],
        [4.0, 4.0],
        velocities=[[0.0, 2.5], [0.0, 2.5]],
    )
    vehicle = VehicleSnapshot(0.0, 8.0)
    raw = social_forces(
        state.positions,
        state.velocities,
        state.crossing_states,
        state.goals,
        state.desired_speeds,
        vehicle,
        PARAMS,
    )
    assert np.linalg.norm(raw, axis=1).max() > PARAMS.max_accel
    prev = state
    for _ in range(30):
        nxt = sfm_step(prev, vehicle, PARAMS, DT)
        accel = np.linalg.norm(nxt.velocities - prev.velocities, axis=1) / DT
        assert accel.max() <= PARAMS.max_accel * (1 + 1e-12)
        assert np.linalg.norm(nxt.velocities, axis=1).max() <= PARAMS.max_speed * (1 + 1e-12)
        prev = nxt


def test_sfm_step_does_not_mutate_inputs() -> None:
    state = initial_state(
        [[0.0, -3.0], [1.0, -3.5]], [[0.0, 6.0], [1.0, 6.0]], [True, False], [1.4, 1.2], [3, 5]
    )
    copies = [np.copy(getattr(state, f.name)) for f in dataclasses.fields(state)]
    sfm_step(state, VehicleSnapshot(-10.0, 5.0), PARAMS, DT)
    predict_positions(state, VehicleSnapshot(-10.0, 5.0), PARAMS, DT, 10)
    for f, before in zip(dataclasses.fields(state), copies, strict=True):
        np.testing.assert_array_equal(getattr(state, f.name), before)
    with pytest.raises(ValueError, match="dt"):
        sfm_step(state, FAR, PARAMS, 0.0)


# ---------------------------------------------------------------------------
# Degenerate geometry: no NaN or inf
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("ellipse_step_time", [2.0, 0.0])
def test_no_nan_or_inf_at_zero_distances(ellipse_step_time: float) -> None:
    params = SocialForceParams(ellipse_step_time=ellipse_step_time)
    vehicle = VehicleSnapshot(x=0.0, v=5.0)
    positions = np.array(
        [
            [0.0, 0.0],  # at the vehicle's centre
            [0.0, 0.0],  # on top of the first, also at the centre
            [5.0, -3.0],  # standing
            [5.0, -3.0],  # on top of a standing pedestrian
            [8.0, -3.0],  # on the step segment of the next one
            [8.0, -4.0],  # walking +y straight at the previous one
            [2.25, 0.9],  # exactly on the vehicle's corner
        ]
    )
    velocities = np.array([[0, 0], [0, 1.0], [0, 0], [0, 0], [0, 0], [0, 1.4], [0, 0]], dtype=float)
    goals = np.column_stack((positions[:, 0], np.full(7, 6.0)))
    n = len(positions)
    for states in (np.zeros(n, dtype=np.int64), np.full(n, CrossingState.CROSS)):
        forces = social_forces(
            positions, velocities, states, goals, np.full(n, 1.4), vehicle, params
        )
        assert np.all(np.isfinite(forces))
    # the pedestrian at the centre is pushed back towards its own side (-y)
    assert vehicle_repulsion(positions[:1], goals[:1], vehicle, params)[0, 1] < 0.0
    # the one in the other's path is pushed sideways, and the pair pushes apart
    ped = pedestrian_repulsion(positions, velocities, goals - positions, params)
    assert np.all(np.isfinite(ped))
    assert ped[2, 0] < 0.0 < ped[3, 0] or ped[3, 0] < 0.0 < ped[2, 0]
    state = initial_state(
        positions,
        goals,
        np.ones(n, bool),
        np.full(n, 1.4),
        np.full(n, 3.0),
        params,
        velocities=velocities,
    )
    for _ in range(5):
        state = sfm_step(state, vehicle, params, DT)
        assert np.all(np.isfinite(state.positions)) and np.all(np.isfinite(state.velocities))
    prediction = predict_positions(state, vehicle, params, DT, 5)
    assert np.all(np.isfinite(prediction))
    single = initial_state([[0.0, 0.0]], [[0.0, 6.0]], [True], [1.4], [3.0], params)
    assert np.all(np.isfinite(predict_positions(single, vehicle, params, DT, 5)))


def test_keep_right_exactly_head_on() -> None:
    # alpha exactly on beta's step segment: pushed to alpha's right (+x when walking +y)
    positions = np.array([[0.0, -1.0], [0.0, 1.0]])
    velocities = np.array([[0.0, 1.4], [0.0, -1.4]])
    directions = np.array([[0.0, 1.0], [0.0, -1.0]])
    force = pedestrian_repulsion(positions, velocities, directions, PARAMS)
    assert force[0, 0] > 0.0 > force[1, 0]
    assert np.all(np.isfinite(force))


# ---------------------------------------------------------------------------
# Vectorised code against a straightforward per-pedestrian reference
# ---------------------------------------------------------------------------


def reference_forces(
    positions: np.ndarray,
    velocities: np.ndarray,
    states: np.ndarray,
    goals: np.ndarray,
    v0s: np.ndarray,
    vehicle: VehicleSnapshot,
    p: SocialForceParams,
) -> np.ndarray:
    """Per-pedestrian loop over the published formulas (no degenerate inputs)."""
    out = np.zeros_like(positions)
    half_l, half_w = 0.5 * vehicle.length, 0.5 * vehicle.width
    cos_phi = math.cos(math.radians(p.fov_deg / 2))
    for a in range(len(positions)):
        x, y = positions[a]
        vx, vy = velocities[a]
        side = 1.0 if goals[a, 1] >= 0 else -1.0
        if states[a] >= CrossingState.CROSS:
            dest = goals[a]
        else:
            dest = np.array([goals[a, 0], -side * (p.road_half_width + p.kerb_offset)])
        # Yang: hurry while crossing if 0 < TTC < time to clear the lane
        v0 = v0s[a]
        if p.hurry_when_threatened and states[a] == CrossingState.CROSS and vehicle.v > 0:
            d_lon = x - p.radius - (vehicle.x + half_l)
            if d_lon > 0:
                ttc = d_lon / vehicle.v
                d_rem = p.road_half_width + p.radius - side * y
                if ttc < d_rem / v0:
                    v0 = min(d_rem / ttc, p.max_speed)
        e = dest - positions[a]
        v_d = v0 * e / math.sqrt(e @ e + p.destination_softening**2)
        force = p.destination_gain / p.mass * (v_d - velocities[a])
        # Helbing & Molnar: elliptical potential, field of view
        e_hat = e / np.linalg.norm(e)
        for b in range(len(positions)):
            if b == a:
                continue
            r = positions[a] - positions[b]
            step = velocities[b] * p.ellipse_step_time
            q = r - step
            nr, nq = np.linalg.norm(r), np.linalg.norm(q)
            b_semi = 0.5 * math.sqrt((nr + nq) ** 2 - step @ step)
            grad_b = (nr + nq) / (4 * b_semi) * (r / nr + q / nq)
            f = p.ped_strength / p.ped_range * math.exp(-b_semi / p.ped_range) * grad_b
            seen = e_hat @ (-r) >= nr * cos_phi
            force = force + (f if seen else p.fov_weight_outside * f)
        # Yang: vehicle repulsion from the nearest point of the rectangle
        nearest = np.array(
            [min(max(x, vehicle.x - half_l), vehicle.x + half_l), min(max(y, -half_w), half_w)]
        )
        diff = positions[a] - nearest
        d = np.linalg.norm(diff)
        amp = p.vehicle_strength / p.mass
        force = force + amp * math.exp(-p.vehicle_range * (d - p.vehicle_margin - p.radius)) * (
            diff / d
        )
        out[a] = force
        del vx, vy
    return out


def reference_transitions(
    positions: np.ndarray,
    states: np.ndarray,
    goals: np.ndarray,
    gaps: np.ndarray,
    intent: np.ndarray,
    vehicle: VehicleSnapshot,
    p: SocialForceParams,
) -> np.ndarray:
    out = states.copy()
    front = vehicle.x + vehicle.length / 2
    rear = vehicle.x - vehicle.length / 2
    for a in range(len(positions)):
        x, y = positions[a]
        lateral = (1.0 if goals[a, 1] >= 0 else -1.0) * y
        s = states[a]
        if s == CrossingState.APPROACH and lateral >= -(p.wait_distance + p.arrival_tolerance):
            s = CrossingState.WAIT
        if s == CrossingState.WAIT and intent[a]:
            gap = (x - p.radius - front) / vehicle.v if vehicle.v > 0 else math.inf
            passed = rear > x + p.radius
            blocked = (x - p.radius < front) and (x + p.radius > rear)
            if (gap > gaps[a] or passed) and not blocked:
                s = CrossingState.CROSS
        elif s == CrossingState.CROSS and lateral >= p.road_half_width + p.radius:
            s = CrossingState.FINISH
        out[a] = s
    return out


def random_scene(
    rng: np.random.Generator, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, VehicleSnapshot]:
    positions = np.column_stack((rng.uniform(-6, 6, n), rng.uniform(-5, 5, n)))
    velocities = rng.normal(0.0, 1.0, (n, 2))
    states = rng.integers(0, 4, n)
    goals = np.column_stack((rng.uniform(-6, 6, n), rng.choice([-6.0, 6.0], n)))
    v0s = rng.uniform(0.8, 2.0, n)
    vehicle = VehicleSnapshot(rng.uniform(-15, 5), rng.uniform(0.5, 12.0))
    # keep pedestrians off the vehicle's footprint (the reference has no fallback there)
    inside = (np.abs(positions[:, 0] - vehicle.x) < 2.3) & (np.abs(positions[:, 1]) < 1.0)
    positions[inside, 1] += np.where(positions[inside, 1] >= 0, 1.2, -1.2)
    return positions, velocities, states, goals, v0s, vehicle


# Parameter sets for the equality tests: the default model, the circular potential, no
# field of view and no hurry rule, a narrow field of view with a short ellipse step.
MODEL_VARIANTS = [
    PARAMS,
    SocialForceParams(ellipse_step_time=0.0),
    SocialForceParams(fov_weight_outside=1.0, hurry_when_threatened=False),
    SocialForceParams(fov_deg=120.0, fov_weight_outside=0.2, ellipse_step_time=1.0),
]


@pytest.mark.parametrize("params", MODEL_VARIANTS)
def test_vectorised_forces_equal_reference_loop(params: SocialForceParams) -> None:
    rng = np.random.default_rng(20240615)
    for n in (2, 3, 7, 25):
        for _ in range(8):
            pos, vel, states, goals, v0s, vehicle = random_scene(rng, n)
            got = social_forces(pos, vel, states, goals, v0s, vehicle, params)
            want = reference_forces(pos, vel, states, goals, v0s, vehicle, params)
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_hurry_cases_are_exercised_by_the_reference_comparison() -> None:
    # a crossing pedestrian just ahead of a fast vehicle: the hurry branch must agree too
    pos = np.array([[3.0, -0.5], [-4.0, 2.0]])
    vel = np.array([[0.0, 1.0], [0.2, -1.0]])
    states = np.array([CrossingState.CROSS, CrossingState.CROSS])
    goals = np.array([[3.0, 6.0], [-4.0, -6.0]])
    v0s = np.array([1.2, 1.4])
    vehicle = VehicleSnapshot(-3.0, 9.0)
    got = social_forces(pos, vel, states, goals, v0s, vehicle, PARAMS)
    want = reference_forces(pos, vel, states, goals, v0s, vehicle, PARAMS)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_elliptical_force_is_minus_gradient_of_potential() -> None:
    # Helbing & Molnar 1995: f = -grad_r V0 exp(-b(r)/sigma); check by central differences
    p = SocialForceParams(fov_weight_outside=1.0)
    vel_b = np.array([0.6, -1.1])

    def potential(r: np.ndarray) -> float:
        step = vel_b * p.ellipse_step_time
        nr, nq = np.linalg.norm(r), np.linalg.norm(r - step)
        b = 0.5 * math.sqrt((nr + nq) ** 2 - step @ step)
        return p.ped_strength * math.exp(-b / p.ped_range)

    r0 = np.array([0.7, 0.4])
    h = 1e-6
    numeric = -np.array(
        [
            (potential(r0 + [h, 0]) - potential(r0 - [h, 0])) / (2 * h),
            (potential(r0 + [0, h]) - potential(r0 - [0, h])) / (2 * h),
        ]
    )
    positions = np.array([r0, [0.0, 0.0]])
    velocities = np.array([[0.0, 0.0], vel_b])
    force = pedestrian_repulsion(positions, velocities, np.zeros((2, 2)), p)[0]
    np.testing.assert_allclose(force, numeric, rtol=1e-6)


def test_update_states_equals_reference_loop() -> None:
    rng = np.random.default_rng(99)
    for _ in range(200):
        n = 12
        pos = np.column_stack((rng.uniform(-6, 6, n), rng.uniform(-3.5, 3.5, n)))
        states = rng.integers(0, 4, n)
        goals = np.column_stack((pos[:, 0], rng.choice([-6.0, 6.0], n)))
        gaps = rng.uniform(1.0, 6.0, n)
        intent = rng.random(n) < 0.7
        vehicle = VehicleSnapshot(rng.uniform(-20, 8), rng.choice([0.0, rng.uniform(0.1, 12)]))
        got = update_states(pos, states, goals, gaps, intent, vehicle, PARAMS)
        want = reference_transitions(pos, states, goals, gaps, intent, vehicle, PARAMS)
        np.testing.assert_array_equal(got, want)


# ---------------------------------------------------------------------------
# Prediction
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 3])
def test_predict_positions_shape_and_consistency_with_sfm_step(n: int) -> None:
    rng = np.random.default_rng(5)
    v0s, gaps = sample_pedestrians(rng, n, PARAMS)
    pos = np.column_stack((rng.uniform(-2, 2, n), rng.uniform(-4.5, -2.5, n)))
    state = initial_state(
        pos,
        np.column_stack((pos[:, 0], np.full(n, 6.0))),
        np.ones(n, bool),
        v0s,
        gaps,
        PARAMS,
        velocities=np.column_stack((np.zeros(n), v0s)),
    )
    vehicle = VehicleSnapshot(-12.5, 6.0)
    horizon = 40
    prediction = predict_positions(state, vehicle, PARAMS, DT, horizon)
    assert prediction.shape == (horizon + 1, n, 2)
    np.testing.assert_array_equal(prediction[0], state.positions)
    current = state
    for k in range(horizon):
        current = sfm_step(
            current, VehicleSnapshot(vehicle.x + vehicle.v * (k * DT), vehicle.v), PARAMS, DT
        )
        np.testing.assert_allclose(prediction[k + 1], current.positions, rtol=0, atol=1e-10)
    assert predict_positions(state, vehicle, PARAMS, DT, 0).shape == (1, n, 2)


def degenerate_scene() -> tuple[SfmState, VehicleSnapshot]:
    """Degenerate pairs in and outside the field of view; pedestrians on and in the car."""
    positions = [
        [0.0, -3.0], [0.0, -3.0],  # coincident, both standing
        [2.0, -3.0], [2.0, -3.0],  # coincident, the second walking
        [4.0, -3.0], [4.0, -2.0],  # the first lies on the second's step y = v dt, behind it
        [6.0, -3.0], [6.0, -3.0 - 1e-7],  # 0.1 um apart, the second behind the first
        [10.0, 0.0],  # exactly at the vehicle's centre
        [11.0, 0.5],  # inside the footprint
        [10.0, 0.9],  # on the footprint's edge
    ]
    velocities = [
        [0.0, 0.0], [0.0, 0.0],
        [0.0, 0.0], [0.0, 1.0],
        [0.0, 0.0], [0.0, -1.0],
        [0.0, 0.0], [0.0, 0.0],
        [0.0, 1.0], [0.5, 0.5], [0.0, 0.0],
    ]
    n = len(positions)
    goals = np.column_stack((np.array(positions)[:, 0], np.full(n, 6.0)))
    goals[4, 1] = -6.0  # walks away from the one whose step it lies on: outside the view
    state = initial_state(positions, goals, np.ones(n, bool), np.full(n, 1.3), np.full(n, 2.0),
                          velocities=velocities,
                          crossing_states=[0, 0, 1, 1, 2, 2, 0, 0, 2, 2, 1])
    return state, VehicleSnapshot(10.0, 3.0)


def assert_same_step(compiled: SfmState, vectorised: SfmState) -> None:
    np.testing.assert_allclose(compiled.positions, vectorised.positions, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(compiled.velocities, vectorised.velocities, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(compiled.crossing_states, vectorised.crossing_states)


@pytest.mark.parametrize(
    "params",
    [
        *MODEL_VARIANTS,
        SocialForceParams(ped_strength=0.0, vehicle_strength=0.0),
        SocialForceParams(reacts_to_yield=True),
    ],
)
def test_compiled_step_equals_vectorised_step(params: SocialForceParams) -> None:
    # sfm_step runs the compiled kernel; vectorised_step is the numpy definition. Compared
    # step by step along the numpy trajectory, so that differences cannot accumulate.
    rng = np.random.default_rng(77)
    for n in (1, 2, 3, 7, 25):
        for _ in range(6):
            pos, vel, states, goals, v0s, vehicle = random_scene(rng, n)
            gaps = rng.uniform(1.0, 6.0, n)
            state = initial_state(pos, goals, rng.random(n) < 0.8, v0s, gaps,
                                  velocities=vel, crossing_states=states)
            yield_signal = rng.random(n) < 0.5
            for _ in range(5):
                compiled = sfm_step(state, vehicle, params, DT, yield_signal=yield_signal)
                state = vectorised_step(state, vehicle, params, DT, yield_signal=yield_signal)
                assert_same_step(compiled, state)
    state, vehicle = degenerate_scene()
    for _ in range(5):
        compiled = sfm_step(state, vehicle, params, DT)
        state = vectorised_step(state, vehicle, params, DT)
        assert np.all(np.isfinite(compiled.velocities))
        assert_same_step(compiled, state)


def test_compiled_prediction_follows_the_vectorised_steps() -> None:
    rng = np.random.default_rng(8)
    pos, vel, states, goals, v0s, vehicle = random_scene(rng, 6)
    state = initial_state(pos, goals, np.ones(6, bool), v0s, np.full(6, 2.0),
                          velocities=vel, crossing_states=states)
    prediction = predict_positions(state, vehicle, PARAMS, DT, 20)
    for k in range(20):
        moved = VehicleSnapshot(vehicle.x + vehicle.v * (k * DT), vehicle.v)
        state = vectorised_step(state, moved, PARAMS, DT)
        np.testing.assert_allclose(prediction[k + 1], state.positions, rtol=0, atol=1e-10)


def test_compiled_step_takes_any_array_layout_and_integer_type() -> None:
    state = one_pedestrian()
    strided = dataclasses.replace(
        state,
        positions=np.repeat(state.positions, 2, axis=1)[:, ::2],
        crossing_states=state.crossing_states.astype(np.int32),
    )
    strided.positions.flags.writeable = False
    assert not strided.positions.flags.c_contiguous
    assert_same_step(sfm_step(strided, FAR, PARAMS, DT), sfm_step(state, FAR, PARAMS, DT))


def test_predict_positions_rejects_bad_arguments() -> None:
    state = one_pedestrian()
    with pytest.raises(ValueError, match="horizon"):
        predict_positions(state, FAR, PARAMS, DT, -1)
    with pytest.raises(ValueError, match="dt"):
        predict_positions(state, FAR, PARAMS, -0.1, 3)


def test_empty_population() -> None:
    empty = initial_state(np.zeros((0, 2)), np.zeros((0, 2)), [], [], [])
    assert sfm_step(empty, FAR, PARAMS, DT).n == 0
    assert predict_positions(empty, FAR, PARAMS, DT, 4).shape == (5, 0, 2)
