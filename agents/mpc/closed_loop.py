"""Closed loops of one MPC vehicle among a set-up's pedestrians, step by step.

The corpus (``corpus``) logs hard states from them and the audit (``audit``) compares
their plans with Ipopt's; both need the vehicle's observation and its plan after each
of its steps, which :func:`vehicle_steps` yields.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    from negotiation.agents.mpc.controller import MpcVehicle
    from negotiation.scenarios.setup import Setup


class VehicleStep(NamedTuple):
    """The vehicle has acted on ``observation`` (its plan: ``MpcVehicle.last_solution``)."""

    seed: int  # [-] the episode's seed
    time: float  # [s] simulation time of the step
    x: float  # [m] the vehicle's position along its path
    speed: float  # [m/s] its speed
    observation: Any  # what it acted on


def vehicle_steps(setup: Setup, vehicle: MpcVehicle, seeds: Iterable[int]
                  ) -> Iterator[VehicleStep]:
    """Play each seed's episode with ``vehicle``; yield after each of the vehicle's steps.

    The pedestrians are the set-up's (``pedestrian_model`` with its parameters); the env
    steps once the caller resumes the iterator.
    """
    from negotiation.actions import VEHICLE
    from negotiation.agents.protocol import Seat
    from negotiation.agents.registry import pedestrian_factory
    from negotiation.env import SharedSpaceEnv
    from negotiation.seeding import start_episode

    scenario = setup.scenario
    env = SharedSpaceEnv(scenario)
    model = setup.pedestrian_model
    policy = pedestrian_factory(model)
    for seed in seeds:
        walkers = {n: policy(Seat(n, scenario, setup.config_for(model)))
                   for n in env.pedestrian_agents}
        observations = start_episode(env, {VEHICLE: vehicle, **walkers}, seed)
        while env.agents:
            obs = observations[VEHICLE]
            x, speed, _ = obs["vehicle"].tolist()
            time = env.world.time
            actions = {VEHICLE: vehicle.act(obs)}
            yield VehicleStep(seed, time, x, speed, obs)
            for name, walker in walkers.items():
                if name in env.agents:
                    actions[name] = walker.act(observations[name])
            observations, *_ = env.step(actions)
