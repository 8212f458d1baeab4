"""The play app, headless: key events are posted, frames stepped without real-time sleeping."""

import json
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from negotiation.agents.protocol import Action, Seat, vehicle_action
from negotiation.agents.scripted import load_script
from negotiation.apps.cli import main
from negotiation.levels.signals import Ehmi, PedestrianDecision, VehicleDecision
from negotiation.zones import Zone

pygame = pytest.importorskip("pygame")
play = pytest.importorskip("negotiation.apps.play")

CONTROLLER = "tests.apps.test_play:BrakingVehicle"  # resolved like any module:attribute controller


class BrakingVehicle:
    """Test controller: cruises at 6 m/s, brakes while a pedestrian that shows a high
    intention is near or on the road and has not yet cleared it."""

    def __init__(self, seat: Seat) -> None:
        self.scenario = seat.scenario

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, observation: Mapping[str, Any]) -> Action:
        x, speed, _ = observation["vehicle"]
        px, py = observation["pedestrians"][0, :2]
        v = self.scenario.vehicle
        uncleared = py < self.scenario.zones.road_half_width + self.scenario.pedestrian.radius
        ahead = px > x - v.half_length
        yielding = bool(
            observation["intention"][0] >= 0.5
            and observation["zones"][0] != Zone.SAFE
            and uncleared
            and ahead
        )
        acceleration = -4.0 if yielding else float(np.clip(6.0 - speed, -6.0, 2.0))
        horizon = self.scenario.plan_horizon
        times = self.scenario.dt * np.arange(1, horizon + 1)
        plan = np.column_stack([x + speed * times, np.full(horizon, speed)])
        return vehicle_action(
            acceleration,
            ehmi=Ehmi.READY if yielding else Ehmi.OFF,
            decision=VehicleDecision.YIELD if yielding else VehicleDecision.GO,
            plan=plan,
            horizon=horizon,
        )


@pytest.fixture
def headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


@pytest.fixture
def app(headless: None, tmp_path: Path) -> Iterator[Any]:
    app = play.PlayApp(CONTROLLER, seed=0, out=tmp_path / "run", realtime=False, paused=False)
    yield app
    app.close()


def post(*keys: int) -> None:
    for key in keys:
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key, mod=0))


def frames(app: Any, n: int) -> None:
    for _ in range(n):
        app.handle_events()
        app.tick()


def test_keys_change_the_pedestrians_speed_heading_and_signals(app: Any) -> None:
    post(pygame.K_UP, pygame.K_UP, pygame.K_UP, pygame.K_9, pygame.K_LEFT, pygame.K_c)
    app.handle_events()
    walker = app.pedestrian
    assert (walker.speed, walker.heading, walker.intention) == (0.6, 105.0, 0.9)
    assert walker.decision is PedestrianDecision.CROSS
    app.tick()
    sent = app.attempt.records[-1].pedestrians
    angle = math.radians(105.0)
    assert sent.velocity[0] == pytest.approx([0.6 * math.cos(angle), 0.6 * math.sin(angle)])
    assert sent.intention[0] == 0.9
    assert sent.decision[0] == PedestrianDecision.CROSS
    assert app.attempt.env.world.velocities[0] == pytest.approx(sent.velocity[0])
    post(pygame.K_MINUS, pygame.K_DOWN, pygame.K_w)
    frames(app, 1)
    sent = app.attempt.records[-1].pedestrians
    assert sent.intention[0] == pytest.approx(0.85)
    assert np.hypot(*sent.velocity[0]) == pytest.approx(0.4)
    assert sent.decision[0] == PedestrianDecision.WAIT


def test_p_pauses_h_toggles_help_and_escape_quits(app: Any) -> None:
    assert app.show_help, "the help is shown at start"
    post(pygame.K_h, pygame.K_p)
    frames(app, 3)
    assert not app.show_help
    assert app.attempt.env.world.time == 0.0, "paused: no step"
    post(pygame.K_p)
    frames(app, 2)
    assert app.attempt.env.world.time == pytest.approx(0.2)
    post(pygame.K_ESCAPE)
    app.handle_events()
    assert app.quit


def test_starts_paused_by_default(headless: None, tmp_path: Path) -> None:
    app = play.PlayApp("cruise", out=tmp_path / "run", realtime=False)
    try:
        frames(app, 2)
        assert app.attempt.env.world.time == 0.0
        post(pygame.K_p)
        frames(app, 1)
        assert app.attempt.env.world.time == pytest.approx(0.1)
    finally:
        app.close()


def test_vehicle_slows_when_the_pedestrian_heads_for_the_road_with_high_intention(
    app: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    frames(app, 5)  # standing, intention 0: the vehicle cruises
    cruising = app.attempt.env.world.vehicle.speed
    assert cruising == pytest.approx(6.0, abs=0.5)
    post(pygame.K_9, *[pygame.K_UP] * 7)  # 1.4 m/s towards the road, intention 0.9
    frames(app, 15)
    assert app.attempt.env.world.vehicle.speed < cruising - 2.0
    assert app.attempt.records[-1].vehicle.decision == VehicleDecision.YIELD
    # the person changes their mind on the way: inputs vary within the episode
    post(pygame.K_LEFT, pygame.K_EQUALS, pygame.K_c)
    frames(app, 4)
    post(pygame.K_RIGHT)
    while not app.attempt.over:
        frames(app, 1)
    saved = app.saved[-1]
    assert saved.finished and saved.metrics is not None
    assert not saved.metrics["collided"] and saved.metrics["passed"]

    # the saved inputs: one timeline entry per step, with the run in the header
    script = load_script(saved.inputs)
    assert script.times.shape[0] == len(app.attempt.records)
    header = saved.inputs.read_text()
    assert "scenario = crossing" in header and "seed = 0" in header
    assert f"controller = {CONTROLLER}" in header

    # replaying them with the same controller reproduces the metrics exactly
    argv = ["run", "--scenario", "crossing", "--seed", "0", "--vehicle", CONTROLLER,
            "--pedestrians", "1", "--pedestrian", f"replay:{saved.inputs}", "--json"]
    assert saved.replay_command == "negotiation " + " ".join(argv)
    capsys.readouterr()
    assert main(argv) == 0
    replayed = json.loads(capsys.readouterr().out)
    recorded = dict(saved.metrics)
    for metrics in (replayed, recorded):
        metrics.pop("compute_time")
    assert replayed == recorded

    # the recording and the Fig. 4 plot
    assert saved.recording.stat().st_size > 1000
    assert saved.figure.stat().st_size > 10_000
    assert pygame.image.load(str(saved.figure)).get_width() > 100
    assert "replay: negotiation run" in saved.describe()


def test_screenshot_is_not_blank(app: Any, tmp_path: Path) -> None:
    post(pygame.K_8, pygame.K_UP, pygame.K_UP)
    frames(app, 10)
    path = app.screenshot(tmp_path / "shot.png")
    pixels = pygame.surfarray.array3d(pygame.image.load(str(path))).reshape(-1, 3)
    colours = np.unique(pixels, axis=0).shape[0]
    assert colours > 50, f"a drawn frame has many colours, got {colours}"


def test_restart_saves_the_attempt_and_starts_the_next(app: Any, tmp_path: Path) -> None:
    post(pygame.K_UP)
    frames(app, 3)
    post(pygame.K_r)
    app.handle_events()
    first = app.saved[0]
    assert first.folder == tmp_path / "run" and not first.finished
    assert load_script(first.inputs).times.shape[0] == 3
    assert app.attempt.env.world.time == 0.0 and app.pedestrian.speed == 0.0
    frames(app, 2)
    post(pygame.K_q)
    saved = app.run()
    assert [s.folder.name for s in saved] == ["run", "attempt-2"]
    assert (tmp_path / "run" / "attempt-2" / "inputs.toml").is_file()


def test_max_seconds_ends_the_session(headless: None, tmp_path: Path) -> None:
    app = play.PlayApp(CONTROLLER, out=tmp_path / "run", realtime=False, paused=False,
                       max_seconds=0.5)
    saved = app.run()
    assert len(app.attempt.records) == 5
    assert len(saved) == 1 and not saved[0].finished


def test_nothing_played_leaves_no_files(headless: None, tmp_path: Path) -> None:
    app = play.PlayApp(CONTROLLER, out=tmp_path / "run", realtime=False, max_seconds=0.2)
    assert app.run() == []
    assert list(tmp_path.iterdir()) == []  # no file and no empty folder


def test_nothing_played_keeps_a_folder_that_existed(headless: None, tmp_path: Path) -> None:
    (tmp_path / "run").mkdir()
    app = play.PlayApp(CONTROLLER, out=tmp_path / "run", realtime=False, max_seconds=0.2)
    assert app.run() == []
    assert list((tmp_path / "run").iterdir()) == []


def test_unknown_controller_is_the_registrys_error(headless: None, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown agent 'tank'; known: cruise"):
        play.PlayApp("tank", out=tmp_path / "run", realtime=False)


def test_cli_play_reports_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["play", "--controller", "tank"]) == 2
    assert capsys.readouterr().err.startswith("negotiation: error: unknown agent 'tank'")
    assert main(["play", "--controller", "cruise", "--speed-factor", "-1"]) == 2
    assert "speed_factor must be a finite number > 0" in capsys.readouterr().err


def test_cli_play_runs_and_prints_the_replay_command(
    headless: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # the CLI starts paused, so a headless session with a time limit plays nothing
    assert main(["play", "--controller", "cruise", "--out", str(tmp_path / "run"),
                 "--max-seconds", "0.3", "--speed-factor", "30"]) == 0
    assert "nothing played" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("pixels_per_metre", 0.0, "PlayParams.pixels_per_metre must be a finite number > 0"),
        ("world_height", 800, "PlayParams.world_height must be below window_height"),
        ("road", (300, 0, 0), "PlayParams.road must be an RGB triple"),
    ],
)
def test_bad_play_params_are_rejected(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        play.PlayParams(**{field: value})
