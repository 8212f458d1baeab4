"""Adding a signal is one row: a table of this module's own adds two, no other module changes."""

import dataclasses
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.test import parallel_api_test

from negotiation.env import SharedSpaceEnv
from negotiation.levels import SIGNALS, Level, PedestrianDecision, Role, Signal, VehicleDecision
from negotiation.levels.table import flag_space, number_space
from negotiation.observers import StepRecord
from negotiation.recording import Recorder
from negotiation.scenarios import Scenario, get_scenario
from negotiation.zones import Zone
from tests.conftest import cruise, walk
from tests.test_recording import rrd_print


def horn_space(scenario: Scenario) -> spaces.Box:
    return number_space(0.0, 1.0)  # loudness [-]


def horn_text(value: Any, scenario: Scenario) -> str:
    return f"horn {float(value[0]):.1f}" if value[0] else ""


def gaze_text(value: Any, scenario: Scenario) -> str:
    return "looking at the vehicle" if value else "looking away"


HORN = Signal("horn", Role.VEHICLE, Level.STRATEGIC, horn_space, reads=horn_text)
GAZE = Signal("gaze", Role.PEDESTRIAN, Level.STRATEGIC, flag_space, reads=gaze_text)
TABLE = SIGNALS.with_rows(HORN, GAZE)


def pedestrian_at(distance: float) -> Scenario:
    base = get_scenario("crossing-deterministic")
    return dataclasses.replace(
        base, initial=dataclasses.replace(base.initial, pedestrian_distance_mean=distance))


def exchange(distance: float, **sent: Any) -> tuple[dict, dict]:
    env = SharedSpaceEnv(pedestrian_at(distance), signals=TABLE)
    env.reset(seed=0)
    horn = {"horn": sent["horn"]} if "horn" in sent else {}
    gaze = {"gaze": sent["gaze"]} if "gaze" in sent else {}
    observations, *_ = env.step({"vehicle": cruise(**horn), "pedestrian_0": walk(**gaze)})
    return observations["vehicle"], observations["pedestrian_0"]


def dict_space(space: spaces.Space[Any]) -> spaces.Dict:
    assert isinstance(space, spaces.Dict)
    return space


def test_the_new_signals_are_in_the_action_and_observation_spaces() -> None:
    env = SharedSpaceEnv(signals=TABLE, n_pedestrians=3)
    vehicle_action = dict_space(env.action_space("vehicle"))
    pedestrian_action = dict_space(env.action_space("pedestrian_0"))
    assert vehicle_action["horn"] == spaces.Box(0.0, 1.0, (1,), np.float64)
    assert pedestrian_action["gaze"] == spaces.Discrete(2)
    assert dict_space(env.observation_space("vehicle"))["gaze"] == spaces.MultiDiscrete([2] * 3)
    assert dict_space(env.observation_space("pedestrian_2"))["horn"] == spaces.Box(
        0.0, 1.0, (1,), np.float64)
    assert "horn" not in pedestrian_action.spaces
    assert "gaze" not in dict_space(SharedSpaceEnv().observation_space("vehicle")).spaces


def test_the_env_with_new_signals_passes_the_pettingzoo_api_test() -> None:
    parallel_api_test(SharedSpaceEnv(signals=TABLE, n_pedestrians=3), num_cycles=100)


def test_new_signals_are_dropped_while_their_level_is_closed() -> None:
    vehicle_obs, pedestrian_obs = exchange(6.0, horn=np.array([0.7]), gaze=1)
    assert pedestrian_obs["zone"] == Zone.SAFE
    assert pedestrian_obs["horn"].tolist() == [0.0]
    assert vehicle_obs["gaze"].tolist() == [0]


def test_new_signals_are_delivered_while_their_level_is_open() -> None:
    vehicle_obs, pedestrian_obs = exchange(2.5, horn=np.array([0.7]), gaze=1)
    assert pedestrian_obs["zone"] == Zone.NEAR
    assert pedestrian_obs["horn"].tolist() == [0.7]
    assert vehicle_obs["gaze"].tolist() == [1]


def test_a_new_signal_left_out_is_silent() -> None:
    vehicle_obs, pedestrian_obs = exchange(2.5)
    assert pedestrian_obs["horn"].tolist() == [0.0]
    assert vehicle_obs["gaze"].tolist() == [0]


def test_a_new_signal_is_silent_after_reset() -> None:
    observations, _ = SharedSpaceEnv(signals=TABLE).reset(seed=0)
    assert observations["pedestrian_0"]["horn"].tolist() == [0.0]
    assert observations["vehicle"]["gaze"].tolist() == [0]


@pytest.mark.parametrize("vehicle, pedestrian, message", [
    ({"horn": np.array([1.5])}, {}, "vehicle.horn must lie in [0.0, 1.0], got 1.5"),
    ({"horn": "loud"}, {}, "vehicle.horn must be a number in [0.0, 1.0], got 'loud'"),
    ({}, {"gaze": 2}, "pedestrian_0.gaze must be an integer in [0, 1], got 2"),
])
def test_new_signals_outside_their_space_are_rejected(vehicle: dict, pedestrian: dict,
                                                      message: str) -> None:
    env = SharedSpaceEnv(signals=TABLE)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=re.escape(message)):
        env.step({"vehicle": cruise(**vehicle), "pedestrian_0": walk(**pedestrian)})


def test_the_built_in_table_does_not_know_the_new_signals() -> None:
    env = SharedSpaceEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=re.escape(
            "action of pedestrian_0 has unknown fields ['gaze']")):
        env.step({"vehicle": cruise(), "pedestrian_0": walk(gaze=1)})


def test_an_env_with_new_signals_pickles() -> None:
    env = SharedSpaceEnv(signals=TABLE)
    env.reset(seed=0)
    copy = pickle.loads(pickle.dumps(env))
    assert copy.signals == TABLE


def test_new_signals_are_written_to_the_recording(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    recorder = Recorder.to_file(path)
    env = SharedSpaceEnv(pedestrian_at(4.0), signals=TABLE, recorder=recorder)
    env.reset(seed=0)
    zones = set()
    for _ in range(20):
        zones.add(int(env.world.zones[0]))
        env.step({"vehicle": cruise(decision=VehicleDecision.YIELD, horn=np.array([0.5])),
                  "pedestrian_0": walk(vy=1.0, decision=PedestrianDecision.CROSS, gaze=1)})
    recorder.close()
    assert zones >= {Zone.SAFE, Zone.NEAR}
    contents = rrd_print(path, "-vvv")
    for status in ("DROPPED (safe zone)", "delivered"):
        assert f"vehicle: YIELD (I yield), horn 0.5 → pedestrian_0 {status}" in contents
        assert (f"pedestrian_0: CROSS (I cross), looking at the vehicle → vehicle {status}"
                in contents)


class Tally:
    """A step observer that counts what it is told."""

    def __init__(self) -> None:
        self.resets = 0
        self.records: list[StepRecord] = []

    def on_reset(self, scenario: Scenario, world: Any) -> None:
        self.resets += 1

    def on_step(self, record: StepRecord) -> None:
        self.records.append(record)


def test_step_observers_see_every_reset_and_step_with_the_added_signals() -> None:
    tally = Tally()
    env = SharedSpaceEnv(pedestrian_at(2.5), signals=TABLE, observers=[tally])
    env.reset(seed=0)
    env.step({"vehicle": cruise(horn=np.array([0.3])), "pedestrian_0": walk(gaze=1)})
    env.step({"vehicle": cruise(), "pedestrian_0": walk()})
    assert tally.resets == 1
    assert [r.vehicle.value("horn").tolist() for r in tally.records] == [[0.3], [0.0]]
    assert [r.pedestrians.value("gaze", 0) for r in tally.records] == [1, 0]
    assert tally.records[0].delivery.to_vehicle["gaze"].tolist() == [1]
    assert tally.records[0].signals is TABLE
