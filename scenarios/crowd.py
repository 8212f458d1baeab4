"""A crowd at the crossing: two opposing flows of SFM pedestrians."""

from __future__ import annotations

from negotiation.scenarios.base import InitialStateDistribution, Scenario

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
