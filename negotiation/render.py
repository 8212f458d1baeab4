"""Top-down image of the crossing for ``render_mode="rgb_array"`` and ``"human"``.

Drawn in numpy on an ``(H, W, 3)`` ``uint8`` array: the safe and near zones and
the road as bands around the zone map's centreline, every vehicle as its footprint along
its path (red rim while it brakes in an emergency) with its tactical plan as dots along
its path, the pedestrians as
discs coloured by zone with a line showing where their velocity takes them in
``arrow_time``. ``"human"`` shows the same image in a pygame window.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from negotiation.paths import StraightPath
from negotiation.scenarios.base import Scenario
from negotiation.validation import require_ordered, require_positive, require_rgb_fields
from negotiation.world import WorldState
from negotiation.zones import Zone

Colour = tuple[int, int, int]
Image = NDArray[np.uint8]

# The palette shared by the rendered image and the play window: zones, vehicle, plan and
# pedestrians (by zone) look the same in both.
SAFE_ZONE: Colour = (52, 92, 62)
NEAR_ZONE: Colour = (150, 118, 46)
ROAD: Colour = (84, 84, 88)
LANE_MARKING: Colour = (225, 225, 225)
VEHICLE: Colour = (40, 110, 220)
EMERGENCY: Colour = (235, 40, 40)
PLAN: Colour = (130, 200, 255)
PEDESTRIAN_ROAD: Colour = (230, 60, 60)
PEDESTRIAN_NEAR: Colour = (245, 165, 40)
PEDESTRIAN_SAFE: Colour = (90, 210, 110)


@dataclass(frozen=True, slots=True)
class RenderParams:
    """View, scale and colours of the top-down image."""

    pixels_per_metre: float = 20.0  # [px/m]
    x_min: float = -16.0  # [m] left edge of the view (the vehicle starts at -12.5 m)
    x_max: float = 16.0  # [m] right edge
    y_min: float = -7.0  # [m] bottom edge (pedestrians start at about -3.5 m)
    y_max: float = 7.0  # [m] top edge
    arrow_time: float = 1.0  # [s] the velocity line ends where the pedestrian is after this
    safe_zone: Colour = SAFE_ZONE
    near_zone: Colour = NEAR_ZONE
    road: Colour = ROAD
    lane_marking: Colour = LANE_MARKING
    vehicle: Colour = VEHICLE
    emergency: Colour = EMERGENCY
    plan: Colour = PLAN
    pedestrian_road: Colour = PEDESTRIAN_ROAD
    pedestrian_near: Colour = PEDESTRIAN_NEAR
    pedestrian_safe: Colour = PEDESTRIAN_SAFE
    arrow: Colour = (235, 235, 235)

    def __post_init__(self) -> None:
        require_positive("RenderParams.pixels_per_metre", self.pixels_per_metre, "px/m")
        require_ordered("RenderParams.x_min", self.x_min, "RenderParams.x_max", self.x_max, "m")
        require_ordered("RenderParams.y_min", self.y_min, "RenderParams.y_max", self.y_max, "m")
        require_positive("RenderParams.arrow_time", self.arrow_time, "s")
        require_rgb_fields(self)

    @property
    def size(self) -> tuple[int, int]:
        """Image height and width [px]."""
        return (
            max(1, round((self.y_max - self.y_min) * self.pixels_per_metre)),
            max(1, round((self.x_max - self.x_min) * self.pixels_per_metre)),
        )

    def pedestrian_colour(self, zone: int) -> Colour:
        """Colour of a pedestrian standing in ``zone``."""
        if zone == Zone.ROAD:
            return self.pedestrian_road
        return self.pedestrian_near if zone == Zone.NEAR else self.pedestrian_safe


class _Canvas:
    """An image with world coordinates: x to the right, y up, in metres."""

    def __init__(self, params: RenderParams) -> None:
        self.params = params
        self.image: Image = np.zeros((*params.size, 3), dtype=np.uint8)
        rows, columns = params.size
        # world coordinates of the pixel centres
        self.xs = params.x_min + (np.arange(columns) + 0.5) / params.pixels_per_metre
        self.ys = params.y_max - (np.arange(rows) + 0.5) / params.pixels_per_metre

    def band(self, y_low: float, y_high: float, colour: Colour) -> None:
        """Fill the rows with ``y_low <= y <= y_high`` [m]."""
        self.image[(self.ys >= y_low) & (self.ys <= y_high)] = colour

    def rectangle(self, x_low: float, x_high: float, y_low: float, y_high: float,
                  colour: Colour) -> None:
        """Fill an axis-aligned rectangle [m]."""
        rows = (self.ys >= y_low) & (self.ys <= y_high)
        columns = (self.xs >= x_low) & (self.xs <= x_high)
        self.image[np.ix_(rows, columns)] = colour

    def strip(self, path: StraightPath, s_low: float, s_high: float, d_low: float,
              d_high: float, colour: Colour) -> None:
        """Fill the rectangle ``s_low <= s <= s_high``, ``d_low <= d <= d_high`` of ``path``."""
        if path.is_identity:
            self.rectangle(s_low, s_high, d_low, d_high, colour)
            return
        grid = np.stack(np.meshgrid(self.xs, self.ys), axis=-1)  # (rows, columns, 2)
        local = path.local_coordinates(grid)
        inside = ((local[..., 0] >= s_low) & (local[..., 0] <= s_high)
                  & (local[..., 1] >= d_low) & (local[..., 1] <= d_high))
        self.image[inside] = colour

    def disc(self, x: float, y: float, radius: float, colour: Colour) -> None:
        """Fill a disc of ``radius`` [m] (at least one pixel) around ``(x, y)`` [m]."""
        radius = max(radius, 0.5 / self.params.pixels_per_metre)
        rows = np.flatnonzero(np.abs(self.ys - y) <= radius)
        columns = np.flatnonzero(np.abs(self.xs - x) <= radius)
        if rows.size == 0 or columns.size == 0:
            return
        inside = (
            (self.xs[columns][None, :] - x) ** 2 + (self.ys[rows][:, None] - y) ** 2
            <= radius * radius
        )
        patch = self.image[rows[0] : rows[-1] + 1, columns[0] : columns[-1] + 1]
        patch[inside] = colour

    def segment(self, start: tuple[float, float], end: tuple[float, float],
                colour: Colour) -> None:
        """A one-pixel line from ``start`` to ``end`` [m]."""
        length = math.hypot(end[0] - start[0], end[1] - start[1])
        samples = max(2, math.ceil(2.0 * length * self.params.pixels_per_metre))
        t = np.linspace(0.0, 1.0, samples)
        p = self.params
        columns = np.floor((start[0] + t * (end[0] - start[0]) - p.x_min) * p.pixels_per_metre)
        rows = np.floor((p.y_max - (start[1] + t * (end[1] - start[1]))) * p.pixels_per_metre)
        height, width = p.size
        keep = (columns >= 0) & (columns < width) & (rows >= 0) & (rows < height)
        self.image[rows[keep].astype(np.intp), columns[keep].astype(np.intp)] = colour


class SceneRenderer:
    """Draws top-down images of one scenario; the static road and zones are drawn once."""

    def __init__(self, scenario: Scenario, params: RenderParams) -> None:
        self.scenario = scenario
        self.params = params
        canvas = _Canvas(params)
        zones = scenario.zones
        centre = zones.centreline
        half, edge = zones.road_half_width, zones.near_zone_edge
        canvas.image[:] = params.safe_zone
        if centre.is_identity:
            canvas.band(-edge, edge, params.near_zone)
            canvas.band(-half, half, params.road)
        else:  # a road in another place or direction: long strips across the view
            reach = math.hypot(params.x_max - params.x_min, params.y_max - params.y_min)
            reach += math.hypot(*centre.origin)
            canvas.strip(centre, -reach, reach, -edge, edge, params.near_zone)
            canvas.strip(centre, -reach, reach, -half, half, params.road)
        # the view's extent along the centreline, for the markings
        corners = centre.local_coordinates(np.array(
            [[params.x_min, params.y_min], [params.x_min, params.y_max],
             [params.x_max, params.y_min], [params.x_max, params.y_max]]))
        s_min, s_max = float(corners[:, 0].min()), float(corners[:, 0].max())
        for sign in (-1.0, 1.0):  # kerbs
            canvas.segment(_on(centre, s_min, sign * half), _on(centre, s_max, sign * half),
                           params.lane_marking)
        for s in np.arange(math.floor(s_min), s_max, 2.0):  # dashed centre line
            canvas.segment(_on(centre, float(s), 0.0), _on(centre, float(s) + 1.0, 0.0),
                           params.lane_marking)
        self._background = canvas.image
        self._canvas = canvas

    def draw(
        self, world: WorldState, plans: Sequence[NDArray[np.float64]],
        emergency_brakes: Sequence[bool],
    ) -> Image:
        """The top-down image of ``world``.

        Args:
            world: what to draw.
            plans: per vehicle, ``(L, 2)`` rows ``(s [m], v [m/s])`` of its last tactical
                plan along its path (``L`` = its ``plan_length``, 0 rows when it sent none).
            emergency_brakes: per vehicle, whether its last command was an emergency stop.

        Returns:
            a new ``(H, W, 3)`` ``uint8`` RGB image, ``(H, W)`` from ``params.size``.

        """
        params = self.params
        canvas = self._canvas
        canvas.image = self._background.copy()
        vehicle = self.scenario.vehicle
        half_length, half_width = vehicle.half_length, vehicle.half_width
        rim = 2.0 / params.pixels_per_metre
        for path, x, plan, emergency_brake in zip(
            self.scenario.paths, world.vehicles[:, 0].tolist(), plans, emergency_brakes,
            strict=True,
        ):
            canvas.strip(path, x - half_length, x + half_length, -half_width, half_width,
                         params.emergency if emergency_brake else params.vehicle)
            if emergency_brake:
                canvas.strip(path, x - half_length + rim, x + half_length - rim,
                             -half_width + rim, half_width - rim, params.vehicle)
            for plan_s in plan[:, 0].tolist():
                plan_x, plan_y = path.position(plan_s)
                canvas.disc(plan_x, plan_y, 1.5 / params.pixels_per_metre, params.plan)
        radius = self.scenario.pedestrian.radius
        for (px, py), (vx, vy), zone in zip(
            world.positions.tolist(), world.velocities.tolist(), world.zones.tolist(),
            strict=True,
        ):
            tip = (px + vx * params.arrow_time, py + vy * params.arrow_time)
            canvas.segment((px, py), tip, params.arrow)
            canvas.disc(px, py, radius, params.pedestrian_colour(zone))
        return canvas.image


def _on(path: StraightPath, s: float, d: float) -> tuple[float, float]:
    """World point [m] at ``s`` along ``path`` and ``d`` to its left [m]."""
    x, y = path.world_coordinates(np.array([[s, d]]))[0].tolist()
    return x, y


class HumanWindow:
    """A pygame window that shows rendered images at ``fps`` frames per second."""

    def __init__(self, fps: float, caption: str) -> None:
        require_positive("HumanWindow.fps", fps, "1/s")
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on stdout
        import pygame  # a display is needed only in this mode

        self._pygame = pygame
        self.fps = fps
        self.caption = caption
        self._screen: Any = None
        self._clock: Any = None

    def show(self, image: Image) -> None:
        """Show ``image`` (``(H, W, 3)`` ``uint8``), at most ``fps`` times per second."""
        pygame = self._pygame
        if self._screen is None:
            pygame.display.init()
            pygame.display.set_caption(self.caption)
            self._screen = pygame.display.set_mode((image.shape[1], image.shape[0]))
            self._clock = pygame.time.Clock()
        pygame.event.pump()  # keep the window responsive
        pygame.surfarray.blit_array(self._screen, image.swapaxes(0, 1))
        pygame.display.flip()
        self._clock.tick(self.fps)

    def close(self) -> None:
        """Close the window (a no-op when none was opened)."""
        if self._screen is not None:
            self._pygame.display.quit()
            self._screen = None
