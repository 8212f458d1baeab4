"""The play window's picture: draws one frame of a play session onto a pygame surface.

Pure drawing: given the session's current attempt and the app's state (``PlayFrame``), it
paints the top-down view (zones, the vehicle with its eHMI and emergency marks, the
tactical plan the pedestrian received, the pedestrian with trail and velocity arrow), the
heads-up display (zone, time, TTC, clearance, per level what each side sends and whether
the channel is open), the key help and the banners. No events, no stepping, no window:
any ``pygame.Surface`` will do.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from negotiation.apps.play_params import PlayParams, help_lines
from negotiation.apps.play_session import PEDESTRIAN, PlaySession
from negotiation.levels.signals import Ehmi, Level, PedestrianDecision
from negotiation.levels.table import Role
from negotiation.observers import StepRecord
from negotiation.render import Colour
from negotiation.zones import Zone

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on stdout
import pygame  # noqa: E402 -- after the banner switch


@dataclass(frozen=True, slots=True)
class PlayFrame:
    """What one frame shows: the session (its current attempt) and the app's state."""

    session: PlaySession
    speed_factor: float  # [-] simulated seconds per wall-clock second
    paused: bool  # the simulation waits
    show_help: bool  # the key map is drawn over the view


class PlayView:
    """Draws frames of the play window onto ``surface``, sized and coloured by ``params``."""

    def __init__(self, surface: pygame.Surface, params: PlayParams) -> None:
        """Keep the surface and load the fonts (``pygame.font`` is initialised here)."""
        pygame.font.init()
        self.surface = surface
        self.params = params
        self.font = pygame.font.Font(None, params.font_size)
        self.big_font = pygame.font.Font(None, int(params.font_size * 1.6))
        self.help_font = pygame.font.Font(None, params.help_font_size)

    def to_screen(self, x: float, y: float) -> tuple[int, int]:
        """Pixel of the world point ``(x, y)`` [m]: x to the right, y up."""
        p = self.params
        column = (x - p.view_centre_x) * p.pixels_per_metre + 0.5 * p.window_width
        row = 0.5 * p.world_height - y * p.pixels_per_metre
        return round(column), round(row)

    def draw(self, frame: PlayFrame) -> None:
        """Draw the top-down view, the heads-up display and, if on, the help."""
        session = frame.session
        self.surface.fill(self.params.background)
        self._draw_world(session)
        self._draw_hud(frame)
        if frame.show_help:
            self._draw_help()
        if session.attempt.over:
            self._draw_banner(session)
        elif frame.paused:
            self._banner("PAUSED - press P to start / resume", self.params.text)

    def _band(self, y_low: float, y_high: float, colour: Colour) -> None:
        _, top = self.to_screen(0.0, y_high)
        _, bottom = self.to_screen(0.0, y_low)
        pygame.draw.rect(self.surface, colour, (0, top, self.params.window_width, bottom - top))

    def _draw_world(self, session: PlaySession) -> None:
        p = self.params
        scenario = session.scenario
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

        world = session.attempt.env.world
        self._draw_plan(session)
        self._draw_vehicle(session, world.vehicle.x)
        self._draw_pedestrian(session, world.positions[0], world.velocities[0],
                              Zone(int(world.zones[0])))

    def _draw_plan(self, session: PlaySession) -> None:
        """The vehicle's tactical plan as the pedestrian received it (only while it is open)."""
        # the env's last step still observes every agent, so this exists once the episode is over
        observation = session.attempt.observations.get(PEDESTRIAN)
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
        front = session.attempt.env.world.vehicle.x + session.scenario.vehicle.half_length
        column, row = self.to_screen(front, 0.0)
        self.surface.blit(label, (column + 8, row + 6))

    def _draw_vehicle(self, session: PlaySession, x: float) -> None:
        p = self.params
        v = session.scenario.vehicle
        left, top = self.to_screen(x - v.half_length, v.half_width)
        right, bottom = self.to_screen(x + v.half_length, -v.half_width)
        body = pygame.Rect(left, top, right - left, bottom - top)
        records = session.attempt.records
        last = records[-1].vehicle if records else None
        pygame.draw.rect(self.surface, p.vehicle, body, border_radius=6)
        if last is not None and last.ehmi == Ehmi.READY:  # eHMI light bar on the front
            pygame.draw.rect(self.surface, p.ehmi_ready, (right - 8, top + 4, 5, bottom - top - 8))
        if last is not None and last.emergency_brake:
            pygame.draw.rect(self.surface, p.emergency, body, width=4, border_radius=6)
        speed = session.attempt.env.world.vehicle.speed
        self._text(f"{speed:.1f} m/s", (left + 6, top + 4), p.text)

    def _draw_pedestrian(self, session: PlaySession, position: np.ndarray, velocity: np.ndarray,
                         zone: Zone) -> None:
        p = self.params
        keys = session.pedestrian
        colour = p.pedestrian_colour(zone)
        for x, y in session.attempt.trail[-p.trail_steps:]:
            pygame.draw.circle(self.surface, p.dim_text, self.to_screen(x, y), 2)
        x, y = float(position[0]), float(position[1])
        centre = self.to_screen(x, y)
        radius = max(3, round(session.scenario.pedestrian.radius * p.pixels_per_metre))
        # the arrow shows the velocity the keys set (the one the next step walks with)
        vx, vy = (float(c) for c in keys.velocity)
        tip = self.to_screen(x + vx * p.arrow_time, y + vy * p.arrow_time)
        if tip != centre:
            pygame.draw.line(self.surface, p.text, centre, tip, 2)
            pygame.draw.circle(self.surface, p.text, tip, 4)
        pygame.draw.circle(self.surface, colour, centre, radius)
        pygame.draw.circle(self.surface, p.text, centre, radius, 1)
        label = f"you: I = {keys.intention:.2f} {keys.decision.name}"
        self._text(label, (centre[0] + radius + 6, centre[1] + 2), p.text)

    def _draw_hud(self, frame: PlayFrame) -> None:
        p = self.params
        session = frame.session
        top = p.world_height
        pygame.draw.rect(self.surface, p.panel, (0, top, p.window_width, p.window_height - top))
        line = p.font_size + 4
        world = session.attempt.env.world
        zone = Zone(int(world.zones[0]))
        last = session.attempt.records[-1] if session.attempt.records else None
        ttc = f"{float(last.ttc[0]):.2f} s" if last is not None else "-"
        clearance = f"{float(last.clearance[0]):.2f} m" if last is not None else "-"
        zone_name = {Zone.SAFE: "SAFE zone", Zone.NEAR: "NEAR zone", Zone.ROAD: "ROAD"}[zone]
        row = top + 8
        self._text(f"zone: {zone_name}", (12, row), p.pedestrian_colour(zone), big=True)
        self._text(f"t = {world.time:5.2f} s    TTC {ttc}    clearance {clearance}",
                   (260, row + 4), p.text)
        self._text(f"{session.scenario_name}, seed {session.seed}, "
                   f"controller {session.controller}, "
                   f"x{frame.speed_factor:g}, attempt {session.attempt.number}",
                   (p.window_width - 520, row + 4), p.dim_text)
        row += 2 * line
        columns = (12, 150, 560, 980)
        for column, title in zip(columns, ("level", "vehicle sends", "pedestrian sends (you)",
                                           "channel now"), strict=True):
            self._text(title, (column, row), p.dim_text)
        row += line
        for level in Level:
            is_open = session.scenario.gating.is_open(level, zone)
            vehicle_text, pedestrian_text = self._signals(session, level, last)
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
        self._text(f"you: position ({x:.2f}, {y:.2f}) m, speed {session.pedestrian.speed:.2f} "
                   f"m/s, heading {session.pedestrian.heading:g} deg", (560, row), p.text)
        row += line
        self._text("H: help   P: pause   R: restart   Esc/Q: quit", (12, row), p.dim_text)

    def _signals(
        self, session: PlaySession, level: Level, last: StepRecord | None
    ) -> tuple[str, str]:
        """What each side sends on ``level``: the vehicle's last step, the keys' current state."""
        keys = session.pedestrian
        # the vehicle's side reads as in the recording (the rows of the signal table)
        vehicle = (last.signals.text(Role.VEHICLE, level, last.vehicle.value, session.scenario)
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
            return vehicle, f"straight path of {session.scenario.plan_horizon} steps"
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

    def _draw_banner(self, session: PlaySession) -> None:
        metrics = session.attempt.env.episode_metrics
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
