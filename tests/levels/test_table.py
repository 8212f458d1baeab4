import dataclasses
import re

import numpy as np
import pytest
from gymnasium import spaces

from negotiation.actions import VEHICLE_FIELDS, ActionCheck
from negotiation.levels import SIGNALS, Level, Role, Signal, SignalTable
from negotiation.levels.table import flag_space, number_space
from negotiation.scenarios import Scenario, get_scenario


def test_the_built_in_table_lists_every_field_once_per_sender() -> None:
    assert SIGNALS.fields(Role.VEHICLE) == VEHICLE_FIELDS == {
        "acceleration", "emergency_brake", "ehmi", "belief", "decision", "plan", "plan_length"}
    assert SIGNALS.fields(Role.PEDESTRIAN) == {
        "velocity", "intention", "decision", "plan", "plan_length"}
    assert SIGNALS.command(Role.VEHICLE) == "acceleration"
    assert SIGNALS.command(Role.PEDESTRIAN) == "velocity"
    assert [row.name for row in SIGNALS.received(Role.PEDESTRIAN)] == [
        "ehmi", "belief", "decision", "plan", "plan_length", "emergency_brake"]


def test_bounds_come_from_the_scenario() -> None:
    scenario = get_scenario("crossing")
    rows = {(row.sender, row.name): row for row in SIGNALS.rows}
    acceleration = rows[Role.VEHICLE, "acceleration"].space_of(scenario)
    assert (acceleration.low[0], acceleration.high[0]) == (
        scenario.vehicle.min_acceleration, scenario.vehicle.max_acceleration)
    velocity = rows[Role.PEDESTRIAN, "velocity"].space_of(scenario)
    assert velocity.high.tolist() == [scenario.pedestrian.max_speed] * 2
    assert rows[Role.VEHICLE, "plan"].space_of(scenario).shape == (scenario.plan_horizon, 2)


def test_a_value_reads_as_in_the_recording() -> None:
    scenario = get_scenario("crossing")
    sent = {"decision": 1, "ehmi": 1, "acceleration": -2.04, "emergency_brake": 1,
            "plan": None, "plan_length": 30, "belief": np.zeros((1, 3))}
    text = SIGNALS.text
    assert text(Role.VEHICLE, Level.STRATEGIC, sent.__getitem__, scenario) == "YIELD (I yield)"
    assert text(Role.VEHICLE, Level.COOPERATION, sent.__getitem__, scenario) == "eHMI READY"
    assert text(Role.VEHICLE, Level.OPERATIONAL, sent.__getitem__, scenario) == (
        "acceleration -2.0 m/s², EMERGENCY BRAKE")
    assert text(Role.VEHICLE, Level.TACTICAL, sent.__getitem__, scenario) == (
        "speed plan, 30 steps (3.0 s)")


def test_silent_values_take_the_spaces_form() -> None:
    scenario = get_scenario("crossing")
    rows = {(row.sender, row.name): row for row in SIGNALS.rows}
    assert rows[Role.VEHICLE, "decision"].silent_value(scenario) == 0
    assert rows[Role.PEDESTRIAN, "plan"].silent_value(scenario).shape == (
        scenario.plan_horizon, 2)


def test_bad_rows_and_tables_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"Signal.name must be an identifier, got 'two words'"):
        Signal("two words", Role.VEHICLE, Level.COOPERATION, flag_space)
    with pytest.raises(ValueError, match=r"Signal.sender of horn must be a Role, got 'car'"):
        Signal("horn", "car", Level.COOPERATION, flag_space)
    with pytest.raises(ValueError, match=re.escape(
            "Signal horn is a command on the strategic level; a command must be on the "
            "operational level")):
        Signal("horn", Role.VEHICLE, Level.STRATEGIC, flag_space, command=True)
    with pytest.raises(ValueError, match=r"Signal.silent of horn must be finite, got nan"):
        Signal("horn", Role.VEHICLE, Level.STRATEGIC, flag_space, silent=float("nan"))
    ehmi = next(row for row in SIGNALS.rows if row.name == "ehmi")
    with pytest.raises(ValueError, match=r"SignalTable has two vehicle signals named 'ehmi'"):
        SIGNALS.with_rows(ehmi)
    with pytest.raises(ValueError, match=re.escape(
            "SignalTable must give the vehicle exactly one command, got ['acceleration', "
            "'steer']")):
        SIGNALS.with_rows(Signal("steer", Role.VEHICLE, Level.OPERATIONAL, flag_space,
                                 command=True))
    without_ehmi = SignalTable(tuple(row for row in SIGNALS.rows if row.name != "ehmi"))
    with pytest.raises(ValueError, match=re.escape(
            "the signal table lacks the vehicle signals ['ehmi']; the env reads them itself")):
        ActionCheck(get_scenario("crossing"), without_ehmi)
    loud = SignalTable(tuple(dataclasses.replace(row, silent=1.0) if row.name == "ehmi" else row
                             for row in SIGNALS.rows))
    with pytest.raises(ValueError, match=re.escape(
            "the built-in vehicle signal ehmi must be silent at 0, got 1.0")):
        ActionCheck(get_scenario("crossing"), loud)


def test_a_space_other_than_box_or_discrete_is_rejected() -> None:
    odd = Signal("mood", Role.PEDESTRIAN, Level.COOPERATION,
                 lambda scenario: spaces.MultiBinary(3))
    with pytest.raises(ValueError, match=r"the space of signal mood must be a Box or a Discrete"):
        odd.space_of(get_scenario("crossing"))


def test_number_space_is_one_bounded_number() -> None:
    space = number_space(-1.0, 2.0)
    assert space.shape == (1,) and (space.low[0], space.high[0]) == (-1.0, 2.0)


def test_the_belief_reads_per_pedestrian_and_silent_entries_say_nothing() -> None:
    scenario = dataclasses.replace(get_scenario("crossing"), n_pedestrians=2)
    belief = next(row for row in SIGNALS.rows if row.name == "belief")
    assert belief.reads is not None
    assert belief.reads(np.array([[0.0, 0.0, 0.0], [0.04, 0.35, 0.61]]), scenario) == (
        "belief pedestrian_1: waiting")
    assert belief.reads(np.zeros((2, 3)), scenario) == ""
    assert belief.space_of(scenario).shape == (2, 3)
    assert belief.received_space_of(scenario) == spaces.Box(0.0, 1.0, (3,), np.float64)


def test_bad_per_pedestrian_rows_are_rejected() -> None:
    def per_pedestrian_space(scenario: Scenario) -> spaces.Box:
        return spaces.Box(0.0, 1.0, (scenario.n_pedestrians, 2), np.float64)

    message = ("Signal look is per_pedestrian: only a vehicle's signal that is not its command "
               "can say something different to each pedestrian")
    with pytest.raises(ValueError, match=re.escape(message)):
        Signal("look", Role.PEDESTRIAN, Level.COOPERATION, per_pedestrian_space,
               per_pedestrian=True)
    look = Signal("look", Role.VEHICLE, Level.COOPERATION, per_pedestrian_space,
                  per_pedestrian=True)
    assert look.received_space_of(get_scenario("crossing")).shape == (2,)
    flat = dataclasses.replace(look, space=lambda scenario: number_space(0.0, 1.0))
    with pytest.raises(ValueError, match=re.escape(
            "the space of per_pedestrian signal look must be a Box of shape (1, ...): one entry "
            "per pedestrian, got Box(0.0, 1.0, (1,), float64)")):
        flat.space_of(get_scenario("crossing"))
