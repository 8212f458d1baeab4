"""Print each episode's post-encroachment time (PET) of one vehicle controller.

The README's PET figures for going first past a walker (`pass_ahead_margin`) come from
here. Per episode of a one-vehicle, one-pedestrian scenario, two occupancies of the
conflict area are tracked step by step: the vehicle's, while its footprint grown by the
body radius covers the pedestrian's x, and the pedestrian's, while the body is in the path
band |y| <= W/2 + r. PET is the time from the end of the first occupancy to the start of
the second. The episode ends once the vehicle has passed, so a pedestrian who enters the
band only later is extrapolated from his last velocity.

    .venv/bin/python scripts/post_encroachment.py --controller explicit-mpc --seed 1
"""

from __future__ import annotations

import argparse
import math

from negotiation.agents.protocol import Agent
from negotiation.env import SharedSpaceEnv
from negotiation.rollout import build_agents
from negotiation.scenarios.setup import get_setup
from negotiation.seeding import episode_seed, start_episode
from negotiation.shield import entry_time


def episode_pet(env: SharedSpaceEnv, agents: dict[str, Agent], seed: int) -> tuple[str, float]:
    """``(order, PET [s])`` of one episode; order ``"-"`` (and inf) if they never met."""
    scenario = env.scenario
    band = scenario.vehicle.half_width + scenario.pedestrian.radius
    reach = scenario.vehicle.half_length + scenario.pedestrian.radius
    observations = start_episode(env, agents, seed)
    vehicle_times: list[float] = []
    pedestrian_times: list[float] = []
    while env.agents:
        actions = {name: agents[name].act(observations[name]) for name in env.agents}
        observations, *_ = env.step(actions)
        world = env.world
        x, y = world.positions[0]
        if abs(x - world.vehicle.x) <= reach:
            vehicle_times.append(world.time)
        if abs(y) <= band:
            pedestrian_times.append(world.time)
    if not pedestrian_times:  # extrapolate the entry from the last velocity
        entry = entry_time(float(world.positions[0][1]), float(world.velocities[0][1]), band)
        if math.isfinite(entry):
            pedestrian_times.append(world.time + entry)
    if not vehicle_times or not pedestrian_times:
        return "-", math.inf
    if max(vehicle_times) < min(pedestrian_times):
        return "vehicle first", min(pedestrian_times) - max(vehicle_times)
    if max(pedestrian_times) < min(vehicle_times):
        return "pedestrian first", min(vehicle_times) - max(pedestrian_times)
    return "both at once", 0.0


def main(argv: list[str] | None = None) -> None:
    """Print one line per episode, then the smallest PET of each order."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper-mixed")
    parser.add_argument("--controller", default="explicit-mpc")
    parser.add_argument("--seed", type=int, default=0, help="base seed (default: 0)")
    parser.add_argument("--runs", type=int, default=100)
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs must be >= 1, got {args.runs}")
    setup = get_setup(args.scenario)
    if setup.scenario.n_pedestrians != 1 or setup.scenario.n_vehicles != 1:
        parser.error(f"--scenario must have one vehicle and one pedestrian, got {args.scenario!r}")
    env = SharedSpaceEnv(setup.scenario)
    agents = build_agents(env, args.controller, setup=setup)
    smallest: dict[str, tuple[float, int]] = {}
    for run in range(args.runs):
        order, pet = episode_pet(env, agents, episode_seed(args.seed, run))
        print(f"run {run:3d}  {order:16s}  PET {pet:6.2f} s")
        if math.isfinite(pet) and pet < smallest.get(order, (math.inf, -1))[0]:
            smallest[order] = (pet, run)
    for order, (pet, run) in sorted(smallest.items()):
        print(f"smallest PET, {order}: {pet:.2f} s (run {run})")


if __name__ == "__main__":
    main()
