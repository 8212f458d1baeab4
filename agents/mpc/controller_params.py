"""The MPC controller's own choices: how observations become MPC inputs and plans signals.

Everything here is a controller-level option of ``MpcVehicle`` (``controller.py``), not a
parameter of the optimisation problem (``params.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from negotiation.validation import require_in_range, require_non_negative, require_positive


@dataclass(frozen=True, slots=True)
class MpcControllerParams:
    """How the controller turns observations into MPC inputs and plans into signals."""

    intention_lowering: bool = True  # paper eq. (7)-(8) in the near zone
    min_lowered_intention: float = 0.05  # [-] floor on I_ped in eq. (7)-(8): w3 stays > 0
    # [m] the floor on the lowered d_min of eq. (8) is half the vehicle's width plus the body
    # radius plus this margin (``MpcVehicle.lowered_distance_floor``), so a lowered plan never
    # grazes a pedestrian who walks on
    lowered_floor_margin: float = 0.2
    # [m/s] lowering applies only to a pedestrian who could still stand before the road edge
    # decelerating at ``pedestrian_stop_deceleration``, arriving no faster than this (the
    # paper lowers for any motion): a walker heading for the road is never lowered, whatever
    # intention it signals (motion beats the signal), unless the vehicle passes him first
    # (``pass_ahead_margin``)
    lowering_max_speed: float = 0.3
    pedestrian_stop_deceleration: float = 1.0  # [m/s^2] a pedestrian's plausible stop
    # [-] lowering also needs the belief's P(waiting) to reach this; a pedestrian lowered
    # on the last step stays lowered while it is at least ``waiting_release`` (hysteresis:
    # a plan that passes a waiting pedestrian does not lose its d_min halfway)
    waiting_belief: float = 0.5
    waiting_release: float = 0.3
    # [-] mixed: a pedestrian keeps its contingency branch constraint while P(non-reactive)
    # is at least this (the belief's floor is 0.02: below 0.1 the hypothesis is implausible)
    plausible_belief: float = 0.1
    interaction_range: float = 30.0  # [m] eHMI READY while a pedestrian is this close along x
    yield_speed_drop: float = 1.0  # [m/s] a plan that slows this much below v_now is a YIELD
    crossing_intention: float = 0.5  # [-] implicit MPC: intention above this means "will cross"
    # [m] a soft (slacked) solution may undercut d_min by this much and still be used
    max_soft_violation: float = 0.05
    # when the on-path check or the scenario's safety shield (``negotiation.shield``, which
    # the env applies next) rejects the planned command and neither needs an emergency stop,
    # execute the highest acceleration both accept (after it, full braking still stops
    # short: their own invariant), but at most the comfort bound (margin for a pedestrian
    # who speeds up), instead of full braking: |a_max| enters J one to one. False: the
    # on-path check brakes fully and the shield acts in the env
    least_braking_override: bool = False
    # [m/s^2] resolution of the search for that acceleration (bisection)
    override_resolution: float = 0.01
    # P(non-reactive) also counts as waiting (``MpcVehicle.waiting_probability``) for a
    # pedestrian whose constant-velocity path stays off the road until the vehicle has
    # passed: one standing at the kerb fits both hypotheses equally, so the belief splits
    # between them and neither reaches ``waiting_belief`` (a kerb deadlock). False: only
    # P(waiting) counts
    non_reactive_waiting: bool = False
    # once every pedestrian ahead is clear of the path band (|d| > W/2 + r + clear_margin)
    # and not walking back towards it (faster than clear_return_speed), raise a positive
    # command to the largest |acceleration| the vehicle has had this episode (at most its
    # a_max), if the on-path check and the shield accept it: |a_max| enters J once, so
    # after a yield the vehicle leaves briskly instead of lingering behind a walker who has
    # crossed. Never turns braking into acceleration. False: the MPC's command
    clear_acceleration: bool = False
    # [m] beyond the path band: a walker standing at the kerb (about 2 m from the path) or
    # one just across is not yet clear; he may dash or turn back (stress suite)
    clear_margin: float = 1.0
    clear_return_speed: float = 0.05  # [m/s] walking back towards the path at most this
    # [s] go first past a walker the vehicle clears in time: one outside the path band
    # (|y| > W/2 + r) walking towards it whose observed velocity, held, brings the body
    # into the band no sooner than this after the vehicle's rear, at its current speed,
    # has passed it, gets the lowered d_min and w3 of eq. (8) (``MpcVehicle.passes_first``)
    # instead of a stop before a walker the vehicle will have passed; the shield still
    # checks every step. It is part of the lowering: with ``intention_lowering`` off it does
    # nothing. inf: off, d_min holds for every walker heading for the road
    pass_ahead_margin: float = math.inf

    def __post_init__(self) -> None:
        for name in ("least_braking_override", "non_reactive_waiting", "clear_acceleration"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(
                    f"MpcControllerParams.{name} must be a bool, got {getattr(self, name)!r}"
                )
        require_positive(
            "MpcControllerParams.override_resolution", self.override_resolution, "m/s^2"
        )
        require_non_negative("MpcControllerParams.clear_margin", self.clear_margin, "m")
        if not (self.pass_ahead_margin >= 0.0):  # also rejects NaN; inf: off
            raise ValueError(
                "MpcControllerParams.pass_ahead_margin must be >= 0 s (inf: off), got "
                f"{self.pass_ahead_margin!r}"
            )
        require_non_negative(
            "MpcControllerParams.clear_return_speed", self.clear_return_speed, "m/s"
        )
        require_in_range(
            "MpcControllerParams.min_lowered_intention", self.min_lowered_intention, 0.0, 1.0,
            "-",
        )
        require_positive(
            "MpcControllerParams.lowered_floor_margin", self.lowered_floor_margin, "m"
        )
        if not self.lowering_max_speed > 0.0:
            raise ValueError(
                "MpcControllerParams.lowering_max_speed must be > 0 m/s (inf: any speed), got "
                f"{self.lowering_max_speed!r}"
            )
        require_in_range("MpcControllerParams.waiting_belief", self.waiting_belief, 0.0, 1.0, "-")
        require_in_range(
            "MpcControllerParams.waiting_release", self.waiting_release, 0.0,
            self.waiting_belief, "-",
        )
        require_positive(
            "MpcControllerParams.pedestrian_stop_deceleration", self.pedestrian_stop_deceleration,
            "m/s^2",
        )
        require_in_range(
            "MpcControllerParams.plausible_belief", self.plausible_belief, 0.0, 1.0, "-"
        )
        require_positive("MpcControllerParams.interaction_range", self.interaction_range, "m")
        require_positive("MpcControllerParams.yield_speed_drop", self.yield_speed_drop, "m/s")
        require_in_range(
            "MpcControllerParams.crossing_intention", self.crossing_intention, 0.0, 1.0, "-"
        )
        require_in_range(
            "MpcControllerParams.max_soft_violation", self.max_soft_violation, 0.0, 1.0, "m"
        )
