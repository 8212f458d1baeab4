"""Play the pedestrian yourself: a pygame window over the env, driven from the keyboard.

The person at the keyboard is an ordinary ``Agent`` (``KeyboardPedestrian``) to
which the app feeds the pressed keys; env, levels and recording are unchanged.
One frame is one env step of ``scenario.dt`` seconds, shown in real time
(``speed_factor`` scales it). Every attempt is saved into its own folder —
the first into ``out``, each restart into ``out/attempt-<k>`` — as

- ``run.rrd``: the Rerun recording of the env;
- ``inputs.toml``: what the pedestrian sent, one timeline entry per step, which
  ``negotiation run --pedestrian replay:PATH`` replays exactly;
- ``fig4.png``: the Fig. 4-style plot of the run (``negotiation.apps.fig4``).

A test drives the app without a screen or sleeping: set ``SDL_VIDEODRIVER=dummy``,
build ``PlayApp(..., realtime=False)``, post key events and call
``app.handle_events(); app.tick()``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np

from negotiation.actions import VEHICLE, pedestrian_name
from negotiation.agents.keyboard import KeyboardPedestrian
from negotiation.agents.protocol import Agent, Seat
from negotiation.agents.registry import vehicle_factory
from negotiation.agents.scripted import save_script
from negotiation.apps.fig4 import Fig4Trace, plot_fig4
from negotiation.env import Observation, SharedSpaceEnv, StepRecord
from negotiation.levels.signals import Ehmi, Level, PedestrianDecision
from negotiation.levels.table import Role
from negotiation.recording import Recorder
from negotiation.render import (
    EMERGENCY,
    LANE_MARKING,
    NEAR_ZONE,
    PEDESTRIAN_NEAR,
    PEDESTRIAN_ROAD,
    PEDESTRIAN_SAFE,
    PLAN,
    ROAD,
    SAFE_ZONE,
    Colour,
)
from negotiation.render import VEHICLE as VEHICLE_COLOUR
from negotiation.scenarios.setup import get_setup
from negotiation.validation import require_positive, require_rgb_fields
from negotiation.zones import Zone

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on stdout
import pygame  # noqa: E402 -- after the banner switch

PEDESTRIAN = pedestrian_name(0)
DEFAULT_OUT_ROOT = Path("results") / "play"



@dataclass(frozen=True, slots=True)
class PlayParams:
    """Keys, window and colours of the play app.

    The key steps are handed to the ``KeyboardPedestrian``.
    """

    speed_step: float = 0.2  # [m/s] walking speed change per Up / Down press
    heading_step: float = 15.0  # [deg] turn per Left / Right press
    intention_step: float = 0.05  # [-] intention change per + / - press
    window_width: int = 1280  # [px]
    window_height: int = 730  # [px]
    world_height: int = 470  # [px] top-down view; the heads-up display fills the rest
    pixels_per_metre: float = 40.0  # [px/m] scale of the top-down view
    view_centre_x: float = -2.0  # [m] road position at the centre of the view
    font_size: int = 20  # [px]
    help_font_size: int = 18  # [px] the on-screen help, two columns over the far side
    trail_steps: int = 60  # [steps] past pedestrian positions drawn as a trail
    arrow_time: float = 1.0  # [s] the velocity arrow shows where the pedestrian is after this
    background: Colour = (28, 30, 34)
    safe_zone: Colour = SAFE_ZONE
    near_zone: Colour = NEAR_ZONE
    road: Colour = ROAD
    lane_marking: Colour = LANE_MARKING
    vehicle: Colour = VEHICLE_COLOUR
    emergency: Colour = EMERGENCY
    ehmi_ready: Colour = (60, 230, 230)
    plan: Colour = PLAN
    pedestrian_road: Colour = PEDESTRIAN_ROAD
    pedestrian_near: Colour = PEDESTRIAN_NEAR
    pedestrian_safe: Colour = PEDESTRIAN_SAFE
    text: Colour = (235, 235, 235)
    dim_text: Colour = (150, 150, 160)
    warning: Colour = (255, 110, 90)
    panel: Colour = (16, 17, 20)

    def __post_init__(self) -> None:
        require_positive("PlayParams.speed_step", self.speed_step, "m/s")
        require_positive("PlayParams.heading_step", self.heading_step, "deg")
        require_positive("PlayParams.intention_step", self.intention_step, "-")
        for name in ("window_width", "window_height", "world_height", "font_size",
                     "help_font_size"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"PlayParams.{name} must be an integer >= 1 [px], got {value!r}")
        if self.world_height >= self.window_height:
            raise ValueError(
                f"PlayParams.world_height must be below window_height={self.window_height} px "
                f"(room for the heads-up display), got {self.world_height!r}"
            )
        require_positive("PlayParams.pixels_per_metre", self.pixels_per_metre, "px/m")
        if not math.isfinite(self.view_centre_x):
            raise ValueError(
                f"PlayParams.view_centre_x must be a finite number [m], got {self.view_centre_x!r}"
            )
        if not isinstance(self.trail_steps, int) or self.trail_steps < 0:
            raise ValueError(
                f"PlayParams.trail_steps must be an integer >= 0, got {self.trail_steps!r}"
            )
        require_positive("PlayParams.arrow_time", self.arrow_time, "s")
        require_rgb_fields(self)

    def pedestrian_colour(self, zone: Zone) -> Colour:
        """Colour of the pedestrian standing in ``zone``."""
        return {Zone.ROAD: self.pedestrian_road, Zone.NEAR: self.pedestrian_near,
                Zone.SAFE: self.pedestrian_safe}[zone]


def help_lines(params: PlayParams) -> list[tuple[str, str]]:
    """The key map as ``(keys, effect)`` rows, for the on-screen help and the README."""
    return [
        ("Up / Down", f"walking speed +/- {params.speed_step:g} m/s"),
        ("Left / Right", f"turn left / right by {params.heading_step:g} deg"),
        ("Space", "stop (speed 0)"),
        ("0 ... 9", "intention 0.0 ... 0.9"),
        ("+ / -", f"intention +/- {params.intention_step:g}"),
        ("C / W", "strategic CROSS / WAIT on-off"),
        ("P", "start / pause"),
        ("R", "restart (the attempt so far is saved)"),
        ("H", "show / hide this help"),
        ("F12", "save a screenshot into the run folder"),
        ("Esc / Q", "quit (the run is saved)"),
    ]


class _TappedRecorder(Recorder):
    """A Rerun recorder that also keeps every step record: the app's per-step history."""

    def __init__(self, recorder: Recorder) -> None:
        super().__init__(recorder.stream)
        self.records: list[StepRecord] = []

    def log_step(self, record: StepRecord) -> None:
        """Keep the record, then record it."""
        self.records.append(record)
        super().log_step(record)


@dataclass(frozen=True, slots=True)
class SavedRun:
    """Where one attempt was saved and how to replay it.

    Attributes:
        folder: the attempt's folder.
        recording: the Rerun recording ``run.rrd``.
        inputs: the pedestrian's timeline ``inputs.toml``.
        figure: the Fig. 4-style plot ``fig4.png``.
        finished: the episode ended (passed, collision or time limit) before saving.
        metrics: the episode metrics (``EpisodeMetrics.as_dict``) if finished.
        replay_command: the command line that replays the attempt.

    """

    folder: Path
    recording: Path
    inputs: Path
    figure: Path
    finished: bool
    metrics: dict[str, object] | None
    replay_command: str

    def describe(self) -> str:
        """A few lines for the terminal: files, outcome, replay command."""
        lines = [f"saved {self.folder}/: run.rrd, inputs.toml, fig4.png"]
        if self.metrics is not None:
            outcome = "collision" if self.metrics["collided"] else (
                "time limit" if self.metrics["truncated"] else "vehicle passed")
            lines.append(f"  {outcome}, J = {self.metrics['j_overall']:.3f}, "
                         f"TTC_min = {self.metrics['ttc_min']:.3f} s")
        else:
            lines.append("  episode unfinished: a replay continues with the last input")
        lines.append(f"  replay: {self.replay_command}")
        return "\n".join(lines)


@dataclass(slots=True)
class _Attempt:
    """The episode being played."""

    number: int  # 1, 2, ... in the order played
    folder: Path
    env: SharedSpaceEnv
    recorder: _TappedRecorder
    vehicle: Agent
    observations: dict[str, Observation]
    trail: list[tuple[float, float]] = field(default_factory=list)
    saved: SavedRun | None = None

    @property
    def records(self) -> list[StepRecord]:
        """Every step so far."""
        return self.recorder.records

    @property
    def over(self) -> bool:
        """The episode has ended."""
        return not self.env.agents


class PlayApp:
    """The play window: one env step per frame, keys to the keyboard pedestrian, HUD.

    Attributes:
        pedestrian: the keyboard pedestrian the keys drive.
        surface: the window's surface (screenshots: ``pygame.image.save``).
        saved: every attempt saved so far.
        paused: the simulation waits (P toggles).
        show_help: the key map is drawn over the view (H toggles).
        quit: the loop ends after this frame.

    """

    def __init__(
        self,
        controller: str,
        *,
        scenario: str = "crossing",
        seed: int = 0,
        out: str | Path | None = None,
        speed_factor: float = 1.0,
        max_seconds: float | None = None,
        params: PlayParams | None = None,
        realtime: bool = True,
        paused: bool = True,
    ) -> None:
        """Resolve the controller and scenario, open the window and start the first attempt.

        Args:
            controller: vehicle controller name, resolved by ``vehicle_factory``.
            scenario: registered scenario name; played with one pedestrian.
            seed: episode seed (the env and the agents as in ``run_episode``).
            out: folder of the saved run; default ``results/play/<timestamp>``.
            speed_factor: simulated seconds per wall-clock second [-].
            max_seconds: quit after this much app time, frames x ``dt / speed_factor``
                (wall-clock seconds in real time; pauses count) [s]; ``None``: no limit.
            params: keys, window and colours.
            realtime: pace frames with the pygame clock; ``False`` steps as fast as called.
            paused: each attempt starts paused (P starts it) so the player can get ready.

        Raises:
            ValueError: unknown controller or scenario, or bad speed factor / time limit.

        """
        require_positive("speed_factor", speed_factor, "-")
        if max_seconds is not None:
            require_positive("max_seconds", max_seconds, "s")
        self.controller = controller
        self.scenario_name = scenario
        self.setup = get_setup(scenario)
        self.scenario = self.setup.scenario
        self.vehicle_factory = vehicle_factory(controller)
        self.seed = seed
        self.out = Path(out) if out is not None else (
            DEFAULT_OUT_ROOT / datetime.now().strftime("%Y%m%d-%H%M%S"))
        # the folders that saving will create (removed again if nothing is played)
        self.created_folders = {
            folder for folder in (self.out, *self.out.parents) if not folder.exists()
        }
        self.speed_factor = speed_factor
        self.max_seconds = max_seconds
        self.params = params or PlayParams()
        self.realtime = realtime
        self.start_paused = paused
        self.pedestrian = KeyboardPedestrian(
            self.scenario,
            speed_step=self.params.speed_step,
            heading_step=self.params.heading_step,
            intention_step=self.params.intention_step,
        )
        self.saved: list[SavedRun] = []
        self.show_help = True
        self.quit = False
        self.app_time = 0.0  # [s] frames x frame period
        self.frame_period = self.scenario.dt / speed_factor  # [s]

        pygame.display.init()
        pygame.font.init()
        self.surface = pygame.display.set_mode(
            (self.params.window_width, self.params.window_height))
        pygame.display.set_caption(f"negotiation play — {scenario}, seed {seed}, {controller}")
        self.font = pygame.font.Font(None, self.params.font_size)
        self.big_font = pygame.font.Font(None, int(self.params.font_size * 1.6))
        self.help_font = pygame.font.Font(None, self.params.help_font_size)
        self.clock = pygame.time.Clock()
        self.paused = paused
        self.attempt = self._new_attempt()

    # -- the loop -------------------------------------------------------------------------

    def run(self) -> list[SavedRun]:
        """Loop until the player quits or ``max_seconds`` is reached; save and close."""
        try:
            while not self.quit:
                self.handle_events()
                self.tick()
        finally:
            self.close()
        return self.saved

    def handle_events(self) -> None:
        """Apply the queued window and key events: app keys here, the rest to the pedestrian."""
        for event in pygame.event.get():
            if event.type == pygame.QUIT:
                self.quit = True
            elif event.type == pygame.KEYDOWN:
                self.press(pygame.key.name(event.key))

    def press(self, key: str) -> None:
        """Act on one key, named as ``pygame.key.name`` spells it."""
        if key in ("escape", "q"):
            self.quit = True
        elif key == "p":
            self.paused = not self.paused
        elif key == "h":
            self.show_help = not self.show_help
        elif key == "r":
            self.restart()
        elif key == "f12":
            self.screenshot(self.attempt.folder / f"screenshot-{len(self.attempt.records):04d}.png")
        elif not self.attempt.over:
            self.pedestrian.press(key)

    def tick(self) -> None:
        """One frame: step the env unless paused or over, draw, count app time, pace."""
        if not self.paused and not self.attempt.over:
            self.step()
        self.draw()
        pygame.display.flip()
        self.app_time += self.frame_period
        if self.max_seconds is not None and self.app_time >= self.max_seconds - 1e-9:
            self.quit = True
        if self.realtime:
            self.clock.tick(1.0 / self.frame_period)

    def step(self) -> None:
        """One env step: both agents act on their observations; save when the episode ends."""
        attempt = self.attempt
        observations = attempt.observations
        actions = {
            VEHICLE: attempt.vehicle.act(observations[VEHICLE]),
            PEDESTRIAN: self.pedestrian.act(observations[PEDESTRIAN]),
        }
        attempt.observations, *_ = attempt.env.step(actions)
        position = attempt.env.world.positions[0]
        attempt.trail.append((float(position[0]), float(position[1])))
        if attempt.over:
            self._save(attempt)

    def restart(self) -> None:
        """Save the attempt so far (if it has steps) and start a new one from the same seed."""
        self._save(self.attempt)
        self.paused = self.start_paused
        self.attempt = self._new_attempt()

    def close(self) -> None:
        """Save the current attempt (if it has steps) and close the window."""
        self._save(self.attempt)
        pygame.display.quit()

    def screenshot(self, path: str | Path) -> Path:
        """Save the window's current frame as an image (format from the suffix)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        pygame.image.save(self.surface, str(path))
        return path

    # -- attempts and saving ----------------------------------------------------------------

    def _new_attempt(self) -> _Attempt:
        number = len(self.saved) + 1
        folder = self.out if number == 1 else self.out / f"attempt-{number}"
        folder.mkdir(parents=True, exist_ok=True)
        recorder = _TappedRecorder(Recorder.to_file(folder / "run.rrd"))
        env = SharedSpaceEnv(self.scenario, n_pedestrians=1, recorder=recorder)
        vehicle = self.vehicle_factory(
            Seat(VEHICLE, env.scenario, self.setup.config_for(self.controller))
        )
        observations, _ = env.reset(seed=self.seed)
        # seeds as in negotiation.rollout.run_episode, so a replay matches exactly
        vehicle.reset(self.seed)
        self.pedestrian.reset(self.seed + 1)
        return _Attempt(number=number, folder=folder, env=env, recorder=recorder, vehicle=vehicle,
                        observations=observations)

    def replay_command(self, inputs: Path) -> str:
        """The ``negotiation run`` command line that replays ``inputs``."""
        return (
            f"negotiation run --scenario {self.scenario_name} --seed {self.seed} "
            f"--vehicle {self.controller} --pedestrians 1 --pedestrian replay:{inputs} --json"
        )

    def _save(self, attempt: _Attempt) -> None:
        if attempt.saved is not None:
            return
        attempt.recorder.close()
        recording = attempt.folder / "run.rrd"
        if not attempt.records:  # nothing played: leave no empty run behind
            recording.unlink(missing_ok=True)
            self._remove_empty_folders(attempt.folder)
            return
        inputs = attempt.folder / "inputs.toml"
        figure = attempt.folder / "fig4.png"
        metrics = attempt.env.episode_metrics
        summary = metrics.as_dict() if metrics is not None else None
        command = self.replay_command(inputs)
        header = [
            "Pedestrian inputs of a `negotiation play` run: one timeline entry per env step",
            "(t = observed time [s], the velocity [m/s], intention and decision sent).",
            f"scenario = {self.scenario_name}",
            f"seed = {self.seed}",
            f"controller = {self.controller}",
            f"pedestrians = 1, dt = {self.scenario.dt} s, steps = {len(attempt.records)}",
        ]
        if summary is not None:
            header.append(f"finished: j_overall = {summary['j_overall']!r}, "
                          f"ttc_min = {summary['ttc_min']!r}, collided = {summary['collided']}")
        else:
            header.append("unfinished: a replay continues with the last entry")
        header.append(f"replay: {command}")
        save_script(inputs, self.pedestrian.timeline(), comment="\n".join(header))
        plot_fig4(self.trace(attempt), figure,
                  title=f"{self.scenario_name}, seed {self.seed}, controller {self.controller}")
        attempt.saved = SavedRun(folder=attempt.folder, recording=recording, inputs=inputs,
                                 figure=figure, finished=summary is not None, metrics=summary,
                                 replay_command=command)
        self.saved.append(attempt.saved)

    def _remove_empty_folders(self, folder: Path) -> None:
        """Remove ``folder`` and the parents this app created, as long as they are empty."""
        removable = folder != self.out or folder in self.created_folders  # attempt-k: ours
        while removable:
            try:
                folder.rmdir()
            except OSError:  # not empty (a screenshot, an earlier attempt): keep it
                return
            folder = folder.parent
            removable = folder in self.created_folders

    def trace(self, attempt: _Attempt | None = None) -> Fig4Trace:
        """The per-step history of an attempt (default: the current one) for Fig. 4."""
        attempt = attempt or self.attempt
        records = attempt.records
        if not records:
            raise ValueError("no step played yet: nothing to plot")
        initial = attempt.env.initial_state
        return Fig4Trace(
            time=np.array([r.world.time for r in records]),
            pedestrian_velocity=np.array([r.world.velocities[0] for r in records]),
            intention=np.array([r.pedestrians.intention[0] for r in records]),
            vehicle_speed=np.array([r.world.vehicle.speed for r in records]),
            vehicle_acceleration=np.array([r.world.vehicle.acceleration for r in records]),
            zones=np.array([int(r.world.zones[0]) for r in records], dtype=np.int64),
            initial_zone=int(self.scenario.zones.zone_of(initial.positions[0])),
            initial_vehicle_speed=float(initial.vehicle.speed),
        )

    # -- drawing ----------------------------------------------------------------------------

    def to_screen(self, x: float, y: float) -> tuple[int, int]:
        """Pixel of the world point ``(x, y)`` [m]: x to the right, y up."""
        p = self.params
        column = (x - p.view_centre_x) * p.pixels_per_metre + 0.5 * p.window_width
        row = 0.5 * p.world_height - y * p.pixels_per_metre
        return round(column), round(row)

    def draw(self) -> None:
        """Draw the top-down view, the heads-up display and, if on, the help."""
        self.surface.fill(self.params.background)
        self._draw_world()
        self._draw_hud()
        if self.show_help:
            self._draw_help()
        if self.attempt.over:
            self._draw_banner()
        elif self.paused:
            self._banner("PAUSED - press P to start / resume", self.params.text)

    def _band(self, y_low: float, y_high: float, colour: Colour) -> None:
        _, top = self.to_screen(0.0, y_high)
        _, bottom = self.to_screen(0.0, y_low)
        pygame.draw.rect(self.surface, colour, (0, top, self.params.window_width, bottom - top))

    def _draw_world(self) -> None:
        p = self.params
        scenario = self.scenario
        zones = scenario.zones
        half, edge = zones.road_half_width, zones.near_zone_edge
        far = p.world_height / p.pixels_per_metre  # beyond the view's edge [m]
        for sign in (1.0, -1.0):
            self._band(min(sign * edge, sign * far), max(sign * edge, sign * far), p.safe_zone)
            self._band(min(sign * half, sign * edge), max(sign * half, sign * edge), p.near_zone)
        self._band(-half, half, p.road)
        left_x = p.view_centre_x - 0.5 * p.window_width / p.pixels_per_metre
        right_x = p.view_centre_x + 0.5 * p.window_width / p.pixels_per_metre
        for x in np.arange(math.floor(left_x), right_x, 2.0):  # dashed centre line, 1 m dashes
            pygame.draw.line(self.surface, p.lane_marking, self.to_screen(x, 0.0),
                             self.to_screen(x + 1.0, 0.0), 2)
        for sign in (1.0, -1.0):  # kerbs
            pygame.draw.line(self.surface, p.lane_marking, self.to_screen(left_x, sign * half),
                             self.to_screen(right_x, sign * half), 2)
        for x in range(math.ceil(left_x / 5.0) * 5, math.floor(right_x) + 1, 5):  # ruler
            column, row = self.to_screen(float(x), -far)
            self._text(f"{x} m", (column + 3, p.world_height - p.font_size), p.dim_text)
            pygame.draw.line(self.surface, p.dim_text, (column, p.world_height - 6),
                             (column, p.world_height), 1)
        # zone names on the pedestrian's side of the road (the help covers the far side)
        for name, y in (("road", half), ("near zone", -half), ("safe zone", -edge)):
            self._text(name, (8, self.to_screen(0.0, y)[1] + 4), p.dim_text)

        world = self.attempt.env.world
        self._draw_plan()
        self._draw_vehicle(world.vehicle.x)
        self._draw_pedestrian(world.positions[0], world.velocities[0], Zone(int(world.zones[0])))

    def _draw_plan(self) -> None:
        """The vehicle's tactical plan as the pedestrian received it (only while it is open)."""
        # the env's last step still observes every agent, so this exists once the episode is over
        observation = self.attempt.observations.get(PEDESTRIAN)
        if observation is None or not observation["plan_length"]:
            return
        rows = observation["plan"][: observation["plan_length"]]
        points = [self.to_screen(float(x), 0.0) for x in rows[:, 0]]
        if len(points) > 1:
            pygame.draw.lines(self.surface, self.params.plan, False, points, 3)
        for column, row in points[4::5]:  # one tick every 5 rows (0.5 s at dt = 0.1 s)
            pygame.draw.circle(self.surface, self.params.plan, (column, row), 4)
        label = self.font.render(
            f"tactical plan: {float(rows[-1, 0]):.1f} m at {float(rows[-1, 1]):.1f} m/s", True,
            self.params.plan)
        # below the plan, from the vehicle's front on
        front = self.attempt.env.world.vehicle.x + self.scenario.vehicle.half_length
        column, row = self.to_screen(front, 0.0)
        self.surface.blit(label, (column + 8, row + 6))

    def _draw_vehicle(self, x: float) -> None:
        p = self.params
        v = self.scenario.vehicle
        left, top = self.to_screen(x - v.half_length, v.half_width)
        right, bottom = self.to_screen(x + v.half_length, -v.half_width)
        body = pygame.Rect(left, top, right - left, bottom - top)
        last = self.attempt.records[-1].vehicle if self.attempt.records else None
        pygame.draw.rect(self.surface, p.vehicle, body, border_radius=6)
        if last is not None and last.ehmi == Ehmi.READY:  # eHMI light bar on the front
            pygame.draw.rect(self.surface, p.ehmi_ready, (right - 8, top + 4, 5, bottom - top - 8))
        if last is not None and last.emergency_brake:
            pygame.draw.rect(self.surface, p.emergency, body, width=4, border_radius=6)
        speed = self.attempt.env.world.vehicle.speed
        self._text(f"{speed:.1f} m/s", (left + 6, top + 4), p.text)

    def _draw_pedestrian(self, position: np.ndarray, velocity: np.ndarray, zone: Zone) -> None:
        p = self.params
        colour = p.pedestrian_colour(zone)
        for x, y in self.attempt.trail[-p.trail_steps:]:
            pygame.draw.circle(self.surface, p.dim_text, self.to_screen(x, y), 2)
        x, y = float(position[0]), float(position[1])
        centre = self.to_screen(x, y)
        radius = max(3, round(self.scenario.pedestrian.radius * p.pixels_per_metre))
        # the arrow shows the velocity the keys set (the one the next step walks with)
        vx, vy = (float(c) for c in self.pedestrian.velocity)
        tip = self.to_screen(x + vx * p.arrow_time, y + vy * p.arrow_time)
        if tip != centre:
            pygame.draw.line(self.surface, p.text, centre, tip, 2)
            pygame.draw.circle(self.surface, p.text, tip, 4)
        pygame.draw.circle(self.surface, colour, centre, radius)
        pygame.draw.circle(self.surface, p.text, centre, radius, 1)
        label = f"you: I = {self.pedestrian.intention:.2f} {self.pedestrian.decision.name}"
        self._text(label, (centre[0] + radius + 6, centre[1] + 2), p.text)

    def _draw_hud(self) -> None:
        p = self.params
        top = p.world_height
        pygame.draw.rect(self.surface, p.panel, (0, top, p.window_width, p.window_height - top))
        line = p.font_size + 4
        world = self.attempt.env.world
        zone = Zone(int(world.zones[0]))
        last = self.attempt.records[-1] if self.attempt.records else None
        ttc = f"{float(last.ttc[0]):.2f} s" if last is not None else "-"
        clearance = f"{float(last.clearance[0]):.2f} m" if last is not None else "-"
        zone_name = {Zone.SAFE: "SAFE zone", Zone.NEAR: "NEAR zone", Zone.ROAD: "ROAD"}[zone]
        row = top + 8
        self._text(f"zone: {zone_name}", (12, row), p.pedestrian_colour(zone), big=True)
        self._text(f"t = {world.time:5.2f} s    TTC {ttc}    clearance {clearance}",
                   (260, row + 4), p.text)
        self._text(f"{self.scenario_name}, seed {self.seed}, controller {self.controller}, "
                   f"x{self.speed_factor:g}, attempt {self.attempt.number}",
                   (p.window_width - 520, row + 4), p.dim_text)
        row += 2 * line
        columns = (12, 150, 560, 980)
        for column, title in zip(columns, ("level", "vehicle sends", "pedestrian sends (you)",
                                           "channel now"), strict=True):
            self._text(title, (column, row), p.dim_text)
        row += line
        for level in Level:
            is_open = self.scenario.gating.is_open(level, zone)
            vehicle_text, pedestrian_text = self._signals(level, last)
            self._text(level.label, (columns[0], row), p.text)
            self._text(vehicle_text, (columns[1], row),
                       p.warning if "EMERGENCY" in vehicle_text else p.text)
            self._text(pedestrian_text, (columns[2], row), p.text)
            status = "open" if is_open else f"closed in the {zone.name.lower()} zone"
            self._text(status, (columns[3], row), p.text if is_open else p.warning)
            row += line
        row += line // 2
        vehicle = world.vehicle
        self._text(f"vehicle: x {vehicle.x:6.2f} m, speed {vehicle.speed:5.2f} m/s, "
                   f"acceleration {vehicle.acceleration:+5.2f} m/s^2", (12, row), p.text)
        x, y = (float(c) for c in world.positions[0])
        self._text(f"you: position ({x:.2f}, {y:.2f}) m, speed {self.pedestrian.speed:.2f} m/s, "
                   f"heading {self.pedestrian.heading:g} deg", (560, row), p.text)
        row += line
        self._text("H: help   P: pause   R: restart   Esc/Q: quit", (12, row), p.dim_text)

    def _signals(self, level: Level, last: StepRecord | None) -> tuple[str, str]:
        """What each side sends on ``level``: the vehicle's last step, the keys' current state."""
        keys = self.pedestrian
        # the vehicle's side reads as in the recording (the rows of the signal table)
        vehicle = (last.signals.text(Role.VEHICLE, level, last.vehicle.value, self.scenario)
                   if last else "-")
        if level is Level.COOPERATION:
            return vehicle, f"intention {keys.intention:.2f}"
        if level is Level.STRATEGIC:
            return vehicle, PedestrianDecision(keys.decision).name
        if level is Level.TACTICAL:
            if last is None:
                return "-", "straight path"
            length = last.vehicle.plan_length
            received = int(last.delivery.vehicle_plan_length[0])
            vehicle += ", received" if received else (", not received" if length else "")
            return vehicle, f"straight path of {self.scenario.plan_horizon} steps"
        vx, vy = (float(c) for c in keys.velocity)
        return vehicle, f"velocity ({vx:+.2f}, {vy:+.2f}) m/s"

    def _draw_help(self) -> None:
        """The key map in two columns along the top (the far side of the road)."""
        p = self.params
        rows = help_lines(p)
        line = p.help_font_size + 3
        per_column = math.ceil(len(rows) / 2)
        width = p.window_width - 24
        height = (per_column + 1) * line + 12
        box = pygame.Surface((width, height), pygame.SRCALPHA)
        box.fill((*p.panel, 215))
        self.surface.blit(box, (12, 6))
        self._text("keys - you are the pedestrian (H hides this help)", (24, 12), p.text,
                   font=self.help_font)
        for i, (keys, effect) in enumerate(rows):
            left = 24 + (i // per_column) * (width // 2)
            row = 12 + (i % per_column + 1) * line
            self._text(keys, (left, row), p.ehmi_ready, font=self.help_font)
            self._text(effect, (left + 130, row), p.text, font=self.help_font)

    def _draw_banner(self) -> None:
        metrics = self.attempt.env.episode_metrics
        if metrics is None:
            return
        outcome = "COLLISION" if metrics.collided else (
            "time limit" if metrics.truncated else "the vehicle passed")
        self._banner(f"episode over: {outcome}, J = {metrics.j_overall:.2f} - saved; "
                     "R: play again, Esc/Q: quit", self.params.text)

    def _banner(self, message: str, colour: Colour) -> None:
        image = self.big_font.render(message, True, colour)
        box = image.get_rect(center=(self.params.window_width // 2, self.params.world_height - 50))
        pygame.draw.rect(self.surface, self.params.panel, box.inflate(20, 10))
        self.surface.blit(image, box)

    def _text(self, message: str, position: tuple[int, int], colour: Colour,
              big: bool = False, font: pygame.font.Font | None = None) -> None:
        font = font or (self.big_font if big else self.font)
        self.surface.blit(font.render(message, True, colour), position)


def play(
    controller: str,
    *,
    scenario: str = "crossing",
    seed: int = 0,
    out: str | Path | None = None,
    speed_factor: float = 1.0,
    max_seconds: float | None = None,
) -> Sequence[SavedRun]:
    """Open the window, let the person play until they quit, return the saved attempts."""
    app = PlayApp(controller, scenario=scenario, seed=seed, out=out, speed_factor=speed_factor,
                  max_seconds=max_seconds)
    return app.run()
