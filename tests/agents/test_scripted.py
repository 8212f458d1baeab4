from pathlib import Path

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.scripted import (
    PedestrianScript,
    ScriptedPedestrian,
    load_script,
    save_script,
)
from negotiation.agents.simple import CruiseVehicle
from negotiation.env import SharedSpaceEnv
from negotiation.levels import PedestrianDecision
from negotiation.rollout import run_episode

TIMELINE = """
[[timeline]]
t = 0.0
velocity = [0.0, 0.0]
intention = 0.2
decision = "WAIT"

[[timeline]]
t = 0.5
velocity = [0.0, 1.5]
intention = 0.9
decision = "CROSS"
"""


def test_timeline_entries_apply_from_their_time_on(tmp_path: Path) -> None:
    path = tmp_path / "walk.toml"
    path.write_text(TIMELINE)
    script = load_script(path)
    assert script.entry_at(0.0) == 0
    assert script.entry_at(0.4) == 0
    assert script.entry_at(0.5) == 1
    assert script.entry_at(3.0) == 1
    env = SharedSpaceEnv("crossing-deterministic")
    pedestrian = ScriptedPedestrian(env.scenario, script)
    observations, _ = env.reset(seed=0)
    first = pedestrian.act(observations["pedestrian_0"])
    assert first["velocity"].tolist() == [0.0, 0.0]
    assert first["decision"] == PedestrianDecision.WAIT
    for _ in range(5):
        observations, *_ = env.step(
            {"vehicle": {"acceleration": [-6.0]}, "pedestrian_0": first}
        )
    later = pedestrian.act(observations["pedestrian_0"])
    assert later["velocity"].tolist() == [0.0, 1.5]
    assert later["intention"][0] == pytest.approx(0.9)


def test_waypoints_become_legs(tmp_path: Path) -> None:
    path = tmp_path / "legs.toml"
    path.write_text(
        "[[waypoints]]\nt = 0.0\nposition = [0.0, -3.0]\nintention = 0.7\n"
        "[[waypoints]]\nt = 2.0\nposition = [1.0, 0.0]\nintention = 0.7\n"
    )
    script = load_script(path)
    assert script.velocities.tolist() == [[0.5, 1.5], [0.0, 0.0]]


def test_saved_script_loads_back_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    script = PedestrianScript(
        times=np.arange(5) * 0.1,
        velocities=rng.normal(size=(5, 2)),
        intentions=rng.random(5),
        decisions=np.array([0, 1, 2, 1, 0]),
    )
    path = tmp_path / "saved.toml"
    save_script(path, script, comment="test run\nseed 0")
    loaded = load_script(path)
    for field in ("times", "velocities", "intentions", "decisions"):
        assert np.array_equal(getattr(loaded, field), getattr(script, field))


def test_replaying_a_script_reproduces_the_episode(tmp_path: Path) -> None:
    path = tmp_path / "walk.toml"
    path.write_text(TIMELINE)

    def episode() -> dict:
        env = SharedSpaceEnv("crossing")
        agents = {VEHICLE: CruiseVehicle(env.scenario),
                  "pedestrian_0": ScriptedPedestrian(env.scenario, load_script(path))}
        return run_episode(env, agents, seed=3).as_dict()

    first, second = episode(), episode()
    first.pop("compute_time"), second.pop("compute_time")
    assert first == second


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "give exactly one of 'timeline' or 'waypoints'"),
        ("[[timeline]]\nt = 0.0\nvelocity = [1.0]\n", "velocity must be a list of two numbers"),
        ("[[timeline]]\nt = 0.0\nvelocity = [0.0, 1.0]\nintention = 2.0\n",
         r"intentions must lie in \[0, 1\]"),
        ("[[timeline]]\nt = 0.0\nvelocity = [0.0, 1.0]\ndecision = 'RUN'\n",
         "decision must be one of"),
        ("[[timeline]]\nt = 1.0\nvelocity = [0, 1]\n[[timeline]]\nt = 0.5\nvelocity = [0, 1]\n",
         "times must be finite and increasing"),
        ("not = [toml", "is not valid TOML"),
    ],
)
def test_bad_scripts_are_rejected(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        load_script(path)


def test_missing_script_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="pedestrian script not found: .*nowhere.toml"):
        load_script(tmp_path / "nowhere.toml")
