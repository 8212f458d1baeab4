"""Multi-state social force model (SFM) of pedestrians crossing in front of vehicles.

Forces follow Helbing & Molnár, "Social force model for pedestrian dynamics",
Phys. Rev. E 51, 4282 (1995); the crossing decision, the vehicle repulsion and
the destination force follow D. Yang, K. Redmill, Ü. Özgüner, "A Multi-State
Social Force Based Framework for Vehicle-Pedestrian Interactions in
Uncontrolled Pedestrian Crossing Scenarios", IEEE IV 2020, pp. 1807-1812
(public code: dongfang-steven-yang/vpi-crossing). This package is pure: it has
no dependency on the environment, never draws random numbers except from a
``numpy.random.Generator`` passed in, and never mutates its inputs.

Geometry (SI units throughout: m, s, m/s, m/s^2):

* Each vehicle drives along its own straight path (an origin and a unit
  heading, ``VehicleSnapshot``); its footprint is the rectangle
  ``[s_veh - L/2, s_veh + L/2] x [-W/2, W/2]`` in the path's coordinates
  ``(s, d)``. Gaps, passing and the vehicle repulsion are computed per vehicle
  in that frame; a pedestrian starts crossing only when every vehicle lets it
  go, and hurries for the most urgent one. The default path is today's scene:
  along +x on ``y = 0``.
* The road is ``|y| <= road_width / 2``, the near zone the band of depth
  ``near_zone_depth`` beside it, the safe zone beyond.
* A pedestrian crosses towards its goal on the far side of the road. The
  crossing direction is ``+y`` if the goal's ``y >= 0`` (the usual case:
  start at negative ``y``), else ``-y``.

Crossing states (Yang et al. 2020, Sec. III):

* ``APPROACH``: walk to the waiting point at the kerb, ``kerb_offset`` before
  the road edge, at the goal's ``x``; reached within ``arrival_tolerance``.
* ``WAIT``: stand at the waiting point. With crossing intent, go to ``CROSS``
  when the vehicle's time gap exceeds the pedestrian's threshold or the vehicle
  has passed, and the vehicle does not block the way. Without intent the
  pedestrian waits in the near zone forever (the paper's deadlock case).
* ``CROSS``: walk to the goal; hurry when the vehicle would arrive before the
  lane is cleared (Yang's TTC rule). Go to ``FINISH`` once the body has cleared
  the far edge of the road.
* ``FINISH``: walk on to the goal.

Choices beyond the sources (see ``SocialForceParams`` for every number):

* The vehicle repels in every state (Yang's code only while crossing); at the
  kerb it merely nudges a waiting pedestrian by a few centimetres.
* The field of view weights pedestrian-pedestrian forces only and is judged
  on the direction to the other pedestrian (Helbing's test uses the force
  direction; the two coincide for the circular potential).
* Exactly degenerate pairs (on top of each other, or on the other's step
  segment of the elliptical potential) get a finite force along a safe
  direction, so no input yields NaN or inf.

One step (``sfm_step``) first updates the crossing states from the current
positions and vehicle, then computes the accelerations with the new states and
integrates with semi-implicit Euler: ``v' = v + a dt``, ``x' = x + v' dt``, with
``|a| <= a_max`` and ``|v'| <= v_max``.
"""

from __future__ import annotations

from negotiation.agents.social_force.decisions import update_states
from negotiation.agents.social_force.forces import (
    destinations,
    pedestrian_repulsion,
    social_forces,
    vehicle_repulsion,
)
from negotiation.agents.social_force.params import SocialForceParams
from negotiation.agents.social_force.population import initial_state, sample_pedestrians
from negotiation.agents.social_force.state import (
    CrossingState,
    SfmState,
    Vehicles,
    VehicleSnapshot,
    vehicle_rows,
)
from negotiation.agents.social_force.stepping import predict_positions, sfm_step, vectorised_step

__all__ = [
    "CrossingState",
    "SfmState",
    "SocialForceParams",
    "VehicleSnapshot",
    "Vehicles",
    "destinations",
    "initial_state",
    "pedestrian_repulsion",
    "predict_positions",
    "sample_pedestrians",
    "sfm_step",
    "social_forces",
    "update_states",
    "vectorised_step",
    "vehicle_repulsion",
    "vehicle_rows",
]
