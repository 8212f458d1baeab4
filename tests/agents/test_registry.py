"""A plug-in defined outside the package, through each of the three selection routes."""

import json
import textwrap
from pathlib import Path

import pytest

from negotiation.agents import registry
from negotiation.apps.cli import main

PLUGIN = textwrap.dedent(
    """
    import numpy as np

    CALLS = []


    class Bold:
        def __init__(self, seat):
            self.horizon = seat.scenario.plan_horizon

        def reset(self, seed=None):
            pass

        def act(self, observation):
            CALLS.append(observation["time"][0])
            return {"velocity": np.array([0.0, 2.0]), "intention": np.array([1.0])}
    """
)


@pytest.fixture
def plugin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> object:
    """A module ``outside_policies`` on sys.path, with an entry point ``bold``."""
    (tmp_path / "outside_policies.py").write_text(PLUGIN)
    dist = tmp_path / "outside_policies-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: outside-policies\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[negotiation.pedestrians]\nbold-entry = outside_policies:Bold\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    import outside_policies

    outside_policies.CALLS.clear()
    return outside_policies


def run_with(pedestrian: str, capsys: pytest.CaptureFixture[str]) -> dict:
    assert main(["run", "--scenario", "crossing-deterministic", "--pedestrian", pedestrian,
                 "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_module_attribute_route(plugin: object, capsys: pytest.CaptureFixture[str]) -> None:
    run_with("outside_policies:Bold", capsys)
    assert plugin.CALLS  # type: ignore[attr-defined]


def test_entry_point_route(plugin: object, capsys: pytest.CaptureFixture[str]) -> None:
    run_with("bold-entry", capsys)
    assert plugin.CALLS  # type: ignore[attr-defined]


def test_registry_route(plugin: object, monkeypatch: pytest.MonkeyPatch,
                        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(registry.PEDESTRIANS, "bold", plugin.Bold)  # type: ignore[attr-defined]
    run_with("bold", capsys)
    assert plugin.CALLS  # type: ignore[attr-defined]


def test_shipped_example_plugin(capsys: pytest.CaptureFixture[str]) -> None:
    metrics = run_with("negotiation.scenarios.example_plugin:BoldPedestrian", capsys)
    # the cruise vehicle ignores the bold walker; the env's safety shield brakes for it
    assert metrics["shield_overrides"] > 0 and not metrics["collided"]


def test_unknown_name_lists_what_is_known() -> None:
    with pytest.raises(
        ValueError, match="unknown agent 'nobody'; known: adversary, constant-speed, creeper, "
    ):
        registry.pedestrian_factory("nobody")


def test_module_that_does_not_import(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "broken_policies.py").write_text("import no_such_dependency\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ValueError, match="cannot import module 'broken_policies'"):
        registry.pedestrian_factory("broken_policies:Bold")
