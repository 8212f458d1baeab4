"""The contingency branch's stop short of a body in the path band (``MpcParams.band_stop``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from negotiation.agents.mpc.config import MpcConfig
from negotiation.agents.mpc.controller import MpcVehicle
from negotiation.agents.mpc.formulation import Formulation
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.problem import MpcProblem
from negotiation.agents.mpc.solution import MpcSolution, PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.agents.safety import SafetyParams
from negotiation.env import SharedSpaceEnv
from negotiation.rollout import build_agents, play_episode
from negotiation.scenarios import get_scenario
from negotiation.scenarios.setup import get_setup
from negotiation.seeding import episode_seed

SCENARIO = get_scenario("paper-mixed")
ON = get_setup("paper-mixed").config_as("explicit-mpc", MpcConfig).params
OFF = dataclasses.replace(ON, band_stop=False)
N = ON.horizon_steps
VEHICLE, BODY = SCENARIO.vehicle, SCENARIO.pedestrian
BAND = VEHICLE.half_width + BODY.radius + ON.band_lateral_margin  # [m] 1.47
REACH = VEHICLE.half_length + BODY.radius + ON.band_stop_margin  # [m] front to body, at rest


def crossing_ahead() -> tuple[float, float, PedestrianInputs]:
    """paper-mixed, base seed 1000, run 0 at 2.3 s: a constant-speed walker in the band.

    The vehicle creeps 2.95 m behind his line while he walks across it at 1.5 m/s; the
    belief holds him non-reactive (0.96).
    """
    inputs = PedestrianInputs.single(-0.46, 0.76, 1.5, d_min_contingency=2.5,
                                     contingency_weight=0.96)
    return -3.41, 1.49, inputs


def stop_short_violation(sol: MpcSolution, x_ped: float, y0: float, vy: float) -> float:
    """Largest amount [m] by which the branch cannot stop short of the walker in the band."""
    assert sol.contingency_states is not None
    worst = -np.inf
    for i in range(N):  # the walker at the start of step i, the branch at its end
        y = y0 + vy * i * SCENARIO.dt
        x, v = sol.contingency_states[i + 1]
        if abs(y) > BAND or x + VEHICLE.half_length >= x_ped + BODY.radius:
            continue
        reach = x + REACH + v * v / (2.0 * -VEHICLE.min_acceleration)
        worst = max(worst, reach - x_ped)
    return float(worst)


@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_the_branch_stays_able_to_stop_short_of_a_walker_crossing_ahead(kind: str) -> None:
    x0, v0, inputs = crossing_ahead()
    if kind == "implicit":
        t = np.arange(N + 1) * SCENARIO.dt
        inputs = dataclasses.replace(inputs, predicted=np.stack(
            [np.full(N + 1, -0.46), 0.76 + 1.5 * t], axis=-1)[None])
    plans = {}
    for name, params in (("on", ON), ("off", OFF)):
        problem = MpcProblem(ProblemSpec.for_scenario(SCENARIO, params), kind, 1, mixed=True)
        plans[name] = problem.solve(x0, v0, inputs)
        assert plans[name].success and not plans[name].soft, plans[name].status
    # with d_min alone the plan speeds up past the check's stop line (the check then brakes)
    assert stop_short_violation(plans["off"], -0.46, 0.76, 1.5) > 0.1
    assert stop_short_violation(plans["on"], -0.46, 0.76, 1.5) <= 1e-3
    assert plans["on"].accelerations[0] < plans["off"].accelerations[0]


def test_one_row_per_step_and_pedestrian_of_a_mixed_problem_only() -> None:
    def rows(params: MpcParams, mixed: bool) -> int:
        form = Formulation(ProblemSpec.for_scenario(SCENARIO, params), "explicit", 2, mixed)
        assert form.bounds("linf")[2].size == form.decision.n_constraints
        return form.decision.n_constraints
    assert rows(ON, True) == rows(OFF, True) + 2 * N
    assert rows(ON, False) == rows(OFF, False)


def test_a_walker_outside_the_band_or_without_a_branch_adds_no_stop() -> None:
    kerb = PedestrianInputs.single(0.0, -2.0, 0.0, v_ref=0.05, d_min=1.37,
                                   d_min_contingency=1.37, contingency_weight=0.5)
    standing = PedestrianInputs.single(0.0, -1.0, 0.0, v_ref=0.05, d_min=1.37,
                                       d_min_contingency=0.0, contingency_weight=0.1)
    for inputs in (kerb, standing):  # 2 m off the path; in the band, but no branch kept
        plans = []
        for params in (ON, OFF):
            problem = MpcProblem(ProblemSpec.for_scenario(SCENARIO, params), "explicit", 1,
                                 mixed=True)
            plans.append(problem.solve(-4.0, 3.0, inputs))
            assert plans[-1].success and not plans[-1].soft, plans[-1].status
        # the same plan as without the rows, past the line where they would stop it
        np.testing.assert_allclose(plans[0].accelerations, plans[1].accelerations, atol=1e-6)
        assert float(plans[0].vehicle_states[-1, 0]) > 0.0 - REACH


def test_a_shifted_warm_start_keeps_every_multiplier() -> None:
    x0, v0, inputs = crossing_ahead()
    problem = MpcProblem(ProblemSpec.for_scenario(SCENARIO, ON), "explicit", 1, mixed=True)
    for x in (x0, x0 + 0.15):
        sol = problem.solve(x, v0, inputs)
        assert sol.success, sol.status
    warm = problem.multistart.warm
    assert warm is not None and warm.lam_g is not None
    assert warm.lam_g.size == problem.formulation.decision.n_constraints


def test_rows_narrower_than_the_on_path_check_are_refused() -> None:
    narrow = dataclasses.replace(ON, band_stop_margin=0.1)
    with pytest.raises(ValueError, match=r"band_stop_margin .* at least the on-path check's"):
        MpcVehicle(SCENARIO, "explicit", params=narrow, mixed=True)
    wide = SafetyParams(lateral_margin=0.5)
    with pytest.raises(ValueError, match=r"band_lateral_margin"):
        MpcVehicle(SCENARIO, "explicit", params=ON, mixed=True, safety=wide)
    MpcVehicle(SCENARIO, "explicit", params=OFF, mixed=True, safety=wide)  # off: no rows


def test_band_stop_is_a_bool() -> None:
    with pytest.raises(ValueError, match=r"MpcParams.band_stop=1 must be a bool"):
        MpcParams(band_stop=1)


def test_the_explicit_mpc_yields_without_a_full_stop_from_the_on_path_check() -> None:
    # paper-mixed, base seed 1000 (training), run 17: a constant-speed walker crossing ahead.
    # With d_min alone the plan creeps so close that the check rejects it, and the vehicle
    # stops at 6 m/s^2; with the rows it yields at the comfort bound
    setup = get_setup("paper-mixed")
    env = SharedSpaceEnv(setup.scenario)
    seed = episode_seed(1000, 17)
    config = setup.config_as("explicit-mpc", MpcConfig)
    assert config.params.band_stop
    off = dataclasses.replace(config, params=dataclasses.replace(config.params, band_stop=False))
    without = dataclasses.replace(setup, configs={**setup.configs, "explicit-mpc": off})
    kept = play_episode(env, build_agents(env, "explicit-mpc", setup=setup), seed).metrics
    hard = play_episode(env, build_agents(env, "explicit-mpc", setup=without), seed).metrics
    assert not kept.collided and not hard.collided
    assert kept.max_abs_acceleration <= 2.5 + 1e-6
    assert hard.max_abs_acceleration > 5.0
    assert kept.j_overall > hard.j_overall + 3.0
