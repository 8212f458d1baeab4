"""What each agent observes in one step.

A vehicle observes itself and the pedestrians in its own path frame (``negotiation.paths``),
with the pedestrians' signals that reached it on its channels, so a controller written for
today's crossing drives on any straight path. A pedestrian observes itself, the others and
the vehicles with their signals as its channels delivered them: with one vehicle as the
single-vehicle spaces say, with several stacked over the vehicles (``negotiation.vehicles``).
Observations share read-only arrays between agents.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from negotiation.bus import Delivery
from negotiation.paths import StraightPath, vehicle_poses
from negotiation.scenarios.base import Scenario
from negotiation.world import WorldState

Observation = dict[str, Any]


class Views:
    """Builds the observations of one env's agents; ``personas`` are set on every reset."""

    def __init__(
        self,
        scenario: Scenario,
        vehicle_agents: Sequence[str],
        pedestrian_agents: Sequence[str],
        added_to_vehicle: Sequence[str] = (),
        added_to_pedestrians: Sequence[str] = (),
    ) -> None:
        """Fix the scene, the agent names and the names of the signals a table adds.

        Args:
            scenario: paths, plan horizon.
            vehicle_agents: the vehicles' names, in path order.
            pedestrian_agents: the pedestrians' names.
            added_to_vehicle: added pedestrian signals, observed by the vehicles.
            added_to_pedestrians: added vehicle signals, observed by the pedestrians.

        """
        self.scenario = scenario
        self.vehicle_agents = tuple(vehicle_agents)
        self.pedestrian_agents = tuple(pedestrian_agents)
        self.added_to_vehicle = tuple(added_to_vehicle)
        self.added_to_pedestrians = tuple(added_to_pedestrians)
        self.adds = bool(self.added_to_vehicle or self.added_to_pedestrians)  # a table adds rows
        # per vehicle, its path and whether its frame is the world's (read once, not per step)
        self.frames = tuple((path, path.is_identity) for path in scenario.paths)
        self.silent_plan = np.zeros((scenario.plan_horizon, 2))
        self.silent_plan.flags.writeable = False
        # (6,) per pedestrian: what it knows of itself (``negotiation.spaces.Persona``)
        self.personas: list[NDArray[np.float64]] = []

    def observe(
        self,
        world: WorldState,
        deliveries: tuple[Delivery, ...],
        vehicle_plans: tuple[NDArray[np.float64], ...],
        emergency_brakes: tuple[bool, ...],
        agents: Sequence[str],
        sense: Callable[[NDArray[np.float64]], NDArray[np.float64]],
        seen: list[NDArray[np.float64]],
    ) -> dict[str, Observation]:
        """Every live agent's observation; what each live vehicle's sensors saw into ``seen``.

        Args:
            world: the state to observe.
            deliveries: per vehicle, what its channels delivered this step.
            vehicle_plans: per vehicle, the ``(H, 2)`` plan it sent.
            emergency_brakes: per vehicle, its emergency flag.
            agents: the live agents.
            sense: the vehicles' sensors: ``(N, 4)`` true pedestrian states in a vehicle's
                frame -> what it observes (noise included).
            seen: per vehicle, set for each live one to the ``(N, 4)`` pedestrian states
                ``(s, d, v_s, v_d)`` its observation holds.

        Returns:
            the observations by agent name.

        """
        # time and every vehicle's state as views of one read-only array (one allocation)
        clock = np.array((world.time, *world.vehicles.ravel().tolist()))
        clock.flags.writeable = False
        time = clock[:1]
        states = np.concatenate((world.positions, world.velocities), axis=1)
        states.flags.writeable = False
        zones = world.zones.copy()
        zones.flags.writeable = False
        for delivery in deliveries:
            delivery.channel_open.flags.writeable = False
        observations: dict[str, Observation] = {}
        live = set(agents)
        several = len(deliveries) > 1
        # each vehicle's (s, v, a) as a view of the clock; one vehicle: the rest of it
        rows = (
            tuple([clock[1 + 3 * m : 4 + 3 * m] for m in range(len(deliveries))]) if several
            else (clock[1:],)
        )
        poses = vehicle_poses(world.vehicles, self.scenario.paths) if several else None
        if poses is not None:
            poses.flags.writeable = False
        for m, (name, (path, identity)) in enumerate(
            zip(self.vehicle_agents, self.frames, strict=True)
        ):
            if name not in live:
                continue
            delivery = deliveries[m]
            if identity:
                sensed = sense(states)
            else:
                local = path.local_states(states)
                local.flags.writeable = False
                sensed = sense(local)
            seen[m] = sensed
            observation = {
                "time": time,
                "vehicle": rows[m],
                "pedestrians": sensed,
                "zones": zones,
                "channel_open": delivery.channel_open,
                "intention": delivery.intention,
                "decision": delivery.pedestrian_decision,
                "plan": delivery.pedestrian_plan if identity else local_plans(path, delivery),
                "plan_length": delivery.pedestrian_plan_length,
            }
            if poses is not None:
                observation["vehicles"] = poses
            observations[name] = observation
        if several:
            assert poses is not None
            self._observe_pedestrians_of_fleet(
                observations, live, time, states, zones, poses, deliveries, vehicle_plans,
                emergency_brakes,
            )
            if self.adds:
                self._observe_added(observations, deliveries)
            return observations
        delivery = deliveries[0]
        vehicle_state = rows[0]
        vehicle_plan = vehicle_plans[0]
        channel_open = delivery.channel_open
        emergency = int(emergency_brakes[0])
        # per-pedestrian scalars as Python ints in one call each, not one index per pedestrian
        zone_codes = zones.tolist()
        ehmi = delivery.ehmi.tolist()
        decisions = delivery.vehicle_decision.tolist()
        tactical = delivery.vehicle_plan_length.tolist()
        for k, name in enumerate(self.pedestrian_agents):
            if name not in live:
                continue
            observations[name] = {
                "time": time,
                "self": states[k],
                "persona": self.personas[k],
                "zone": zone_codes[k],
                "vehicle": vehicle_state,
                "pedestrians": states,
                "zones": zones,
                "channel_open": channel_open[k],
                "ehmi": ehmi[k],
                "decision": decisions[k],
                "plan": vehicle_plan if tactical[k] else self.silent_plan,
                "plan_length": tactical[k],
                "emergency_brake": emergency,
            }
        if self.adds:
            self._observe_added(observations, deliveries)
        return observations

    def _observe_added(
        self, observations: dict[str, Observation], deliveries: tuple[Delivery, ...]
    ) -> None:
        """The added signals that reached each live agent, under their names.

        With several vehicles a pedestrian receives each vehicle's, stacked over vehicles.
        """
        for vehicle, delivery in zip(self.vehicle_agents, deliveries, strict=True):
            if vehicle in observations:
                for name in self.added_to_vehicle:
                    observations[vehicle][name] = delivery.to_vehicle[name]
        several = len(deliveries) > 1
        for k, agent in enumerate(self.pedestrian_agents):
            if agent in observations:
                for name in self.added_to_pedestrians:
                    observations[agent][name] = (
                        np.stack([delivery.to_pedestrians[name][k] for delivery in deliveries])
                        if several else deliveries[0].to_pedestrians[name][k]
                    )

    def _observe_pedestrians_of_fleet(
        self,
        observations: dict[str, Observation],
        live: set[str],
        time: NDArray[np.float64],
        states: NDArray[np.float64],
        zones: NDArray[np.int64],
        poses: NDArray[np.float64],
        deliveries: tuple[Delivery, ...],
        vehicle_plans: tuple[NDArray[np.float64], ...],
        emergency_brakes: tuple[bool, ...],
    ) -> None:
        """The pedestrians' views with several vehicles: one entry per vehicle's channel."""
        channel_open = np.stack([delivery.channel_open for delivery in deliveries])  # (M, N, 4)
        ehmi = np.stack([delivery.ehmi for delivery in deliveries])  # (M, N)
        decisions = np.stack([delivery.vehicle_decision for delivery in deliveries])
        tactical = np.stack([delivery.vehicle_plan_length for delivery in deliveries])
        plans = np.stack(vehicle_plans)  # (M, H, 2)
        emergency = np.array(emergency_brakes, dtype=np.int64)
        for array in (channel_open, ehmi, decisions, tactical, emergency):
            array.flags.writeable = False
        zone_codes = zones.tolist()
        for k, name in enumerate(self.pedestrian_agents):
            if name not in live:
                continue
            received = np.where(tactical[:, k, None, None] > 0, plans, 0.0)
            received.flags.writeable = False
            observations[name] = {
                "time": time,
                "self": states[k],
                "persona": self.personas[k],
                "zone": zone_codes[k],
                "vehicles": poses,
                "pedestrians": states,
                "zones": zones,
                "channel_open": channel_open[:, k],
                "ehmi": ehmi[:, k],
                "decision": decisions[:, k],
                "plan": received,
                "plan_length": tactical[:, k],
                "emergency_brake": emergency,
            }


def local_plans(path: StraightPath, delivery: Delivery) -> NDArray[np.float64]:
    """``(N, H, 2)`` the pedestrians' delivered plans as rows ``(s, d)`` in ``path``'s frame.

    Rows past each plan's length stay 0, as in the world frame.
    """
    plans = delivery.pedestrian_plan
    horizon = plans.shape[1]
    valid = np.arange(horizon)[None, :] < delivery.pedestrian_plan_length[:, None]
    local = np.where(valid[:, :, None], path.local_coordinates(plans), 0.0)
    local.flags.writeable = False
    return local
