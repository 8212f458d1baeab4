import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.sfm_pedestrian import SocialForcePedestrian
from negotiation.agents.simple import CruiseVehicle
from negotiation.agents.social_force import (
    CrossingState,
    SfmState,
    VehicleSnapshot,
    initial_state,
    predict_positions,
    sfm_step,
)
from negotiation.env import SharedSpaceEnv
from negotiation.levels import VehicleDecision
from negotiation.scenarios import Scenario, get_scenario
from negotiation.spaces import Persona


def per_seat_step(
    seat: SocialForcePedestrian, state_now: int | None, observation: Mapping[str, Any]
) -> tuple[np.ndarray, int, np.ndarray]:
    """The pre-crowd computation of one seat: the whole crowd stepped for this seat alone."""
    persona = Persona.of(observation)
    pedestrians = observation["pedestrians"]
    n, k, p = pedestrians.shape[0], seat.index, seat.params
    goals = pedestrians[:, 0:2].copy()
    goals[k] = persona.goal
    speeds = np.full(n, max(persona.desired_speed, p.desired_speed_min))
    intent = np.zeros(n, dtype=bool)
    intent[k] = persona.crossing_intent
    gaps = np.full(n, seat._gap_threshold)
    if state_now is None:
        state_now = int(initial_state(pedestrians[:, 0:2], goals, intent, speeds, gaps, p,
                                      velocities=pedestrians[:, 2:4]).crossing_states[k])
    states = np.full(n, int(CrossingState.FINISH), dtype=np.int64)
    states[k] = state_now
    state = SfmState(pedestrians[:, 0:2], pedestrians[:, 2:4], states, goals, speeds, gaps,
                     intent)
    x, speed, _ = observation["vehicle"].tolist()
    vehicle = VehicleSnapshot(x=x, v=speed, length=seat.scenario.vehicle.length,
                              width=seat.scenario.vehicle.width)
    yielding = observation["decision"] == VehicleDecision.YIELD
    after = sfm_step(state, vehicle, p, seat.scenario.dt, yield_signal=yielding)
    alone = SfmState(*(np.asarray(getattr(after, f.name))[k : k + 1]
                       for f in dataclasses.fields(SfmState)))
    path = predict_positions(alone, vehicle, p, seat.scenario.dt, seat.scenario.plan_horizon,
                             yielding)[1:, 0]
    return after.velocities[k].copy(), int(after.crossing_states[k]), path


def crowd_scene(n: int) -> Scenario:
    return dataclasses.replace(get_scenario("crowd"), n_pedestrians=n, time_limit=6.0)


@pytest.mark.parametrize("copy_observations", [False, True])
def test_every_seat_reads_exactly_what_it_computed_alone(copy_observations: bool) -> None:
    env = SharedSpaceEnv(crowd_scene(7))
    seats = {name: SocialForcePedestrian(name, env.scenario) for name in env.pedestrian_agents}
    vehicle = CruiseVehicle(env.scenario)
    observations, _ = env.reset(seed=4)
    vehicle.reset(4)
    for offset, seat in enumerate(seats.values()):
        seat.reset(5 + offset)
    states: dict[str, int | None] = dict.fromkeys(seats)
    steps = 0
    while env.agents:
        actions = {VEHICLE: vehicle.act(observations[VEHICLE])}
        for name, seat in seats.items():
            observation = observations[name]
            if copy_observations:  # no shared arrays: every seat is a crowd of its own
                observation = {key: np.array(value) if isinstance(value, np.ndarray) else value
                               for key, value in observation.items()}
            velocity, state, path = per_seat_step(seat, states[name], observation)
            action = seat.act(observation)
            limit = env.scenario.pedestrian.max_speed
            assert np.array_equal(action["velocity"], np.clip(velocity, -limit, limit))
            assert np.array_equal(action["plan"], path)
            assert seat._crossing_state == state
            states[name] = state
            actions[name] = action
        observations, *_ = env.step(actions)
        steps += 1
    assert steps > 20
    crowds = {id(seat._crowd) for seat in seats.values()}
    assert len(crowds) == (len(seats) if copy_observations else 1)


def test_one_crowd_step_per_env_step_after_the_first() -> None:
    n = 6
    env = SharedSpaceEnv(crowd_scene(n))
    seats = {name: SocialForcePedestrian(name, env.scenario) for name in env.pedestrian_agents}
    vehicle = CruiseVehicle(env.scenario)
    observations, _ = env.reset(seed=1)
    for seat in seats.values():
        seat.reset(2)
    steps = 0
    while env.agents:
        actions = {VEHICLE: vehicle.act(observations[VEHICLE])}
        actions |= {name: seat.act(observations[name]) for name, seat in seats.items()}
        observations, *_ = env.step(actions)
        steps += 1
    crowd = next(iter(seats.values()))._crowd
    assert crowd is not None
    # the first step: each seat joins with inputs the crowd has not seen; then one per step
    assert crowd.steps == n + (steps - 1)
