"""What one MPC problem is built from: its parameters, the vehicle, the body, the step.

The MPC's limits and step are not parameters of their own: they are the scenario's
``VehicleParams`` and ``dt``, taken when the controller is built
(:meth:`ProblemSpec.for_scenario`). Values derived from them (``d_min``, the comfort
bound, the feasible initial speeds, the horizon's reach) are properties here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from negotiation.agents.mpc.params import MpcParams
from negotiation.dynamics import PedestrianParams, VehicleParams
from negotiation.validation import require_in_range, require_interval

if TYPE_CHECKING:
    from negotiation.scenarios.base import Scenario


@dataclass(frozen=True, slots=True)
class ProblemSpec:
    """The MPC's parameters with the vehicle and pedestrian it plans for and its step.

    Attributes:
        params: weights, horizon, pedestrian model and solver settings.
        vehicle: speed and acceleration limits (eq. 6d-6e) and the footprint.
        pedestrian: the body radius (``d_min`` is derived from it).
        dt: prediction step [s], the scenario's step.
    """

    params: MpcParams
    vehicle: VehicleParams
    pedestrian: PedestrianParams
    dt: float

    def __post_init__(self) -> None:
        if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float)):
            raise ValueError(f"ProblemSpec.dt={self.dt!r} must be a real number")
        require_interval("ProblemSpec.dt", self.dt, 0.0, 1.0, low_open=True, high_open=False)
        # the limits are the vehicle's; the MPC needs full braking to brake and a_max to drive
        require_interval("ProblemSpec.a_min (VehicleParams.min_acceleration)", self.a_min,
                         -15.0, 0.0, low_open=False, high_open=True)
        require_interval("ProblemSpec.a_max (VehicleParams.max_acceleration)", self.a_max,
                         0.0, 10.0, low_open=True, high_open=False)
        require_in_range("MpcParams.v_ref", self.params.v_ref, self.v_min, self.v_max, "m/s")

    @classmethod
    def for_scenario(cls, scenario: Scenario, params: MpcParams) -> ProblemSpec:
        """The problem of ``params`` with the scenario's vehicle, pedestrian body and step."""
        return cls(params, scenario.vehicle, scenario.pedestrian, scenario.dt)

    @property
    def horizon_steps(self) -> int:
        """N, the prediction steps [-]."""
        return self.params.horizon_steps

    @property
    def v_min(self) -> float:
        """Lowest speed of a plan [m/s] (eq. 6d)."""
        return self.vehicle.min_speed

    @property
    def v_max(self) -> float:
        """Highest speed of a plan [m/s] (eq. 6d)."""
        return self.vehicle.max_speed

    @property
    def a_min(self) -> float:
        """Full braking, the lowest input [m/s^2] (eq. 6e)."""
        return self.vehicle.min_acceleration

    @property
    def a_max(self) -> float:
        """Highest input [m/s^2] (eq. 6e)."""
        return self.vehicle.max_acceleration

    @property
    def d_min(self) -> float:
        """Minimum centre distance of eq. (6c) [m]: ``L/2 + r + d_min_margin`` unless set."""
        if self.params.d_min is not None:
            return self.params.d_min
        return self.vehicle.half_length + self.pedestrian.radius + self.params.d_min_margin

    @property
    def d_min_sq(self) -> float:
        """Squared minimum distance d_min^2 [m^2]."""
        return self.d_min * self.d_min

    @property
    def comfort_bound(self) -> float:
        """Lower input bound of a first solve, ``max(a_comfort, a_min)`` [m/s^2]."""
        return max(self.params.a_comfort, self.a_min)

    @property
    def horizon_s(self) -> float:
        """Prediction horizon length N * dt [s]."""
        return self.horizon_steps * self.dt

    @property
    def v_init_range(self) -> tuple[float, float]:
        """Initial speeds [m/s] for which the speed bounds at i = 1 are feasible."""
        return (self.v_min - self.dt * self.a_max, self.v_max - self.dt * self.a_min)

    def start_speed(self, speed: float) -> float:
        """``speed`` [m/s] clipped into ``v_init_range``: the speed a plan starts from."""
        lo, hi = self.v_init_range
        return min(max(speed, lo), hi)

    @property
    def max_reach_m(self) -> float:
        """Farthest a vehicle can travel in the horizon, v_max * N * dt [m]."""
        return self.v_max * self.horizon_s

    @property
    def slack_tolerance(self) -> float:
        """A plan whose largest slack exceeds this violates d_min [m^2]."""
        return 10.0 * self.params.tol_primal

