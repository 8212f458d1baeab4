"""How a recording looks: colours per agent and zone, the scene's framing, the default blueprint.

Every agent has one colour, used for its body, its plan and its series in every view;
vehicles and pedestrians draw from separate palettes, so names and colours do not depend on
there being one vehicle. The blueprint has one top-down view of the interaction area, one
time-series view per quantity (``series/<quantity>``, named with its unit) and one text panel
per level (``levels/<level>/**``: each line starts with the simulation time and the sender).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import rerun.blueprint as rrb
from rerun.blueprint.encodings import TimelineColumn

from negotiation.levels.signals import Level
from negotiation.validation import require_finite, require_ordered, require_positive

Rgba = tuple[int, int, int, int]

TIMELINE = "sim"

VEHICLE_PALETTE: tuple[Rgba, ...] = ((70, 140, 255, 255), (175, 120, 255, 255))
PEDESTRIAN_PALETTE: tuple[Rgba, ...] = (
    (255, 80, 80, 255), (255, 150, 230, 255), (80, 220, 230, 255), (255, 235, 90, 255),
    (160, 230, 90, 255), (255, 160, 60, 255),
)
ROAD_COLOUR: Rgba = (95, 95, 100, 150)
NEAR_COLOUR: Rgba = (230, 160, 40, 70)
SAFE_COLOUR: Rgba = (60, 170, 90, 60)
LABEL_COLOUR: Rgba = (230, 230, 230, 255)


def vehicle_colour(k: int) -> Rgba:
    """Colour of vehicle ``k`` (cycles through the vehicles' palette)."""
    return VEHICLE_PALETTE[k % len(VEHICLE_PALETTE)]


def pedestrian_colour(k: int) -> Rgba:
    """Colour of pedestrian ``k`` (cycles through the pedestrians' palette)."""
    return PEDESTRIAN_PALETTE[k % len(PEDESTRIAN_PALETTE)]


@dataclass(frozen=True, slots=True)
class SceneLayout:
    """Framing of the top-down view and the extent of the drawn zones.

    Attributes:
        frame_x_min: left edge of the framed interaction area [m] (the paper's vehicle
            starts at x = -12.5 m).
        frame_x_max: right edge of the framed area [m] (the pedestrians start near x = 0).
        frame_half_height: half the framed extent across the road [m]; the zones end at
            y = ±(road half width + near-zone depth + safe-zone depth).
        safe_zone_depth: depth of the drawn safe-zone strips beyond the near zone [m].
        label_x: where along x the zone labels sit [m] (left of the crossing, clear of it).
    """

    frame_x_min: float = -16.0
    frame_x_max: float = 10.0
    frame_half_height: float = 7.0
    safe_zone_depth: float = 3.0
    label_x: float = -10.0

    def __post_init__(self) -> None:
        require_finite("SceneLayout.frame_x_min", self.frame_x_min, "m")
        require_finite("SceneLayout.frame_x_max", self.frame_x_max, "m")
        require_ordered("SceneLayout.frame_x_min", self.frame_x_min,
                        "SceneLayout.frame_x_max", self.frame_x_max, "m")
        require_positive("SceneLayout.frame_half_height", self.frame_half_height, "m")
        require_positive("SceneLayout.safe_zone_depth", self.safe_zone_depth, "m")
        require_finite("SceneLayout.label_x", self.label_x, "m")


BELIEF_VIEW = ("belief", "1")
"""The view of the vehicle's belief (``Recorder.log_belief``; only controllers that keep one)."""
SERIES_VIEWS: tuple[tuple[str, str], ...] = (
    ("speed", "m/s"), ("acceleration", "m/s²"), ("ttc", "s"), ("clearance", "m"),
    ("intention", "1"), BELIEF_VIEW,
)
"""The default time-series views: quantity (entity ``series/<quantity>``) and unit."""


def default_blueprint(
    layout: SceneLayout | None = None, series: Sequence[tuple[str, str]] = SERIES_VIEWS
) -> rrb.Blueprint:
    """Top-down scene and time series on the left, one text panel per level on the right."""
    layout = layout or SceneLayout()
    scene = rrb.Spatial2DView(
        origin="world", name="top-down: x along the road [m], pedestrians cross along y",
        visual_bounds=rrb.VisualBounds2D(
            x_range=[layout.frame_x_min, layout.frame_x_max],
            y_range=[-layout.frame_half_height, layout.frame_half_height],
        ),
    )
    plots = [
        rrb.TimeSeriesView(origin=f"series/{quantity}", name=f"{quantity} [{unit}]")
        for quantity, unit in series
    ]
    # Only the body (sender in the text, level in the colour). Rerun 0.41 keeps its time
    # column at a minimal width and cuts the time to "+…"; a blueprint can show or hide a
    # column but not set its width, and hiding it also hides the time cursor's line, which
    # the viewer draws from that column. So the column stays and each line starts with the time.
    columns = rrb.TextLogColumns(timeline_columns=[TimelineColumn(TIMELINE, visible=True)],
                                 text_log_columns=["body"])
    levels = [
        rrb.TextLogView(origin=f"levels/{level.label}", name=f"{level.label} level",
                        columns=columns)
        for level in Level
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(scene, rrb.Grid(*plots, grid_columns=3), row_shares=[3, 2]),
            rrb.Vertical(*levels),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        collapse_panels=True,
    )
