"""A crowd at the crossing: two opposing flows of SFM pedestrians."""

from __future__ import annotations

import dataclasses

from negotiation.scenarios.base import InitialStateDistribution, Scenario
from negotiation.scenarios.two_way import two_way

CROWD_SIZE = 50
"""[-] pedestrians of the ``crowd`` scenario."""


def crowd() -> Scenario:
    """50 pedestrians in two opposing flows crossing in front of one vehicle (set-up: SFM).

    Every second seat starts on the far side (``opposite_side_share`` 0.5); each flow
    queues up behind its first walker, 2.5 m per pedestrian (one walker about every 2 s),
    across a crossing about 2 m wide (x spread 1 m std); all intend to cross. The time
    limit is 60 s: the vehicle may have to wait for both flows.
    """
    return Scenario(
        name="crowd",
        description="50 SFM pedestrians in two opposing flows cross in front of the vehicle.",
        n_pedestrians=CROWD_SIZE,
        time_limit=60.0,
        initial=InitialStateDistribution(
            pedestrian_x_std=1.0,
            pedestrian_spacing=0.0,
            intent_probability=1.0,
            opposite_side_share=0.5,
            flow_depth_spacing=2.5,
        ),
    )


def crowd_two_way() -> Scenario:
    """The crowd of ``crowd`` on the two-lane road of ``two-way``, with its two vehicles.

    The two flows start at the crowd's distances from the kerb (one lane farther from the
    road's centre than in ``crowd``) and cross both lanes; ``vehicle_0`` drives +x in the
    lower lane, ``vehicle_1`` -x in the upper one.
    """
    road = two_way()
    initial = dataclasses.replace(
        crowd().initial,
        pedestrian_distance_mean=road.initial.pedestrian_distance_mean,
        pedestrian_distance_min=road.initial.pedestrian_distance_min,
    )
    return dataclasses.replace(
        crowd(), name="crowd-two-way",
        description="50 SFM pedestrians in two opposing flows cross a two-lane road in front of "
                    "two vehicles in opposite lanes.",
        zones=road.zones, paths=road.paths, initial=initial,
    )

