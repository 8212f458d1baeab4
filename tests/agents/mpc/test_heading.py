"""A pedestrian crossing from +y to -y: the mirror of the paper's scene, same accelerations."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.mpc.controller import MpcVehicle
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.problem import MpcProblem
from negotiation.agents.mpc.solution import PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.agents.protocol import Seat
from negotiation.agents.registry import pedestrian_factory
from negotiation.dynamics import PedestrianParams, VehicleParams
from negotiation.env import SharedSpaceEnv
from negotiation.rollout import run_episode
from negotiation.scenarios import Scenario, get_scenario

SPEC = ProblemSpec(MpcParams(), VehicleParams(), PedestrianParams(), dt=0.1)


@pytest.mark.parametrize("state", [(-12.5, 6.0, 0.0, 3.5, 1.4), (-8.0, 6.0, 0.0, 1.0, 1.4),
                                   (-6.0, 3.0, 0.0, 1.5, 0.0)])
def test_the_problem_mirrors_a_pedestrian_coming_from_plus_y(state: tuple) -> None:
    x, v, xp, y, vy = state
    mirrored = MpcProblem(SPEC, "explicit", 1).solve(
        x, v, PedestrianInputs.single(xp, y, -vy, heading=-1.0))
    today = MpcProblem(SPEC, "explicit", 1).solve(x, v, PedestrianInputs.single(xp, -y, vy))
    assert mirrored.success and today.success
    assert mirrored.accelerations.tolist() == today.accelerations.tolist()
    assert mirrored.pedestrian_y is not None and today.pedestrian_y is not None
    np.testing.assert_array_equal(mirrored.pedestrian_y, -today.pedestrian_y)


def commands(scenario: Scenario, kind: str, seed: int) -> tuple[list[float], list[float]]:
    """The vehicle's accelerations and the pedestrian's observed y [m] of one episode."""
    env = SharedSpaceEnv(scenario)
    vehicle = MpcVehicle(scenario, kind)
    taken: list[float] = []
    lateral: list[float] = []

    class Recorder:
        def reset(self, seed: int | None = None) -> None:
            vehicle.reset(seed)

        def act(self, observation: dict) -> dict:
            action = vehicle.act(observation)
            taken.append(float(action["acceleration"][0]))
            lateral.append(float(observation["pedestrians"][0, 1]))
            return action

    walker = pedestrian_factory("constant-speed")(Seat("pedestrian_0", scenario))
    run_episode(env, {VEHICLE: Recorder(), "pedestrian_0": walker}, seed=seed)
    return taken, lateral


@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_the_controller_passes_the_heading_in_the_mirrored_scene(kind: str) -> None:
    # the far-side walker of seed s is today's walker of seed s mirrored (y -> -y)
    base = dataclasses.replace(get_scenario("crossing"), time_limit=6.0)
    far_side = dataclasses.replace(
        base, initial=dataclasses.replace(base.initial, opposite_side_share=1.0))
    for seed in range(2):
        (today, y_today), (mirrored, y_mirrored) = commands(base, kind, seed), commands(
            far_side, kind, seed)
        assert y_mirrored[0] == -y_today[0] > 0.0
        # until the walker reaches the vehicle's path: afterwards ``crossing_heading`` reads a
        # far-side walker past the centre line (y < 0, vy < 0) as crossing towards +y
        approach = next(i for i, y in enumerate(y_today) if y >= 0.0)
        assert approach >= 10
        assert mirrored[:approach] == today[:approach], seed
