"""Two vehicles in opposite lanes, pedestrians crossing both lanes from both sides."""

from __future__ import annotations

import math

from negotiation.paths import StraightPath
from negotiation.scenarios.base import InitialStateDistribution, Scenario
from negotiation.zones import ZoneGeometry

LANE_WIDTH = 3.0
"""[m] width of each lane: the paper's one-lane road, twice."""


def two_way() -> Scenario:
    """Two vehicles meet two SFM pedestrians at a crossing of a two-lane road.

    The road is two lanes of ``LANE_WIDTH`` around ``y = 0``: ``vehicle_0`` drives +x in
    the lane at ``y = -1.5 m`` from ``x = -12.5 m``, ``vehicle_1`` drives -x in the lane
    at ``y = +1.5 m`` from ``x = +12.5 m``; both reach the crossing at ``x = 0`` together.
    ``pedestrian_0`` starts below the road and ``pedestrian_1`` above it (the paper's
    3.5 m from the kerb, perturbed as in the paper), each crossing both lanes. Each
    pedestrian's zone gates its channels to both vehicles. Its set-up
    (``scenarios/setup.py``): SFM pedestrians, and the controllers' weights tuned on
    ``paper-sfm`` (the same pedestrians, one lane per vehicle).
    """
    half = 0.5 * LANE_WIDTH
    return Scenario(
        name="two-way",
        description=(
            "Two vehicles in opposite lanes (+x at y = -1.5 m, -x at y = +1.5 m) and two SFM "
            "pedestrians crossing both lanes from both sides."
        ),
        n_pedestrians=2,
        zones=ZoneGeometry(road_width=2.0 * LANE_WIDTH),
        paths=(
            StraightPath(origin=(0.0, -half), heading=0.0),
            StraightPath(origin=(0.0, half), heading=math.pi),
        ),
        initial=InitialStateDistribution(
            # distances from the road's centre: today's from the kerb plus one lane
            pedestrian_distance_mean=3.5 + half,
            pedestrian_distance_min=2.0 + half,
            opposite_side_share=0.5,
        ),
    )
