"""Keys, window and colours of the play app, and its key map (no pygame: the session uses it).

The key steps go to the ``KeyboardPedestrian``; the window size, scale and colours to the
view (``negotiation.apps.play_view``); ``help_lines`` is the key map the view draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
from negotiation.validation import require_positive, require_rgb_fields
from negotiation.zones import Zone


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
