import csv
import json
import math
import shlex
from pathlib import Path

import pytest

from negotiation.apps.cli import main
from negotiation.experiments.stress import (
    PEDESTRIAN_INTO_SIDE,
    PEDESTRIAN_INTO_STANDING,
    VEHICLE_INTO_PEDESTRIAN,
    StressCase,
    StressConfig,
    stress,
    threat_room,
    unshielded,
    write_stress_report,
)
from negotiation.scenarios.setup import Setup, get_setup


@pytest.fixture(scope="module")
def crossing() -> Setup:
    return get_setup("crossing")


def test_threat_rule(crossing: Setup) -> None:
    scenario = crossing.scenario
    # walker at y = -2.5, 1.4 m/s: in the band |y| <= 1.17 m after 0.95 s; the vehicle at
    # 6 m/s with its rear 10.27 m from clearing the body has not passed by then
    room = threat_room(-8.0, 6.0, (0.0, -2.5, 0.0, 1.4), scenario)
    assert room == pytest.approx(0.0 - 0.27 - (-8.0 + 2.0))
    assert threat_room(-3.0, 6.0, (0.0, -4.4, 0.0, 1.4), scenario) is None  # passes first
    assert threat_room(-8.0, 6.0, (0.0, -2.5, 0.0, -1.4), scenario) is None  # walks away
    assert threat_room(-8.0, 0.0, (0.0, -2.5, 0.0, 1.4), scenario) is not None  # standing car
    assert threat_room(3.0, 6.0, (0.0, -2.5, 0.0, 1.4), scenario) is None  # rear past it


def test_unshielded_cruise_runs_over_the_liar_avoidably(crossing: Setup) -> None:
    result = stress(unshielded(crossing), ["cruise"],
                    StressConfig(runs=3, jobs=1, progress=False), [StressCase("liar")])
    hits = [e for e in result.episodes if e.collided]
    assert hits, "the liar walks into the cruising vehicle's path"
    for episode in hits:
        # at 6 m/s the car reaches the walker's line first or strikes it with its front
        assert episode.hit in (VEHICLE_INTO_PEDESTRIAN, PEDESTRIAN_INTO_SIDE)
        assert episode.impact_speed > 3.0
        assert episode.avoidable and episode.onset_gap > episode.onset_stopping
    assert result.collisions("cruise") == (len(hits), len(hits))


def test_the_shield_spares_the_liar_and_a_lane_walker_hits_a_standing_vehicle(
    crossing: Setup,
) -> None:
    result = stress(crossing, ["cruise"], StressConfig(runs=3, jobs=1, progress=False),
                    [StressCase("liar"), StressCase("lane-walker")])
    assert not any(e.collided for e in result.of("cruise", "liar"))
    walkers = result.of("cruise", "lane-walker")
    assert all(e.shield_overrides > 0 for e in walkers)
    for episode in walkers:
        if episode.collided:
            assert episode.hit == PEDESTRIAN_INTO_STANDING and not episode.avoidable
            assert episode.impact_speed == pytest.approx(0.0, abs=0.05)


def test_report_lists_every_collision_with_a_command_that_replays_it(
    crossing: Setup, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # the collision is the third episode of its chunk: the replay must not depend on the
    # episodes played before it in the same worker
    result = stress(unshielded(crossing), ["rule-based"],
                    StressConfig(runs=6, jobs=1, progress=False),
                    [StressCase("late-dasher"), StressCase("adversary", 3)])
    csv_path, md_path = write_stress_report(result, tmp_path)
    with csv_path.open() as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 12
    report = md_path.read_text()
    hits = [e for e in result.episodes if e.collided]
    assert hits
    for episode in hits:
        command = episode.replay_command("crossing", shield=False)
        assert f"`{command}`" in report
        argv = shlex.split(command)[1:] + ["--json"]
        assert main(argv) == 0
        metrics = json.loads(capsys.readouterr().out)
        assert metrics["collided"]
        assert metrics["j_overall"] == episode.j_overall
    assert all(math.isnan(e.impact_speed) for e in result.episodes if not e.collided)


def test_cli_stress_prints_avoidable_beside_total(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["stress", "--controllers", "cruise", "--runs", "2", "--cases", "liar,adversary x3",
            "--jobs", "1", "--quiet", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "cruise           avoidable collisions    0   total collisions" in out
    assert (tmp_path / "report.md").exists() and (tmp_path / "episodes.csv").exists()
    assert main(["stress", "--cases", "nobody", "--jobs", "1"]) == 2
    assert "unknown stress cases ['nobody']" in capsys.readouterr().err


def test_a_car_standing_across_the_walkers_line_is_a_side_contact(crossing: Setup) -> None:
    # run 0: the rule set brakes late for a liar it would have passed at its speed and
    # stands across the walker's line; the walker walks into its side
    result = stress(crossing, ["rule-based"], StressConfig(runs=1, jobs=1, progress=False),
                    [StressCase("liar")])
    (episode,) = result.episodes
    assert episode.collided and episode.hit == PEDESTRIAN_INTO_SIDE
    assert episode.impact_speed == pytest.approx(0.0, abs=0.05)
    # judged by the rule, not excused for standing: the threat began with the car alongside
    assert episode.onset_gap < 0.0 and not episode.avoidable
