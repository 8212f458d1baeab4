"""The shared-space env: one vehicle and N pedestrians as a PettingZoo parallel env.

A step reads as a pipeline: check the actions, route the signals through the
bus (gated by each pedestrian's zone), advance the dynamics, detect contact,
update the metrics, tell the step observers (the recorder is one), observe. The
signals are the rows of a signal table (``negotiation.levels.table``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import logger, spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from negotiation.actions import (
    BUILT_IN,
    VEHICLE,
    ActionCheck,
    pedestrian_name,
    silent_signals,
)
from negotiation.bus import Delivery, deliver
from negotiation.levels.table import SIGNALS, Role, SignalTable
from negotiation.metrics import EpisodeMetrics, MetricsTracker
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
from negotiation.shield import REASON_NAMES, apply_shield
from negotiation.spaces import (
    pedestrian_action_space,
    pedestrian_observation_space,
    state_space,
    vehicle_action_space,
    vehicle_observation_space,
)
from negotiation.world import Contact, WorldState, contact, initial_world, world_step

Observation = dict[str, Any]

RENDER_MODES = ["human", "rgb_array"]

__all__ = ["RENDER_MODES", "Observation", "SharedSpaceEnv", "StepRecord"]


def _frozen(array: NDArray[Any]) -> NDArray[Any]:
    array.flags.writeable = False
    return array


class SharedSpaceEnv(ParallelEnv[str, Observation, Mapping[str, Any]]):
    """An automated vehicle and pedestrians negotiating an unsignalized crossing.

    Agents: ``vehicle`` and ``pedestrian_0`` … ``pedestrian_{N-1}``. The episode
    ends for all of them when the vehicle has passed every pedestrian or hit
    one (termination) or at the scenario's time limit (truncation). Rewards follow
    ``rewards`` (``negotiation.rewards``); by default the vehicle's is ``J_overall``
    on the last step (a truncated episode included) and 0 before, the pedestrians'
    is 0. The last step's infos carry the episode metrics under ``"metrics"``.
    ``state()`` is the global state for centralised critics (``state_space``).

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
        self._observers: tuple[StepObserver, ...] = tuple(observers)
        self._recorder: StepRecorder | None = None
        self.recorder = recorder
        self.pedestrian_agents = [pedestrian_name(k) for k in range(scenario.n_pedestrians)]
        self.possible_agents = [VEHICLE, *self.pedestrian_agents]
        self.agents: list[str] = []
        # every agent its own space objects: seeding one must not re-seed another
        self._action_spaces: dict[str, spaces.Space[Any]] = {
            VEHICLE: vehicle_action_space(scenario, signals)
        }
        self._observation_spaces: dict[str, spaces.Space[Any]] = {
            VEHICLE: vehicle_observation_space(scenario, signals)
        }
        for name in self.pedestrian_agents:
            self._action_spaces[name] = pedestrian_action_space(scenario, signals)
            self._observation_spaces[name] = pedestrian_observation_space(scenario, signals)
        self.state_space = state_space(scenario)
        self.render_mode = render_mode
        self.render_params = render_params or RenderParams()
        self._renderer: SceneRenderer | None = None  # built on the first image
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / scenario.dt}
        self._window = (
            HumanWindow(1.0 / scenario.dt, "negotiation: shared space")
            if render_mode == "human" else None
        )
        self._shown_plan: NDArray[np.float64] = np.zeros((0, 2))
        self._shown_emergency = False
        self._gating_table = _frozen(scenario.gating.table)
        self._silent_plan = _frozen(np.zeros((scenario.plan_horizon, 2)))
        # everybody's signals at their silent values (the reset's), read-only: built once
        self._silent = silent_signals(scenario, signals)
        for sent in self._silent:
            for value in (*sent, *sent.added.values()):
                if isinstance(value, np.ndarray):
                    _frozen(value)
        self._max_steps = scenario.max_steps  # a property that divides: read once, not per step
        self._rng = episode_generator(None)
        # (N, 4) the pedestrians' (x, y, vx, vy) as the vehicle last observed them: the shield
        # acts on what the vehicle's sensors see, noise included
        self._seen: NDArray[np.float64] | None = None
        self._world: WorldState | None = None
        self._initial: InitialState | None = None
        self._metrics: EpisodeMetrics | None = None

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
        self._tracker = MetricsTracker(self.scenario.scoring)
        self._metrics = None
        self.agents = self.possible_agents[:]
        self._shown_plan = np.zeros((0, 2))
        self._shown_emergency = False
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
        silent = deliver(
            self._gating_table,
            self._world.zones,
            *self._silent,
            self._added,
        )
        for observer in self._observers:
            observer.on_reset(self.scenario, self._world)
        observations = self._observe(self._world, silent, self._silent_plan, False)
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
        missing = [agent for agent in self.agents if agent not in actions]
        if missing:
            raise ValueError(f"actions lack the live agents {missing}")
        if len(actions) > len(self.agents):
            live = set(self.agents)
            unknown = sorted(str(agent) for agent in actions if agent not in live)
            raise ValueError(
                f"actions name agents that are not live: {unknown}; live agents: {self.agents}"
            )
        vehicle, pedestrians = self._check(actions)
        # the shield, for every controller, on what the vehicle saw
        vehicle, shield = apply_shield(vehicle, world, self.scenario, self._seen)
        if shield.overridden:
            self._tracker.count_shield(REASON_NAMES[shield.reason], shield.emergency)

        delivery = deliver(self._gating_table, world.zones, vehicle, pedestrians, self._added)
        sent_world = world
        sent_zones = world.zones
        world = world_step(
            world,
            vehicle.acceleration,
            vehicle.emergency_brake,
            pedestrians.velocity,
            self.scenario,
        )
        touch = contact(world, self.scenario)
        self._tracker.update(touch.soonest, world.vehicle.acceleration, touch.closest)
        self._world = world
        terminated = touch.collided or touch.passed
        truncated = not terminated and world.step >= self._max_steps
        if self._observers:
            record = StepRecord(
                scenario=self.scenario,
                world=world,
                zones_at_send=sent_zones,
                vehicle=vehicle,
                pedestrians=pedestrians,
                delivery=delivery,
                ttc=touch.ttc,
                clearance=touch.clearance,
                shield=shield,
                signals=self.signals,
            )
            for observer in self._observers:
                observer.on_step(record)

        agents = self.agents
        plan = vehicle.plan
        plan.flags.writeable = False
        observations = self._observe(world, delivery, plan, vehicle.emergency_brake)
        rewards = (
            self._dense_rewards(sent_world, world, touch) if self._dense
            else dict.fromkeys(agents, 0.0)
        )
        infos: dict[str, dict[str, Any]] = {agent: {} for agent in agents}
        if self.render_mode is not None:
            self._shown_plan = plan[: vehicle.plan_length]
            self._shown_emergency = vehicle.emergency_brake
            if self._window is not None:
                self._window.show(self._draw())
        if terminated or truncated:
            self._metrics = self._finish(touch, world, truncated)
            if not isinstance(self.rewards.vehicle, DenseVehicleReward):
                rewards[VEHICLE] = self._metrics.j_overall
            summary = self._metrics.as_dict()
            for agent in agents:
                infos[agent]["metrics"] = summary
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
        """The global state (``state_space``): time, vehicle, then per pedestrian its row.

        ``[t, x_veh, v_veh, a_veh]`` followed, for each pedestrian, by
        ``[x, y, vx, vy, zone, desired speed, I_ped, crossing intent, goal x, goal y,
        constant-speed walker]`` (units as in the observations).
        """
        world = self.world
        vehicle = world.vehicle
        pedestrians = np.column_stack(
            (world.positions, world.velocities, world.zones, self._persona_table)
        )
        head = (world.time, vehicle.x, vehicle.speed, vehicle.acceleration)
        return np.concatenate((head, pedestrians.ravel()))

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
        """Metrics of the last finished episode, ``None`` while it runs."""
        return self._metrics

    # -- internals -------------------------------------------------------------------

    def _known(self, agent: str) -> str:
        if agent not in self._action_spaces:
            raise ValueError(f"unknown agent {agent!r}; agents: {self.possible_agents}")
        return agent

    def _draw(self) -> Image:
        if self._renderer is None:
            self._renderer = SceneRenderer(self.scenario, self.render_params)
        return self._renderer.draw(self.world, self._shown_plan, self._shown_emergency)

    def _dense_rewards(
        self, before: WorldState, after: WorldState, touch: Contact
    ) -> dict[str, float]:
        spec = self.rewards
        dt = self.scenario.dt
        rewards = dict.fromkeys(self.agents, 0.0)
        if isinstance(spec.vehicle, DenseVehicleReward):
            rewards[VEHICLE] = dense_vehicle_reward(spec.vehicle, before, after, touch, dt)
        if isinstance(spec.pedestrian, DensePedestrianReward):
            goals = self.initial_state.goals
            values = dense_pedestrian_rewards(spec.pedestrian, before, after, touch, goals, dt)
            rewards.update(zip(self.pedestrian_agents, values.tolist(), strict=True))
        return rewards

    def _finish(self, touch: Contact, world: WorldState, truncated: bool) -> EpisodeMetrics:
        return self._tracker.result(
            total_time=world.time,
            collided=touch.collided,
            passed=touch.passed,
            truncated=truncated,
        )

    def _sensed(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """The pedestrian states as the vehicle's sensors see them (scenario noise)."""
        noise = self.scenario.observation_noise
        if not noise.active:
            return states
        std = np.array([noise.position_std] * 2 + [noise.velocity_std] * 2)
        seen = states + std * self._rng.standard_normal(states.shape)
        seen.flags.writeable = False
        return seen

    def _observe(
        self,
        world: WorldState,
        delivery: Delivery,
        vehicle_plan: NDArray[np.float64],
        emergency_brake: bool,
    ) -> dict[str, Observation]:
        vehicle = world.vehicle
        # time and the vehicle's state as views of one read-only array (one allocation)
        clock = np.array((world.time, vehicle.x, vehicle.speed, vehicle.acceleration))
        clock.flags.writeable = False
        time = clock[:1]
        vehicle_state = clock[1:]
        states = np.concatenate((world.positions, world.velocities), axis=1)
        states.flags.writeable = False
        zones = world.zones.copy()
        zones.flags.writeable = False
        channel_open = delivery.channel_open
        channel_open.flags.writeable = False
        observations: dict[str, Observation] = {}
        if VEHICLE in self.agents:
            self._seen = self._sensed(states)
            observations[VEHICLE] = {
                "time": time,
                "vehicle": vehicle_state,
                "pedestrians": self._seen,
                "zones": zones,
                "channel_open": channel_open,
                "intention": delivery.intention,
                "decision": delivery.pedestrian_decision,
                "plan": delivery.pedestrian_plan,
                "plan_length": delivery.pedestrian_plan_length,
            }
        emergency = int(emergency_brake)
        # per-pedestrian scalars as Python ints in one call each, not one index per pedestrian
        zone_codes = zones.tolist()
        ehmi = delivery.ehmi.tolist()
        decisions = delivery.vehicle_decision.tolist()
        tactical = delivery.vehicle_plan_length.tolist()
        live = set(self.agents)
        for k, name in enumerate(self.pedestrian_agents):
            if name not in live:
                continue
            observations[name] = {
                "time": time,
                "self": states[k],
                "persona": self._personas[k],
                "zone": zone_codes[k],
                "vehicle": vehicle_state,
                "pedestrians": states,
                "zones": zones,
                "channel_open": channel_open[k],
                "ehmi": ehmi[k],
                "decision": decisions[k],
                "plan": vehicle_plan if tactical[k] else self._silent_plan,
                "plan_length": tactical[k],
                "emergency_brake": emergency,
            }
        if self._added:
            self._observe_added(observations, delivery)
        return observations

    def _observe_added(self, observations: dict[str, Observation], delivery: Delivery) -> None:
        """The added signals that reached each live agent, under their names."""
        if VEHICLE in observations:
            for name in self._added_to_vehicle:
                observations[VEHICLE][name] = delivery.to_vehicle[name]
        for k, agent in enumerate(self.pedestrian_agents):
            if agent in observations:
                for name in self._added_to_pedestrians:
                    observations[agent][name] = delivery.to_pedestrians[name][k]
