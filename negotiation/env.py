"""The shared-space env: M vehicles and N pedestrians as a PettingZoo parallel env.

A step reads as a pipeline: check the actions, shield each vehicle's command, route the
signals through the bus (one channel per (vehicle, pedestrian) pair, gated by the
pedestrian's zone), advance the dynamics, detect contact per vehicle in its path frame,
update the metrics, tell the step observers (the recorder is one), observe. Each vehicle
observes itself and the pedestrians in its own path frame, so a controller written for
today's crossing drives on any path. The signals are the rows of a signal table
(``negotiation.levels.table``).
"""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import logger, spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from negotiation.actions import (
    BUILT_IN,
    ActionCheck,
    PedestrianSignals,
    VehicleSignals,
    pedestrian_name,
    silent_signals,
    vehicle_names,
)
from negotiation.bus import Delivery, deliver
from negotiation.levels.table import SIGNALS, Role, SignalTable
from negotiation.metrics import EpisodeMetrics, FleetTracker
from negotiation.observers import StepObserver, StepRecord, StepRecorder
from negotiation.render import HumanWindow, Image, RenderParams, SceneRenderer
from negotiation.rewards import (
    DensePedestrianReward,
    DenseVehicleReward,
    RewardSpec,
    dense_pedestrian_rewards,
    dense_vehicle_reward,
    reward_spec,
)
from negotiation.scenarios import Scenario, get_scenario
from negotiation.scenarios.base import InitialState
from negotiation.seeding import episode_generator
from negotiation.shield import REASON_NAMES, ShieldVerdict, apply_shield, geometry
from negotiation.spaces import (
    pedestrian_action_space,
    pedestrian_observation_space,
    state_space,
    vehicle_action_space,
    vehicle_observation_space,
)
from negotiation.vehicles import PER_VEHICLE, fleet_pedestrian_space, fleet_vehicle_space
from negotiation.views import Observation, Views
from negotiation.world import Contact, WorldState, combined, contacts, initial_world, world_step

RENDER_MODES = ["human", "rgb_array"]
# readers of one field of each vehicle's signals or state, for map (no comprehension frame)
_ACCELERATION = operator.attrgetter("acceleration")
_EMERGENCY_BRAKE = operator.attrgetter("emergency_brake")
_PLAN = operator.attrgetter("plan")

__all__ = ["RENDER_MODES", "Observation", "SharedSpaceEnv", "StepRecord"]


def _frozen(array: NDArray[Any]) -> NDArray[Any]:
    array.flags.writeable = False
    return array


class SharedSpaceEnv(ParallelEnv[str, Observation, Mapping[str, Any]]):
    """An automated vehicle and pedestrians negotiating an unsignalized crossing.

    Agents: ``vehicle`` (``vehicle_0`` … ``vehicle_{M-1}`` when the scenario has several
    paths) and ``pedestrian_0`` … ``pedestrian_{N-1}``. The episode ends for all of them
    when every vehicle has passed every pedestrian or one hit one (termination) or at the
    scenario's time limit (truncation). Rewards follow ``rewards``
    (``negotiation.rewards``); by default each vehicle's is its ``J_overall`` on the last
    step (a truncated episode included) and 0 before, the pedestrians' is 0. The last
    step's infos carry the episode metrics under ``"metrics"`` (and, with several
    vehicles, each vehicle's under ``"vehicle_metrics"``). ``state()`` is the global state
    for centralised critics (``state_space``).

    Observations share read-only arrays between agents; copy before mutating.
    """

    metadata = {"name": "shared_space_v0", "render_modes": RENDER_MODES, "render_fps": 10}

    def __init__(
        self,
        scenario: Scenario | str = "crossing",
        *,
        n_pedestrians: int | None = None,
        recorder: StepRecorder | None = None,
        render_mode: str | None = None,
        rewards: RewardSpec | str = "paper",
        render_params: RenderParams | None = None,
        signals: SignalTable = SIGNALS,
        observers: Sequence[StepObserver] = (),
    ) -> None:
        """Build the env.

        Args:
            scenario: a scenario or the name of a registered one.
            n_pedestrians: overrides the scenario's number of pedestrians.
            recorder: where to stream the run (Rerun); ``None`` records nothing. It is
                one of the step observers (the last).
            render_mode: ``"rgb_array"`` (``render()`` returns a top-down image),
                ``"human"`` (a window shows every step) or ``None`` (no rendering).
            rewards: a reward specification or the name of a registered one
                (``"paper"``, ``"dense"``; see ``negotiation.rewards``).
            render_params: view and colours of the image (default ``RenderParams()``).
            signals: the signal table (default the built-in ``SIGNALS``); a table with
                more rows adds signals to the spaces, the bus and the recording.
            observers: told of every reset and step, in order (``on_reset``, ``on_step``).

        """
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode must be one of {RENDER_MODES} or None, got {render_mode!r}"
            )
        self.rewards = reward_spec(rewards)
        self._dense = self.rewards.dense  # read once, not per step
        if isinstance(scenario, str):
            scenario = get_scenario(scenario)
        if n_pedestrians is not None:
            if not isinstance(n_pedestrians, int) or n_pedestrians < 1:
                raise ValueError(f"n_pedestrians must be an integer >= 1, got {n_pedestrians!r}")
            scenario = dataclasses.replace(scenario, n_pedestrians=n_pedestrians)
        self.scenario = scenario
        self.signals = signals
        self._check = ActionCheck(scenario, signals)
        # the rows beyond the built-in ones: gated and observed by name
        self._added = tuple(row for row in signals.rows if row.name not in BUILT_IN[row.sender])
        self._added_to_vehicle = tuple(row.name for row in self._added
                                       if row.sender is Role.PEDESTRIAN)
        self._added_to_pedestrians = tuple(row.name for row in self._added
                                           if row.sender is Role.VEHICLE)
        # the fields of a pedestrian's view that come per vehicle (several vehicles)
        self._per_vehicle = (*PER_VEHICLE, *self._added_to_pedestrians)
        self._observers: tuple[StepObserver, ...] = tuple(observers)
        self._recorder: StepRecorder | None = None
        self.recorder = recorder
        self.vehicle_agents = list(vehicle_names(scenario.n_vehicles))
        self.pedestrian_agents = [pedestrian_name(k) for k in range(scenario.n_pedestrians)]
        self.possible_agents = [*self.vehicle_agents, *self.pedestrian_agents]
        self.agents: list[str] = []
        m = scenario.n_vehicles
        # every agent its own space objects: seeding one must not re-seed another
        self._action_spaces: dict[str, spaces.Space[Any]] = {}
        self._observation_spaces: dict[str, spaces.Space[Any]] = {}
        for name in self.vehicle_agents:
            self._action_spaces[name] = vehicle_action_space(scenario, signals)
            single = vehicle_observation_space(scenario, signals)
            self._observation_spaces[name] = single if m == 1 else fleet_vehicle_space(single, m)
        for name in self.pedestrian_agents:
            self._action_spaces[name] = pedestrian_action_space(scenario, signals)
            single = pedestrian_observation_space(scenario, signals)
            self._observation_spaces[name] = (
                single if m == 1 else fleet_pedestrian_space(single, m, self._per_vehicle)
            )
        self.state_space = state_space(scenario)
        self.render_mode = render_mode
        self.render_params = render_params or RenderParams()
        self._renderer: SceneRenderer | None = None  # built on the first image
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / scenario.dt}
        self._window = (
            HumanWindow(1.0 / scenario.dt, "negotiation: shared space")
            if render_mode == "human" else None
        )
        self._shown_plans: tuple[NDArray[np.float64], ...] = (np.zeros((0, 2)),) * m
        self._shown_emergencies: tuple[bool, ...] = (False,) * m
        self._gating_table = _frozen(scenario.gating.table)
        self._silent_plan = _frozen(np.zeros((scenario.plan_horizon, 2)))
        self._views = Views(scenario, self.vehicle_agents, self.pedestrian_agents,
                            self._added_to_vehicle, self._added_to_pedestrians)
        # everybody's signals at their silent values (the reset's), read-only: built once
        self._silent = silent_signals(scenario, signals)
        for sent in self._silent:
            for value in (*sent, *sent.added.values()):
                if isinstance(value, np.ndarray):
                    _frozen(value)
        self._max_steps = scenario.max_steps  # a property that divides: read once, not per step
        self._shield_constants = geometry(scenario, scenario.shield)  # derived once, not per step
        self._rng = episode_generator(None)
        # per vehicle, (N, 4) the pedestrians' (s, d, v_s, v_d) in its path frame as it last
        # observed them: the shield acts on what the vehicle's sensors see, noise included
        self._seen: list[NDArray[np.float64]] = []
        self._world: WorldState | None = None
        self._initial: InitialState | None = None
        self._metrics: EpisodeMetrics | None = None
        self._vehicle_metrics: dict[str, EpisodeMetrics] | None = None
        self._tracker = FleetTracker(self.vehicle_agents, scenario.scoring)

    # -- PettingZoo API -------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The observation space of ``agent`` (the same object on every call)."""
        return self._observation_spaces[self._known(agent)]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """The action space of ``agent`` (the same object on every call)."""
        return self._action_spaces[self._known(agent)]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Observation], dict[str, dict[str, Any]]]:
        """Start an episode; every random draw comes from the generator seeded here."""
        if seed is not None:
            self._rng = episode_generator(seed)
        initial = self.scenario.sample(self._rng)
        self._initial = initial
        self._world = initial_world(initial, self.scenario)
        m = self.scenario.n_vehicles
        self._tracker = FleetTracker(self.vehicle_agents, self.scenario.scoring)
        self._seen = [np.zeros((self.scenario.n_pedestrians, 4))] * m  # set by _observe
        self._metrics = None
        self._vehicle_metrics = None
        self.agents = self.possible_agents[:]
        self._shown_plans = (np.zeros((0, 2)),) * m
        self._shown_emergencies = (False,) * m
        self._personas = [
            _frozen(
                np.array(
                    [
                        initial.desired_speeds[k],
                        initial.intentions[k],
                        float(initial.crossing_intent[k]),
                        initial.goals[k, 0],
                        initial.goals[k, 1],
                        float(initial.constant_speed[k]),
                    ]
                )
            )
            for k in range(self.scenario.n_pedestrians)
        ]
        self._persona_table = np.stack(self._personas)
        self._views.personas = self._personas
        silent = deliver(
            self._gating_table,
            self._world.zones,
            *self._silent,
            self._added,
        )
        for observer in self._observers:
            observer.on_reset(self.scenario, self._world)
        observations = self._views.observe(
            self._world, (silent,) * m, (self._silent_plan,) * m, (False,) * m, self.agents,
            self._sensed, self._seen,
        )
        if self._window is not None:
            self._window.show(self._draw())
        return observations, {agent: {} for agent in self.agents}

    def step(
        self, actions: Mapping[str, Mapping[str, Any]]
    ) -> tuple[
        dict[str, Observation],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Advance one step of ``scenario.dt`` seconds."""
        if self._world is None or not self.agents:
            raise RuntimeError("step() needs a running episode: call reset() first")
        world = self._world
        if not actions.keys() >= set(self.agents):  # a set test, not a comprehension per step
            missing = [agent for agent in self.agents if agent not in actions]
            raise ValueError(f"actions lack the live agents {missing}")
        if len(actions) > len(self.agents):
            live = set(self.agents)
            unknown = sorted(str(agent) for agent in actions if agent not in live)
            raise ValueError(
                f"actions name agents that are not live: {unknown}; live agents: {self.agents}"
            )
        sent, pedestrians = self._check.every_vehicle(actions)
        # the shield, for every controller, on what its vehicle saw
        # and each vehicle's signals through the bus (one walk over the vehicles)
        vehicles, shields, deliveries = self._shield_and_deliver(world, sent, pedestrians)
        sent_world = world
        sent_zones = world.zones
        emergencies = tuple(map(_EMERGENCY_BRAKE, vehicles))
        world = world_step(
            world,
            tuple(map(_ACCELERATION, vehicles)),
            emergencies,
            pedestrians.velocity,
            self.scenario,
        )
        per_vehicle = contacts(world, self.scenario)
        touch = combined(per_vehicle)
        self._tracker.update(world.time, tuple(map(_ACCELERATION, world.states)), per_vehicle)
        self._world = world
        terminated = touch.collided or self._tracker.all_passed
        truncated = not terminated and world.step >= self._max_steps
        if self._observers:
            record = StepRecord(
                scenario=self.scenario,
                world=world,
                zones_at_send=sent_zones,
                vehicle=vehicles[0],
                pedestrians=pedestrians,
                delivery=deliveries[0],
                ttc=touch.ttc,
                clearance=touch.clearance,
                shield=shields[0],
                signals=self.signals,
                vehicle_signals=vehicles,
                deliveries=deliveries,
                shields=shields,
                contacts=per_vehicle,
            )
            for observer in self._observers:
                observer.on_step(record)

        agents = self.agents
        plans = tuple(map(_PLAN, vehicles))
        for plan in plans:
            plan.flags.writeable = False
        observations = self._views.observe(
            world, deliveries, plans, emergencies, self.agents, self._sensed, self._seen
        )
        rewards = (
            self._dense_rewards(sent_world, world, touch, per_vehicle) if self._dense
            else dict.fromkeys(agents, 0.0)
        )
        infos: dict[str, dict[str, Any]] = {agent: {} for agent in agents}
        if self.render_mode is not None:
            self._shown_plans = tuple(
                plan[: vehicle.plan_length] for plan, vehicle in zip(plans, vehicles, strict=True)
            )
            self._shown_emergencies = emergencies
            if self._window is not None:
                self._window.show(self._draw())
        if terminated or truncated:
            self._metrics, self._vehicle_metrics = self._tracker.result(world.time, truncated)
            if not isinstance(self.rewards.vehicle, DenseVehicleReward):
                for name, metrics in self._vehicle_metrics.items():
                    rewards[name] = metrics.j_overall
            summary = self._metrics.as_dict()
            for agent in agents:
                infos[agent]["metrics"] = summary
            if len(self.vehicle_agents) > 1:
                each = {name: metrics.as_dict() for name, metrics in self._vehicle_metrics.items()}
                for agent in agents:
                    infos[agent]["vehicle_metrics"] = each
            self.agents = []
        done_terminated = dict.fromkeys(agents, terminated)
        done_truncated = dict.fromkeys(agents, truncated)
        return observations, rewards, done_terminated, done_truncated, infos

    def render(self) -> Image | None:
        """The top-down image (``"rgb_array"``); ``"human"`` shows it and returns ``None``."""
        if self.render_mode is None:
            logger.warn("render() was called without a render_mode: pass one to the env")
            return None
        image = self._draw()
        if self._window is not None:
            self._window.show(image)
            return None
        return image

    def close(self) -> None:
        """Close the window of ``render_mode="human"``."""
        if self._window is not None:
            self._window.close()

    def state(self) -> NDArray[np.float64]:
        """The global state (``state_space``): time, vehicles, then per pedestrian its row.

        ``[t, s_veh, v_veh, a_veh]`` (a triple per vehicle, each along its path) followed,
        for each pedestrian, by ``[x, y, vx, vy, zone, desired speed, I_ped, crossing
        intent, goal x, goal y, constant-speed walker]`` (units as in the observations).
        """
        world = self.world
        pedestrians = np.column_stack(
            (world.positions, world.velocities, world.zones, self._persona_table)
        )
        return np.concatenate(((world.time,), world.vehicles.ravel(), pedestrians.ravel()))

    # -- observers ---------------------------------------------------------------------

    @property
    def recorder(self) -> StepRecorder | None:
        """The recorder (Rerun), the last of the step observers; ``None``: none."""
        return self._recorder

    @recorder.setter
    def recorder(self, recorder: StepRecorder | None) -> None:
        others = tuple(o for o in self._observers if o is not self._recorder)
        self._recorder = recorder
        self._observers = others if recorder is None else (*others, recorder)

    @property
    def observers(self) -> tuple[StepObserver, ...]:
        """Every step observer, in the order they are told (the recorder last)."""
        return self._observers

    # -- views for scripts -------------------------------------------------------------

    @property
    def world(self) -> WorldState:
        """The current world state."""
        if self._world is None:
            raise RuntimeError("no world yet: call reset() first")
        return self._world

    @property
    def initial_state(self) -> InitialState:
        """The sampled initial state of the current episode."""
        if self._initial is None:
            raise RuntimeError("no episode yet: call reset() first")
        return self._initial

    @property
    def episode_metrics(self) -> EpisodeMetrics | None:
        """Metrics of the last finished episode, ``None`` while it runs.

        With several vehicles: every vehicle's together (``negotiation.metrics.combined_metrics``).
        """
        return self._metrics

    @property
    def vehicle_metrics(self) -> dict[str, EpisodeMetrics] | None:
        """Each vehicle's metrics of the last finished episode, by agent name.

        ``None`` while it runs. With one vehicle: ``{"vehicle": episode_metrics}``.
        """
        return self._vehicle_metrics

    # -- internals -------------------------------------------------------------------

    def _known(self, agent: str) -> str:
        if agent not in self._action_spaces:
            raise ValueError(f"unknown agent {agent!r}; agents: {self.possible_agents}")
        return agent

    def _draw(self) -> Image:
        if self._renderer is None:
            self._renderer = SceneRenderer(self.scenario, self.render_params)
        return self._renderer.draw(self.world, self._shown_plans, self._shown_emergencies)

    def _shield_and_deliver(
        self, world: WorldState, sent: tuple[VehicleSignals, ...], pedestrians: PedestrianSignals
    ) -> tuple[tuple[VehicleSignals, ...], tuple[ShieldVerdict, ...], tuple[Delivery, ...]]:
        """Every vehicle's signals through the shield and then the bus, one vehicle at a time.

        The shield acts on what the vehicle saw (overrides counted); the bus delivers its
        shielded signals and the pedestrians' as ``deliver_each`` does.
        """
        vehicles = []
        shields = []
        deliveries = []
        seen = self._seen
        constants = self._shield_constants
        gating_table, zones, added = self._gating_table, world.zones, self._added
        for m, (state, signals) in enumerate(zip(world.states, sent, strict=True)):
            vehicle, shield = apply_shield(signals, state, seen[m], self.scenario, constants)
            if shield.reason:  # overridden (NONE is 0)
                self._tracker.trackers[m].count_shield(
                    REASON_NAMES[shield.reason], shield.emergency
                )
            vehicles.append(vehicle)
            shields.append(shield)
            deliveries.append(deliver(gating_table, zones, vehicle, pedestrians, added))
        return tuple(vehicles), tuple(shields), tuple(deliveries)

    def _dense_rewards(
        self, before: WorldState, after: WorldState, touch: Contact,
        per_vehicle: tuple[Contact, ...],
    ) -> dict[str, float]:
        spec = self.rewards
        dt = self.scenario.dt
        rewards = dict.fromkeys(self.agents, 0.0)
        if isinstance(spec.vehicle, DenseVehicleReward):
            for m, name in enumerate(self.vehicle_agents):
                rewards[name] = dense_vehicle_reward(
                    spec.vehicle, before, after, per_vehicle[m], dt, vehicle=m
                )
        if isinstance(spec.pedestrian, DensePedestrianReward):
            goals = self.initial_state.goals
            values = dense_pedestrian_rewards(spec.pedestrian, before, after, touch, goals, dt)
            rewards.update(zip(self.pedestrian_agents, values.tolist(), strict=True))
        return rewards

    def _sensed(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """The pedestrian states as the vehicle's sensors see them (scenario noise)."""
        noise = self.scenario.observation_noise
        if not noise.active:
            return states
        std = np.array([noise.position_std] * 2 + [noise.velocity_std] * 2)
        seen = states + std * self._rng.standard_normal(states.shape)
        seen.flags.writeable = False
        return seen
