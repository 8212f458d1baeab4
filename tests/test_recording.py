import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.simple import ConstantSpeedPedestrian, CruiseVehicle
from negotiation.env import SharedSpaceEnv
from negotiation.recording import Recorder
from negotiation.rollout import run_episode


def rerun_cli() -> str:
    found = shutil.which("rerun", path=str(Path(sys.executable).parent))
    assert found, "the rerun command comes with rerun-sdk and must sit beside python"
    return found


def record(path: Path, n_pedestrians: int = 2) -> None:
    recorder = Recorder.to_file(path)
    env = SharedSpaceEnv("crossing", n_pedestrians=n_pedestrians, recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario)}
    agents |= {name: ConstantSpeedPedestrian(env.scenario) for name in env.pedestrian_agents}
    run_episode(env, agents, seed=4)
    recorder.close()


def rrd_print(path: Path, *flags: str) -> str:
    printed = subprocess.run(
        [rerun_cli(), "rrd", "print", *flags, str(path)], capture_output=True, text=True,
        check=True,
    )
    return printed.stdout


def entity_paths(path: Path) -> set[str]:
    """Entity paths of the data chunks, from ``rerun rrd print``'s summary lines."""
    return set(re.findall(r" - (/\S+) - data columns", rrd_print(path)))


def test_recording_verifies_and_holds_every_level(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    record(path)
    verified = subprocess.run(
        [rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True, check=False
    )
    assert verified.returncode == 0, verified.stderr
    paths = entity_paths(path)
    for level in ("cooperation", "strategic", "tactical", "operational"):
        for sender in ("vehicle", "pedestrian_0", "pedestrian_1"):
            assert f"/levels/{level}/{sender}" in paths, (level, sender, sorted(paths))
    for expected in ("/world/road", "/world/near_zone", "/world/vehicle", "/world/pedestrians",
                     "/series/vehicle/speed", "/series/ttc/pedestrian_0"):
        assert expected in paths


def test_dropped_and_delivered_signals_are_recorded(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    record(path, n_pedestrians=1)  # seed 4: the pedestrian starts in the safe zone
    contents = rrd_print(path, "-vvv")
    assert "GO -> pedestrian_0 dropped: safe zone" in contents
    assert "GO -> pedestrian_0 delivered" in contents


def test_memory_recording_needs_no_file() -> None:
    recorder, memory = Recorder.in_memory()
    env = SharedSpaceEnv("crossing-deterministic", recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario),
              "pedestrian_0": ConstantSpeedPedestrian(env.scenario)}
    run_episode(env, agents, seed=0)
    recorder.stream.flush()
    assert len(memory.drain_as_bytes()) > 1000


@pytest.mark.parametrize("n_pedestrians", [1])
def test_recording_off_is_the_default(n_pedestrians: int) -> None:
    assert SharedSpaceEnv(n_pedestrians=n_pedestrians).recorder is None
