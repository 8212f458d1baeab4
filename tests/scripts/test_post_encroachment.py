"""``scripts/post_encroachment.py``: the PET figures the README quotes for going first."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import ModuleType

import pytest

from negotiation.env import SharedSpaceEnv
from negotiation.rollout import build_agents
from negotiation.scenarios.setup import get_setup
from negotiation.seeding import episode_seed

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "post_encroachment.py"


def script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("post_encroachment", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_walker_passed_first_and_one_yielded_to() -> None:
    pet = script()
    setup = get_setup("paper-mixed")
    env = SharedSpaceEnv(setup.scenario)
    agents = build_agents(env, "explicit-mpc", setup=setup)
    # seed 1 run 49: the vehicle goes first, the walker reaches its path 0.57 s later
    order, first = pet.episode_pet(env, agents, episode_seed(1, 49))
    assert order == "vehicle first" and first == pytest.approx(0.57, abs=0.02)
    # seed 1 run 0: the vehicle yields and reaches the walker's line 0.8 s after he left
    order, second = pet.episode_pet(env, agents, episode_seed(1, 0))
    assert order == "pedestrian first" and 0.5 <= second <= 1.0
    assert math.isfinite(first) and math.isfinite(second)


def test_a_scenario_with_several_pedestrians_is_refused(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit):
        script().main(["--scenario", "crowd", "--runs", "1"])
    assert "--scenario must have one vehicle and one pedestrian, got 'crowd'" in (
        capsys.readouterr().err
    )


def test_no_runs_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        script().main(["--runs", "0"])
    assert "--runs must be >= 1, got 0" in capsys.readouterr().err
