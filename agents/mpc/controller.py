"""Vehicle controllers around the MPC problems: explicit, implicit, and their mixed variants.

Each step: read the vehicle and pedestrian states and the intentions received on
the cooperation level; update the belief over each pedestrian's behaviour
(``negotiation.agents.belief``: interactive, non-reactive, waiting) from the
observed velocities; apply intention lowering (paper eq. (7)-(8)) only to a
pedestrian in the near zone whom the belief holds to be waiting and who does not
walk towards the road; for the implicit MPC predict the pedestrians with the
social force model (eq. (9)); in the mixed variant keep a contingency branch
against the constant-velocity prediction of every pedestrian whose non-reactive
hypothesis is still plausible, weighted by its belief; solve; check the status. A failed solve, or a
soft (slacked) one that undercuts ``d_min``, counts as a failure: the previous
plan is shifted one step; if there is none, the vehicle brakes. The
operational safety layer (``negotiation.agents.safety``) may still override the
first input. Every level is signalled: eHMI READY while a pedestrian is within
range, YIELD or GO derived from the plan, the plan itself, the command.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from negotiation.agents.belief import (
    HYPOTHESES,
    INTERACTIVE,
    NON_REACTIVE,
    WAITING,
    BeliefParams,
    PedestrianBelief,
)
from negotiation.agents.crossing_sides import StartSides
from negotiation.agents.mpc.backend import BackendFactory
from negotiation.agents.mpc.controller_params import MpcControllerParams
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.problem import MpcProblem
from negotiation.agents.mpc.reference import IpoptBackend
from negotiation.agents.mpc.relevance import Relevance, RelevanceParams
from negotiation.agents.mpc.solution import MpcSolution, PedestrianInputs, shifted
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.agents.mpc.sqp import SqpBackend
from negotiation.agents.protocol import Action
from negotiation.agents.safety import SafetyParams, check_command
from negotiation.agents.sfm_pedestrian import synced_params
from negotiation.agents.social_force import (
    SocialForceParams,
    VehicleSnapshot,
    initial_state,
    predict_positions,
)
from negotiation.agents.vehicle_signals import constant_acceleration_plan, signalled_action
from negotiation.road_frame import RoadFrame, road_of
from negotiation.scenarios.base import Scenario
from negotiation.shield import ShieldReason, entry_time, geometry, shield_command
from negotiation.zones import Zone

KINDS = ("explicit", "implicit")
SOLVERS: dict[str, BackendFactory] = {"fast": SqpBackend, "reference": IpoptBackend}
"""Solver name -> the backend of the MPC problem."""


class MpcVehicle:
    """The explicit- or implicit-pedestrian MPC as an agent."""

    def __init__(
        self,
        scenario: Scenario,
        kind: str,
        *,
        mixed: bool = False,
        params: MpcParams | None = None,
        controller: MpcControllerParams | None = None,
        safety: SafetyParams | None = None,
        prediction: SocialForceParams | None = None,
        solver: str | BackendFactory = "fast",
        belief: BeliefParams | None = None,
        relevance: RelevanceParams | None = None,
        road: RoadFrame | None = None,
    ) -> None:
        """Build the MPC's problems once for the scenario's number of pedestrians.

        Args:
            scenario: the running scenario.
            kind: ``"explicit"`` (sigmoid-of-TTC pedestrian model inside the MPC) or
                ``"implicit"`` (social-force prediction as parameters).
            mixed: also keep the distance against a constant-speed prediction.
            params: MPC parameters (default: ``MpcParams()``; limits and step: the scenario).
            controller: observation and signalling choices.
            safety: margins of the operational safety layer.
            prediction: SFM parameters of the implicit MPC's pedestrian prediction.
            solver: ``"fast"`` (SQP, built once, warm-started), ``"reference"`` (the same
                problem solved by Ipopt, for the benchmark) or a backend factory (tests).
            belief: noise model and priors of the behaviour belief.
            relevance: how many pedestrians the problem holds (``agents/mpc/relevance.py``:
                each step only those that can reach the vehicle within the horizon).
            road: the road's centreline in this vehicle's path frame (kerbs, waiting
                points and the SFM prediction's road are measured from it); ``None``:
                the scenario's only vehicle's (``negotiation.road_frame.road_of``).
        """
        if kind not in KINDS:
            raise ValueError(f"MPC kind must be one of {KINDS}, got {kind!r}")
        self.scenario = scenario
        self.road = road or road_of(scenario)
        self.kind = kind
        self.params = params or MpcParams()
        self.spec = ProblemSpec.for_scenario(scenario, self.params)
        self.controller = controller or MpcControllerParams()
        self.safety = safety or SafetyParams()
        if self.params.band_stop and (
                self.params.band_lateral_margin < self.safety.lateral_margin
                or self.params.band_stop_margin < self.safety.stopping_margin):
            raise ValueError(
                "MpcParams.band_lateral_margin and band_stop_margin "
                f"({self.params.band_lateral_margin!r}, {self.params.band_stop_margin!r} m) "
                "must be at least the on-path check's SafetyParams.lateral_margin and "
                f"stopping_margin ({self.safety.lateral_margin!r}, "
                f"{self.safety.stopping_margin!r} m): a plan keeping narrower rows is "
                "overridden by the check"
            )
        self.prediction = synced_params(prediction or SocialForceParams(), scenario)
        if isinstance(solver, str):
            if solver not in SOLVERS:
                raise ValueError(f"MPC solver must be one of {tuple(SOLVERS)}, got {solver!r}")
            backend = SOLVERS[solver]
        else:
            backend = solver
        self.relevance = Relevance(
            scenario.n_pedestrians, self.spec, scenario.pedestrian.max_speed, relevance
        )
        # one problem per block count, all built here (a build takes seconds, a step 0.1 s)
        self.problems = {
            blocks: MpcProblem(self.spec, kind, blocks, mixed=mixed, backend=backend)
            for blocks in self.relevance.block_counts
        }
        self.problem = self.problems[self.relevance.slots]  # the default (smallest) problem
        # [m] floor on the lowered d_min of eq. (8): W/2 + (r + margin)
        self.lowered_distance_floor = scenario.vehicle.half_width + (
            scenario.pedestrian.radius + self.controller.lowered_floor_margin)
        self.solve_times: list[float] = []
        self.fallbacks = 0
        self.overrides = 0
        self.last_solution: MpcSolution | None = None
        self.last_inputs: PedestrianInputs | None = None  # what the last solve was given
        self._plan: MpcSolution | None = None
        noise = scenario.observation_noise.velocity_std
        belief = belief or BeliefParams()
        belief = dataclasses.replace(belief, observation_std=max(belief.observation_std, noise))
        self.belief_params = belief  # what the belief runs with (the sensor's noise included)
        self._interactive_path: NDArray[np.float64] | None = None
        self._pass_steps = np.zeros(scenario.n_pedestrians)
        self._observed = np.zeros((scenario.n_pedestrians, 4))  # (x, y, vx, vy) [m, m/s]
        self._shield_geometry = geometry(scenario, scenario.shield)
        self._lowered = np.zeros(scenario.n_pedestrians, dtype=bool)  # lowered on the last step
        self._peak_acceleration = 0.0  # [m/s^2] largest |acceleration| seen this episode
        self._sides = StartSides()  # heading of a walker from either side of the path
        self._belief = PedestrianBelief(
            scenario.n_pedestrians, scenario.dt, belief, stop_line=self.prediction.wait_distance
        )

    @property
    def belief(self) -> tuple[tuple[str, ...], NDArray[np.float64]]:
        """The current belief: hypothesis names and read-only ``(N, 3)`` probabilities."""
        return HYPOTHESES, self._belief.probabilities

    def reset(self, seed: int | None = None) -> None:
        """Forget plans, warm starts and counters."""
        for problem in self.problems.values():
            problem.reset()
        self.relevance.reset()
        self.fallbacks = 0
        self.overrides = 0
        self.last_solution = None
        self.last_inputs = None
        self._plan = None
        self.solve_times = []
        self._belief.reset()
        self._sides.reset()
        self._lowered[:] = False
        self._peak_acceleration = 0.0

    # -- inputs -----------------------------------------------------------------------

    def lowered(
        self, zones: NDArray[np.int64], intention: NDArray[np.float64],
        pedestrians: NDArray[np.float64], belief: NDArray[np.float64] | None = None,
        passed_first: NDArray[np.bool_] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``w3`` scale and ``d_min`` [m] per pedestrian after eq. (7)-(8).

        Lowered are the pedestrians in the near zone who wait: decelerating at
        ``pedestrian_stop_deceleration`` they would reach the road edge no faster than
        ``lowering_max_speed``, and the belief ``(N, 3)`` (if given) puts at least
        ``waiting_belief`` on the waiting hypothesis. Pedestrians in ``passed_first``
        (``passes_first``) are lowered as far as eq. (8) goes, whatever their zone and
        intention: the vehicle is past them before they reach its path.
        """
        n = zones.shape[0]
        c = self.controller
        if not c.intention_lowering:
            return np.ones(n), np.full(n, self.spec.d_min)
        factor = np.maximum(intention, c.min_lowered_intention)
        gap, towards_road = self.road_approach(pedestrians)
        gap = np.maximum(gap, 0.0)
        can_stop = np.sqrt(c.lowering_max_speed**2 + 2.0 * c.pedestrian_stop_deceleration * gap)
        waiting = (zones == Zone.NEAR) & (towards_road <= can_stop)
        if belief is not None:
            p_wait = self.waiting_probability(belief)
            threshold = np.where(self._lowered, c.waiting_release, c.waiting_belief)
            waiting &= p_wait >= threshold
            self._lowered = waiting
            # motion beats the signal: the intention of eq. (7)-(8) is capped by the belief
            # that the pedestrian keeps waiting (1 - P(waiting))
            factor = np.maximum(np.minimum(factor, 1.0 - p_wait), c.min_lowered_intention)
        if passed_first is not None:
            factor = np.where(passed_first & ~waiting, c.min_lowered_intention, factor)
            waiting = waiting | passed_first
        scale = np.where(waiting, factor, 1.0)
        floor = min(self.lowered_distance_floor, self.spec.d_min)
        return scale, np.maximum(self.spec.d_min * scale, floor)

    def pass_steps(
        self, x: float, speed: float, pedestrians: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``(N,)`` steps until the vehicle's rear, at ``speed``, has passed each pedestrian.

        ``x`` [m] and ``speed`` [m/s] are the vehicle's; ``pedestrians`` are ``(N, 4)`` rows
        ``(x, y, vx, vy)`` in its path frame. 0 for a pedestrian already behind the rear.
        """
        behind = pedestrians[:, 0] + self.scenario.pedestrian.radius - x + (
            self.scenario.vehicle.half_length)
        return np.ceil(np.maximum(behind, 0.0) / max(speed, 0.1) / self.spec.dt)

    def passes_first(
        self, pedestrians: NDArray[np.float64], pass_steps: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """``(N,)`` walkers the vehicle passes before they reach its path band.

        A walker outside the band ``|y| <= W/2 + r`` walking towards it whose observed
        velocity, held, brings the body into the band (``negotiation.shield.entry_time``)
        no sooner than ``pass_ahead_margin`` after the vehicle's rear has passed it, in
        ``pass_steps`` (``pass_steps``, at the current speed).
        """
        margin = self.controller.pass_ahead_margin
        if math.isinf(margin):
            return np.zeros(pedestrians.shape[0], dtype=bool)
        band = self.scenario.vehicle.half_width + self.scenario.pedestrian.radius
        entry = np.array([entry_time(y, vy, band) for y, vy in pedestrians[:, [1, 3]].tolist()])
        coming = (entry > 0.0) & np.isfinite(entry)  # outside the band, walking towards it
        return coming & (pass_steps > 0) & (entry >= pass_steps * self.spec.dt + margin)

    def road_approach(
        self, pedestrians: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(N,)`` gap to the road's edge [m] (negative on the road) and speed towards it [m/s].

        ``pedestrians`` are ``(N, 4)`` rows ``(x, y, vx, vy)`` in the vehicle's path frame;
        both are measured from the road's centreline.
        """
        lateral = self.road.lateral(pedestrians[:, 1])  # [m] from the road's centreline
        gap = np.abs(lateral) - self.scenario.zones.road_half_width
        return gap, -np.sign(lateral) * pedestrians[:, 3]

    def waiting_probability(self, belief: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(N,)`` belief that each pedestrian stays off the road for now.

        P(waiting), plus P(interactive) where the interactive model's own prediction
        (the implicit MPC's social-force path) keeps the pedestrian off the road until
        the vehicle, at its current speed, has passed it, plus (``non_reactive_waiting``)
        P(non-reactive) where the constant-velocity path does.
        """
        p_wait = belief[:, WAITING].copy()
        if self.controller.non_reactive_waiting:
            gap, towards_road = self.road_approach(self._observed)
            reach = np.where(towards_road > 0.0, gap / np.maximum(towards_road, 1e-9), np.inf)
            stays_off = (gap > 0.0) & (reach > self._pass_steps * self.spec.dt)
            p_wait += np.where(stays_off, belief[:, NON_REACTIVE], 0.0)
        path = self._interactive_path
        if path is not None:
            steps = np.arange(path.shape[1])[None, :]
            lateral = self.road.lateral(path[:, :, 1])  # [m] from the road's centreline
            on_road = np.abs(lateral) < self.scenario.zones.road_half_width
            off_road = ~(on_road & (steps <= self._pass_steps[:, None])).any(axis=1)
            p_wait += np.where(off_road, belief[:, INTERACTIVE], 0.0)
        return p_wait

    def sfm_prediction(
        self, x: float, speed: float, pedestrians: NDArray[np.float64],
        intention: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Social-force prediction ``(N, H+1, 2)`` [m], the vehicle keeping its speed (eq. 9).

        The vehicle does not know the pedestrians' goals or gap thresholds: it
        assumes each walks straight across at the model's mean desired speed,
        accepts the mean gap, and intends to cross if its intention exceeds
        ``crossing_intention``. The model's road is centred on its ``y = 0``: it runs with
        ``d`` measured from the road's centreline (the vehicle's path ``road.offset`` to
        the side of it) and its prediction is returned in the vehicle's path frame.
        """
        p = self.prediction
        n = pedestrians.shape[0]
        walkers = self.road.to_road(pedestrians)
        far_side = p.road_half_width + self.scenario.zones.near_zone_depth
        heading = self._sides.crossing_heading(walkers)
        goals = np.column_stack([walkers[:, 0], heading * far_side])
        state = initial_state(
            walkers[:, 0:2], goals, intention > self.controller.crossing_intention,
            np.full(n, p.desired_speed_mean), np.full(n, p.gap_mean), p,
            velocities=walkers[:, 2:4],
        )
        v = self.scenario.vehicle
        vehicle = VehicleSnapshot(x=x, v=speed, length=v.length, width=v.width,
                                  origin=(0.0, 0.0 - self.road.offset))
        path = predict_positions(state, vehicle, p, self.spec.dt, self.params.horizon_steps)
        return self.road.to_path(np.ascontiguousarray(np.swapaxes(path, 0, 1)))

    def interactive_velocity(
        self, x: float, speed: float, pedestrians: NDArray[np.float64],
        predicted: NDArray[np.float64] | None,
    ) -> NDArray[np.float64]:
        """``(N, 2)`` velocity [m/s] the MPC's own pedestrian model predicts for the next step.

        Implicit: the first step of the social-force prediction; explicit: the sigmoid
        of eq. (1)-(2) with the vehicle keeping its speed (``vx`` kept).
        """
        if predicted is not None:
            return (predicted[:, 1, :] - predicted[:, 0, :]) / self.spec.dt
        prm = self.params
        heading = self._sides.crossing_heading(pedestrians)  # the sigmoid is in heading coords
        ttc = (pedestrians[:, 0] - x) / math.hypot(speed, prm.ttc_speed_eps) + (
            heading * pedestrians[:, 1] / prm.ped_v_ref
        )
        vy = prm.ped_v_ref / (1.0 + np.exp(-(ttc - prm.ped_character)))
        return np.column_stack([pedestrians[:, 2], heading * vy])

    def inputs(self, observation: Mapping[str, Any]) -> PedestrianInputs:
        """The MPC's pedestrian inputs for this observation (updates the belief)."""
        x, speed, _ = observation["vehicle"].tolist()
        pedestrians = observation["pedestrians"]
        intention = observation["intention"]
        predicted = (
            self.sfm_prediction(x, speed, pedestrians, intention)
            if self.kind == "implicit" else None
        )
        self._interactive_path = predicted
        self._observed = pedestrians
        self._pass_steps = self.pass_steps(x, speed, pedestrians)
        belief = self._belief.update(
            self.road.to_road(pedestrians[:, 0:2]), pedestrians[:, 2:4], intention,
            self.interactive_velocity(x, speed, pedestrians, predicted),
            observation.get("decision"),
        )
        scale, d_min = self.lowered(
            observation["zones"], intention, pedestrians, belief,
            self.passes_first(pedestrians, self._pass_steps),
        )
        contingency: dict[str, Any] = {}
        if self.problem.mixed:
            p_nr = belief[:, NON_REACTIVE]
            plausible = p_nr >= self.controller.plausible_belief
            contingency = {
                "d_min_contingency": np.where(plausible, d_min, 0.0),
                "contingency_weight": float(p_nr[plausible].max()) if plausible.any() else 0.0,
            }

        every = PedestrianInputs(
            x=pedestrians[:, 0], y=pedestrians[:, 1], vy=pedestrians[:, 3],
            vx=pedestrians[:, 2], w3_scale=scale, d_min=d_min, predicted=predicted,
            heading=self._sides.crossing_heading(pedestrians), **contingency,
        )
        return self.relevance.pick(every, x, speed)  # only those reaching the vehicle

    # -- decision ---------------------------------------------------------------------

    def plan(self, observation: Mapping[str, Any]) -> MpcSolution | None:
        """Solve, or fall back to the shifted previous plan; ``None``: no valid plan."""
        x, speed, _ = observation["vehicle"].tolist()
        try:
            self.last_inputs = self.inputs(observation)
            selection = self.relevance.last
            if selection is not None and selection.brake:
                solution = None  # no plan is provably safe for the left-out pedestrians
            else:
                problem = self.problems[len(np.asarray(self.last_inputs.x))]
                solution = problem.solve(x, self.spec.start_speed(speed), self.last_inputs)
        except ValueError:
            solution = None  # inputs the problem cannot take: treated as a failed solve
        self.last_solution = solution
        if solution is not None:
            self.solve_times.append(solution.solve_time_s)
        if solution is not None and self.acceptable(solution):
            self._plan = solution
            return solution
        self.fallbacks += 1
        if self._plan is None:
            return None
        self._plan = shifted(self._plan)
        return self._plan if self.acceptable(self._plan) and self.within_cap(self._plan) else None

    def within_cap(self, solution: MpcSolution) -> bool:
        """A fallback plan also stays below this step's wall (``relevance.py``), if any."""
        selection = self.relevance.last
        if selection is None or selection.x_cap is None:
            return True
        reach = float(solution.vehicle_states[:, 0].max())
        return not selection.brake and reach <= selection.x_cap + self.controller.max_soft_violation

    def acceptable(self, solution: MpcSolution) -> bool:
        """A plan is used if it solved and keeps (nearly) ``d_min`` from every prediction."""
        return solution.success and (
            not solution.soft or solution.max_violation_m <= self.controller.max_soft_violation
        )

    def least_braking(
        self, x: float, speed: float, planned: float, pedestrians: NDArray[np.float64]
    ) -> float:
        """Highest acceleration [m/s^2] in ``[a_min, planned]`` that ``accepted`` holds.

        ``planned`` is rejected; acceptance falls with the acceleration (a lower one stops
        shorter), so bisection finds the boundary within ``override_resolution`` and
        returns its accepted side (full braking if nothing above it is accepted).
        """
        low, high = self.scenario.vehicle.min_acceleration, planned
        while high - low > self.controller.override_resolution:
            middle = 0.5 * (low + high)
            if self.accepted(x, speed, middle, pedestrians):
                low = middle
            else:
                high = middle
        return low

    def accepted(
        self, x: float, speed: float, acceleration: float, pedestrians: NDArray[np.float64]
    ) -> bool:
        """The on-path check and the scenario's shield (if enabled) pass ``acceleration``."""
        scenario = self.scenario
        if check_command(x, speed, acceleration, pedestrians, scenario, self.safety).overridden:
            return False
        if not scenario.shield.enabled:
            return True
        verdict = shield_command(x, speed, acceleration, False, pedestrians, scenario,
                                 scenario.shield, self._shield_geometry)
        return verdict.reason == ShieldReason.NONE

    def ahead_of_rear(self, x: float, pedestrians: NDArray[np.float64]) -> NDArray[np.bool_]:
        """``(N,)`` whether some of each pedestrian's body is ahead of the rear (not passed)."""
        scenario = self.scenario
        return pedestrians[:, 0] + scenario.pedestrian.radius > x - scenario.vehicle.half_length

    def clear_ahead(self, x: float, pedestrians: NDArray[np.float64]) -> bool:
        """Every pedestrian ahead of the rear is clear of the path band, not walking back.

        ``pedestrians`` are ``(N, 4)`` rows ``(x, y, vx, vy)`` in the vehicle's path frame;
        clear is ``|y| > W/2 + r + clear_margin`` with ``sign(y) vy >= -clear_return_speed``.
        """
        scenario, c = self.scenario, self.controller
        ahead = self.ahead_of_rear(x, pedestrians)
        y, vy = pedestrians[:, 1], pedestrians[:, 3]
        band = scenario.vehicle.half_width + scenario.pedestrian.radius + c.clear_margin
        clear = (np.abs(y) > band) & (np.sign(y) * vy >= -c.clear_return_speed)
        return bool(np.all(clear | ~ahead))

    def cleared_command(
        self, x: float, speed: float, command: float, pedestrians: NDArray[np.float64]
    ) -> float:
        """``command`` raised to the episode's peak |acceleration| once the way is clear.

        Only a positive command is raised, to at most ``VehicleParams.max_acceleration``,
        and only if ``clear_ahead`` holds and the on-path check and the shield accept it
        (``MpcControllerParams.clear_acceleration``).
        """
        free = min(self._peak_acceleration, self.scenario.vehicle.max_acceleration)
        if (command <= 0.0 or free <= command or not self.clear_ahead(x, pedestrians)
                or not self.accepted(x, speed, free, pedestrians)):
            return command
        return free

    def act(self, observation: Mapping[str, Any]) -> Action:
        """One MPC step on all four levels."""
        x, speed, executed = observation["vehicle"].tolist()
        self._peak_acceleration = max(self._peak_acceleration, abs(executed))
        scenario = self.scenario
        solution = self.plan(observation)
        if solution is None:  # no valid plan: brake at the operational level
            planned = scenario.vehicle.min_acceleration
            rows = constant_acceleration_plan(x, speed, planned, scenario)
        else:  # clip the solver's tolerance (|excess| ~ 1e-15 m/s^2) back into the bounds
            v = scenario.vehicle
            planned = min(max(float(solution.accelerations[0]), v.min_acceleration),
                          v.max_acceleration)
            rows = solution.vehicle_states[1 : scenario.plan_horizon + 1]
        verdict = check_command(
            x, speed, planned, observation["pedestrians"], scenario, self.safety
        )
        command = verdict.acceleration
        if verdict.overridden:
            self.overrides += 1
        if (self.controller.least_braking_override and not verdict.emergency
                and not self.accepted(x, speed, planned, observation["pedestrians"])):
            # at least the comfort bound: margin for a pedestrian who speeds up
            command = min(self.least_braking(x, speed, planned, observation["pedestrians"]),
                          self.spec.comfort_bound)
        if self.controller.clear_acceleration:
            command = self.cleared_command(x, speed, command, observation["pedestrians"])
        if command != planned:
            rows = constant_acceleration_plan(x, speed, command, scenario)
        pedestrians = observation["pedestrians"]
        ahead = self.ahead_of_rear(x, pedestrians)
        engaged = bool(
            (ahead & (np.abs(pedestrians[:, 0] - x) <= self.controller.interaction_range)).any()
        )
        yielding = engaged and float(rows[:, 1].min()) < speed - self.controller.yield_speed_drop
        return signalled_action(
            command, rows, yielding, engaged, scenario,
            emergency_brake=verdict.emergency, belief=self._belief.probabilities,
        )
