"""The vehicle's belief about each pedestrian is a signal: row ``k`` goes to pedestrian ``k``."""

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.test import parallel_api_test

from negotiation.actions import pedestrian_name
from negotiation.agents.belief import HYPOTHESES
from negotiation.agents.protocol import Seat
from negotiation.agents.registry import vehicle_factory
from negotiation.env import SharedSpaceEnv
from negotiation.levels import SIGNALS, GatingRule, Level
from negotiation.levels.table import BELIEF_HYPOTHESES
from negotiation.recording import Recorder
from negotiation.recording_tables import MESSAGES, Owners
from negotiation.scenarios import Scenario, get_scenario
from negotiation.wrappers import FlatBoxEnv, FlatViewParams
from negotiation.zones import Zone
from tests.conftest import cruise, walk
from tests.test_added_signal import Tally, dict_space
from tests.test_recording import rrd_print
from tests.test_vehicles import two_lanes

BELIEFS = np.array([[0.7, 0.2, 0.1], [0.1, 0.3, 0.6], [0.2, 0.2, 0.6]])  # rows: pedestrians

COOPERATION_NEAR_THE_ROAD = GatingRule({**GatingRule().open_in,
                                        Level.COOPERATION: frozenset({Zone.NEAR, Zone.ROAD})})
"""A gating rule that drops the cooperation level in the safe zone (the paper's keeps it)."""


def scene(n_pedestrians: int) -> Scenario:
    """The crossing with ``n_pedestrians``, the cooperation level dropped in the safe zone."""
    base = get_scenario("crossing-deterministic")
    return dataclasses.replace(base, n_pedestrians=n_pedestrians,
                               gating=COOPERATION_NEAR_THE_ROAD)


def place(env: SharedSpaceEnv, distances: tuple[float, ...]) -> None:
    """Put pedestrian ``k`` ``distances[k]`` [m] beside the road, x spread apart."""
    positions = np.array([(2.0 * k, -distance) for k, distance in enumerate(distances)])
    env._world = env.world._replace(  # a test-only rearrangement of the world
        positions=positions, zones=env.scenario.zones.zones_of(positions[:, 1]))


def received(distances: tuple[float, ...], **sent: Any) -> tuple[dict[str, Any], list[int]]:
    env = SharedSpaceEnv(scene(len(distances)))
    env.reset(seed=0)
    place(env, distances)
    actions = {"vehicle": cruise(**sent)} | {
        pedestrian_name(k): walk() for k in range(len(distances))}
    observations, *_ = env.step(actions)
    return observations, env.world.zones.tolist()


def test_the_belief_is_a_cooperation_signal_of_the_vehicle_in_the_built_in_table() -> None:
    row = next(row for row in SIGNALS.rows if row.name == "belief")
    assert (row.level, row.per_pedestrian, row.silent) == (Level.COOPERATION, True, 0.0)
    assert HYPOTHESES == BELIEF_HYPOTHESES == ("interactive", "non-reactive", "waiting")


def test_the_belief_is_in_the_action_and_observation_spaces() -> None:
    env = SharedSpaceEnv(n_pedestrians=3)
    assert dict_space(env.action_space("vehicle"))["belief"] == spaces.Box(
        0.0, 1.0, (3, 3), np.float64)
    assert dict_space(env.observation_space("pedestrian_2"))["belief"] == spaces.Box(
        0.0, 1.0, (3,), np.float64)
    assert "belief" not in dict_space(env.observation_space("vehicle")).spaces
    assert "belief" not in dict_space(env.action_space("pedestrian_0")).spaces


def test_with_two_vehicles_a_pedestrian_observes_each_vehicles_belief_about_it() -> None:
    env = SharedSpaceEnv(two_lanes(n_pedestrians=3))
    assert dict_space(env.action_space("vehicle_1"))["belief"].shape == (3, 3)
    assert dict_space(env.observation_space("pedestrian_0"))["belief"] == spaces.Box(
        0.0, 1.0, (2, 3), np.float64)
    env.reset(seed=0)
    actions = {"vehicle_0": cruise(belief=BELIEFS), "vehicle_1": cruise(belief=BELIEFS[::-1])}
    observations, *_ = env.step(actions | {pedestrian_name(k): walk() for k in range(3)})
    for k in range(3):
        assert observations[pedestrian_name(k)]["belief"].tolist() == [
            BELIEFS[k].tolist(), BELIEFS[2 - k].tolist()]


def test_each_pedestrian_receives_the_row_about_itself() -> None:
    observations, zones = received((2.5, 2.6, 0.5), belief=BELIEFS)
    assert zones == [Zone.NEAR, Zone.NEAR, Zone.ROAD]
    for k in range(3):
        assert observations[pedestrian_name(k)]["belief"].tolist() == BELIEFS[k].tolist()


def test_what_a_pedestrian_received_does_not_change_with_the_senders_array() -> None:
    sent = BELIEFS[:2].copy()
    observations, _ = received((2.5, 0.5), belief=sent)
    sent[:] = 0.5
    assert observations["pedestrian_1"]["belief"].tolist() == BELIEFS[1].tolist()


def test_the_belief_is_dropped_where_the_zones_close_its_level() -> None:
    observations, zones = received((6.0, 2.5, 8.0), belief=BELIEFS)
    assert zones == [Zone.SAFE, Zone.NEAR, Zone.SAFE]
    assert [observations[pedestrian_name(k)]["belief"].tolist() for k in range(3)] == [
        [0.0] * 3, BELIEFS[1].tolist(), [0.0] * 3]
    assert [observations[pedestrian_name(k)]["channel_open"][Level.COOPERATION]
            for k in range(3)] == [0, 1, 0]


def test_a_vehicle_that_sends_no_belief_is_silent() -> None:
    observations, _ = received((2.5, 0.5))
    assert [observations[pedestrian_name(k)]["belief"].tolist() for k in range(2)] == [
        [0.0] * 3] * 2
    reset, _ = SharedSpaceEnv(n_pedestrians=2).reset(seed=0)
    assert reset["pedestrian_1"]["belief"].tolist() == [0.0] * 3


@pytest.mark.parametrize("name, sends", [
    ("explicit-mpc", True), ("implicit-mpc", True), ("rule-based", False)])
def test_a_controller_sends_the_belief_it_holds(name: str, sends: bool) -> None:
    scenario = dataclasses.replace(get_scenario("crossing"), n_pedestrians=2)
    vehicle = vehicle_factory(name)(Seat("vehicle", scenario))
    vehicle.reset(seed=0)
    env = SharedSpaceEnv(scenario)
    observations, _ = env.reset(seed=0)
    action = vehicle.act(observations["vehicle"])
    if not sends:
        assert "belief" not in action
        return
    _, held = vehicle.belief
    assert action["belief"].tolist() == held.tolist()
    assert action["belief"].shape == (2, 3)
    assert action["belief"].sum(axis=1) == pytest.approx([1.0, 1.0])
    after, *_ = env.step({"vehicle": action, "pedestrian_0": walk(), "pedestrian_1": walk()})
    for k in range(2):
        assert after[pedestrian_name(k)]["belief"].tolist() == held[k].tolist()


def test_the_belief_is_written_to_the_cooperation_level_of_the_recording(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    recorder = Recorder.to_file(path)
    tally = Tally()
    distances = (2.5, 8.0)
    env = SharedSpaceEnv(scene(len(distances)), recorder=recorder, observers=[tally])
    env.reset(seed=0)
    place(env, distances)
    env.step({"vehicle": cruise(belief=BELIEFS[:2]), "pedestrian_0": walk(),
              "pedestrian_1": walk()})
    env.step({"vehicle": cruise(), "pedestrian_0": walk(), "pedestrian_1": walk()})
    recorder.close()
    cooperation = next(message for message in MESSAGES if message.level is Level.COOPERATION
                       and message.senders is Owners.VEHICLES)
    assert [cooperation.content(record, 0) for record in tally.records] == [
        "eHMI OFF, belief pedestrian_0: interactive, belief pedestrian_1: waiting",
        "eHMI OFF",  # not sent: the line tells only the eHMI
    ]
    contents = rrd_print(path, "-vvv")  # it cuts long lines short
    assert "vehicle: eHMI OFF, belief pedestrian_0: interactive" in contents
    assert "vehicle: eHMI OFF → pedestrian_0 delivered; pedestrian_1 DROPPED (safe zone)" in (
        contents)


def test_the_env_with_beliefs_dropped_in_the_safe_zone_passes_the_pettingzoo_api_test() -> None:
    parallel_api_test(SharedSpaceEnv(scene(3)), num_cycles=100)


def test_the_flat_views_hold_the_belief() -> None:
    env = FlatBoxEnv(SharedSpaceEnv(n_pedestrians=2), FlatViewParams(signals=True))
    observations, _ = env.reset(seed=0)
    where = env.observation_slices("pedestrian_1")["belief"]
    assert where.stop - where.start == 3
    assert observations["pedestrian_1"][where].tolist() == [0.0] * 3
    vector = np.zeros(env.action_space("vehicle").shape)
    assert env.decode("vehicle", vector)["belief"].shape == (2, 3)
