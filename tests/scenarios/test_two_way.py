"""The two-way scene: two vehicles in opposite lanes, pedestrians crossing both."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from negotiation.apps.cli import main
from negotiation.env import SharedSpaceEnv
from negotiation.observers import StepRecord
from negotiation.rollout import build_agents, play_episode
from negotiation.scenarios import Scenario, get_scenario
from negotiation.scenarios.setup import get_setup
from negotiation.world import WorldState
from negotiation.zones import Zone


def test_two_vehicles_drive_towards_each_other_in_opposite_lanes() -> None:
    scenario = get_scenario("two-way")
    assert scenario.n_vehicles == 2 and scenario.n_pedestrians == 2
    assert scenario.zones.road_half_width == 3.0
    state = scenario.sample(np.random.default_rng(0))
    starts = [path.position(s) for path, s in zip(scenario.paths, state.vehicles[:, 0],
                                                   strict=True)]
    assert starts[0] == pytest.approx((-12.5, -1.5)) and starts[1] == pytest.approx((12.5, 1.5))
    assert [path.direction for path in scenario.paths] == [(1.0, 0.0), (-1.0, 0.0)]
    # one pedestrian on each side, each walking across both lanes
    assert state.positions[0, 1] < -3.0 < 3.0 < state.positions[1, 1]
    assert np.sign(state.goals[:, 1]).tolist() == [1.0, -1.0]
    assert Zone.ROAD not in scenario.zones.zones_at(state.positions).tolist()  # off the road


def test_agents_are_two_vehicles_and_two_pedestrians() -> None:
    env = SharedSpaceEnv("two-way")
    assert env.possible_agents == ["vehicle_0", "vehicle_1", "pedestrian_0", "pedestrian_1"]


def test_pettingzoo_parallel_api() -> None:
    parallel_api_test(SharedSpaceEnv("two-way"), num_cycles=200)


def test_pettingzoo_parallel_seed() -> None:
    parallel_seed_test(lambda: SharedSpaceEnv("two-way"), num_cycles=200)


def test_each_vehicle_sees_the_pedestrians_in_its_own_frame() -> None:
    env = SharedSpaceEnv("two-way")
    observations, _ = env.reset(seed=0)
    world = env.world.positions
    for name, path in zip(env.vehicle_agents, env.scenario.paths, strict=True):
        seen = observations[name]["pedestrians"]
        np.testing.assert_allclose(seen[:, 0:2], path.local_coordinates(world), atol=1e-12)
    # vehicle_1 drives -x: the walker from below (world y < 0) is on its left (d > 0)
    assert observations["vehicle_1"]["pedestrians"][0, 1] > 0.0
    assert observations["pedestrian_0"]["vehicles"].shape == (2, 5)


def test_explicit_mpc_drives_both_vehicles_past_without_collision() -> None:
    setup = get_setup("two-way")
    assert setup.pedestrian_model == "social-force"
    env = SharedSpaceEnv(setup.scenario)
    agents = build_agents(env, "explicit-mpc", setup=setup)
    for seed in range(3):
        played = play_episode(env, agents, seed)
        assert not played.metrics.collided and played.metrics.passed
        assert set(played.vehicles) == {"vehicle_0", "vehicle_1"}
        for each in played.vehicles.values():
            assert not each.collided and each.passed


def test_cli_run_prints_both_vehicles(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--scenario", "two-way", "--seed", "2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert set(summary["vehicles"]) == {"vehicle_0", "vehicle_1"}
    assert not summary["collided"]
    assert main(["run", "--scenario", "two-way", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    assert "vehicle explicit-mpc," in out and re.search(r"per vehicle +vehicle_0 +vehicle_1", out)


def test_cli_run_takes_one_controller_per_vehicle(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--scenario", "two-way", "--seed", "0",
                 "--vehicle", "rule-based,explicit-mpc"]) == 0
    assert "vehicle rule-based,explicit-mpc," in capsys.readouterr().out
    assert main(["run", "--scenario", "two-way", "--vehicle", "cruise,cruise,cruise"]) == 2
    assert ("--vehicle takes one controller or one per vehicle (2), got 'cruise,cruise,cruise'"
            in capsys.readouterr().err)


def test_the_recording_holds_both_vehicles_level_messages(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "two-way.rrd"
    assert main(["run", "--scenario", "two-way", "--seed", "0", "--rrd", str(path)]) == 0
    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent))
    assert rerun
    contents = subprocess.run([rerun, "rrd", "print", "-vvv", str(path)], capture_output=True,
                              text=True, check=True).stdout
    for vehicle in ("vehicle_0", "vehicle_1"):
        for level_text in ("eHMI", "speed plan", "acceleration", "(I go)"):
            assert re.search(rf"{vehicle}: [^→]*{re.escape(level_text)}", contents), (
                vehicle, level_text)
        assert f"{vehicle} speed [m/s]" in contents
    assert re.search(r"pedestrian_0: intention \d\.\d\d → vehicle_0, vehicle_1 delivered",
                     contents)


class BeliefLog:
    """A recorder that keeps the beliefs it is given."""

    def __init__(self) -> None:
        self.beliefs: list[tuple[tuple[str, ...], np.ndarray, Sequence[str] | None]] = []

    def on_reset(self, scenario: Scenario, world: WorldState) -> None:
        """Nothing to do."""

    def on_step(self, record: StepRecord) -> None:
        """Nothing to do."""

    def log_belief(self, time: float, hypotheses: tuple[str, ...], probabilities: np.ndarray,
                   rows: Sequence[str] | None = None) -> None:
        self.beliefs.append((hypotheses, probabilities, rows))


def test_both_vehicles_beliefs_are_recorded_row_by_row() -> None:
    setup = get_setup("two-way")
    log = BeliefLog()
    env = SharedSpaceEnv(setup.scenario, recorder=log)
    play_episode(env, build_agents(env, "explicit-mpc", setup=setup), 0)
    hypotheses, probabilities, rows = log.beliefs[0]
    assert hypotheses == ("interactive", "non-reactive", "waiting")
    assert probabilities.shape == (4, 3)
    assert rows == ["vehicle_0: pedestrian_0", "vehicle_0: pedestrian_1",
                    "vehicle_1: pedestrian_0", "vehicle_1: pedestrian_1"]
