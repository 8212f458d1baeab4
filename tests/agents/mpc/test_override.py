"""The MPC controller's least-braking override and its kerb-waiting rule."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from negotiation.agents.mpc.controller import MpcControllerParams, MpcVehicle
from negotiation.agents.safety import check_command
from negotiation.scenarios import get_scenario
from negotiation.shield import ShieldParams, ShieldReason, shield_command
from negotiation.zones import Zone

LEAST = MpcControllerParams(least_braking_override=True)


def test_least_braking_is_the_highest_command_the_on_path_check_accepts() -> None:
    scenario = get_scenario("crossing")
    scenario = dataclasses.replace(scenario, shield=ShieldParams(enabled=False))
    vehicle = MpcVehicle(scenario, "explicit", controller=LEAST)
    pedestrians = np.array([[1.32, 1.09, 0.0, 1.41]])  # leaving the path, 0.33 m ahead
    x, speed, planned = -1.28, 0.82, 0.72
    safety = vehicle.safety
    assert check_command(x, speed, planned, pedestrians, scenario, safety).overridden
    command = vehicle.least_braking(x, speed, planned, pedestrians)
    assert scenario.vehicle.min_acceleration < command < planned
    assert not check_command(x, speed, command, pedestrians, scenario, safety).overridden
    above = command + LEAST.override_resolution
    assert check_command(x, speed, above, pedestrians, scenario, safety).overridden


def test_least_braking_also_satisfies_the_scenario_shield() -> None:
    scenario = get_scenario("crossing")
    vehicle = MpcVehicle(scenario, "explicit", controller=LEAST)
    # heading for the path at 1 m/s, 0.8 m from its band, 2 m ahead: a predicted entry
    pedestrians = np.array([[2.0, -2.0, 0.0, 1.0]])
    x, speed, planned = -2.0, 4.0, 1.0
    shield = scenario.shield
    assert shield_command(x, speed, planned, False, pedestrians, scenario, shield).reason
    assert not check_command(x, speed, planned, pedestrians, scenario, vehicle.safety).overridden
    command = vehicle.least_braking(x, speed, planned, pedestrians)
    assert scenario.vehicle.min_acceleration < command < planned
    verdict = shield_command(x, speed, command, False, pedestrians, scenario, shield)
    assert verdict.reason == ShieldReason.NONE


def test_the_override_brakes_at_least_at_the_comfort_bound(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    scenario = get_scenario("crossing")
    observation = {
        "vehicle": np.array([-1.28, 0.82, 0.0]),
        "pedestrians": np.array([[1.32, 1.09, 0.0, 1.41]]),
        "intention": np.array([0.0]), "zones": np.array([int(Zone.ROAD)]),
    }
    # a plan that accelerates towards a pedestrian who is leaving the path 0.33 m ahead
    states = np.column_stack([-1.28 + 0.1 * np.arange(31), np.full(31, 0.9)])
    plan = SimpleNamespace(accelerations=np.full(30, 0.72), vehicle_states=states)
    acts = {}
    for least in (False, True):
        vehicle = MpcVehicle(scenario, "explicit",
                             controller=MpcControllerParams(least_braking_override=least))
        monkeypatch.setattr(vehicle, "plan", lambda _: plan)
        acts[least] = float(vehicle.act(observation)["acceleration"][0])
        assert vehicle.overrides == 1
    assert acts[False] == scenario.vehicle.min_acceleration
    assert scenario.vehicle.min_acceleration < acts[True] <= vehicle.spec.comfort_bound


def test_the_new_options_are_checked() -> None:
    with pytest.raises(ValueError, match=r"least_braking_override must be a bool, got 1"):
        MpcControllerParams(least_braking_override=1)
    with pytest.raises(ValueError, match=r"non_reactive_waiting must be a bool, got 'yes'"):
        MpcControllerParams(non_reactive_waiting="yes")
    with pytest.raises(ValueError, match=r"override_resolution must be a finite number > 0"):
        MpcControllerParams(override_resolution=0.0)


@pytest.mark.parametrize(("vy", "counted"), [(0.0, True), (1.2, False)])
def test_a_non_reactive_pedestrian_standing_at_the_kerb_counts_as_waiting(
    vy: float, counted: bool
) -> None:
    scenario = get_scenario("paper-mixed")
    observation = {
        "vehicle": np.array([-6.0, 1.0, 0.0]),
        "pedestrians": np.array([[0.0, -2.1, 0.0, vy]]),
        "intention": np.array([0.6]), "zones": np.array([int(Zone.NEAR)]),
    }
    split = np.array([[0.02, 0.48, 0.50]])  # standing: non-reactive and waiting fit alike
    for rule in (False, True):
        vehicle = MpcVehicle(scenario, "explicit", mixed=True,
                             controller=MpcControllerParams(non_reactive_waiting=rule))
        vehicle.inputs(observation)
        expected = 0.98 if rule and counted else 0.50
        assert vehicle.waiting_probability(split)[0] == pytest.approx(expected)
