"""The MPC controller's clear-road acceleration: leaving briskly once the way is clear."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from negotiation.agents.mpc.controller import MpcControllerParams, MpcVehicle
from negotiation.scenarios import get_scenario
from negotiation.zones import Zone

CLEAR = MpcControllerParams(clear_acceleration=True)
SCENARIO = get_scenario("paper-mixed")
BAND = SCENARIO.vehicle.half_width + SCENARIO.pedestrian.radius + CLEAR.clear_margin  # 2.17 m


@pytest.mark.parametrize(("row", "clear"), [
    ([0.0, BAND + 0.05, 0.0, 1.3], True),  # crossed, walking away
    ([0.0, -(BAND + 0.05), 0.0, 0.0], True),  # standing beside the band
    ([0.0, BAND - 0.05, 0.0, 1.3], False),  # still within the margin
    ([0.0, BAND + 0.5, 0.0, -0.2], False),  # walking back towards the path
    ([-7.0, 0.0, 0.0, 0.0], True),  # on the path but behind the rear: passed
])
def test_clear_ahead_needs_every_pedestrian_ahead_off_the_band(
    row: list[float], clear: bool
) -> None:
    vehicle = MpcVehicle(SCENARIO, "explicit", mixed=True, controller=CLEAR)
    assert vehicle.clear_ahead(-4.0, np.array([row])) is clear


def command(controller: MpcControllerParams, planned: float, pedestrian: list[float],
            executed: float, monkeypatch: pytest.MonkeyPatch) -> float:
    """The command of one step after a step that executed ``executed`` [m/s^2]."""
    vehicle = MpcVehicle(SCENARIO, "explicit", mixed=True, controller=controller)
    states = np.column_stack([-4.0 + 0.1 * np.arange(31), np.full(31, 1.0)])
    plan = SimpleNamespace(accelerations=np.full(30, planned), vehicle_states=states)
    monkeypatch.setattr(vehicle, "plan", lambda _: plan)
    observation = {
        "vehicle": np.array([-4.0, 1.0, executed]), "pedestrians": np.array([pedestrian]),
        "intention": np.array([0.5]), "zones": np.array([int(Zone.NEAR)]),
    }
    return float(vehicle.act(observation)["acceleration"][0])


def test_a_positive_command_rises_to_the_episode_peak_once_the_way_is_clear(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    crossed = [0.0, 2.5, 0.0, 1.3]
    assert command(CLEAR, 0.5, crossed, -1.6, monkeypatch) == pytest.approx(1.6)
    # at most the vehicle's a_max, however hard it braked
    assert command(CLEAR, 0.5, crossed, -2.5, monkeypatch) == SCENARIO.vehicle.max_acceleration
    # off: the MPC's command
    off = MpcControllerParams()
    assert command(off, 0.5, crossed, -2.5, monkeypatch) == pytest.approx(0.5)


@pytest.mark.parametrize(("planned", "pedestrian"), [
    (-0.5, [0.0, 2.5, 0.0, 1.3]),  # braking is never turned into acceleration
    (0.5, [0.0, 2.0, 0.0, 1.3]),  # the walker is still within the margin
    (0.5, [0.0, 2.5, 0.0, -1.3]),  # ... or walks back towards it
])
def test_the_command_is_kept_unless_clear_and_positive(
    planned: float, pedestrian: list[float], monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert command(CLEAR, planned, pedestrian, -2.5, monkeypatch) == pytest.approx(planned)


def test_the_clear_options_are_checked() -> None:
    with pytest.raises(ValueError, match=r"clear_acceleration must be a bool, got 1"):
        MpcControllerParams(clear_acceleration=1)
    with pytest.raises(ValueError, match=r"clear_margin"):
        MpcControllerParams(clear_margin=-0.1)
    with pytest.raises(ValueError, match=r"clear_return_speed"):
        MpcControllerParams(clear_return_speed=float("nan"))
