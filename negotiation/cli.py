"""The ``negotiation`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import asdict

from negotiation.actions import VEHICLE


def _run(args: argparse.Namespace) -> int:
    from negotiation.agents.registry import pedestrian_factory, vehicle_factory
    from negotiation.env import SharedSpaceEnv
    from negotiation.rollout import run_episode
    from negotiation.scenarios import get_scenario

    scenario = get_scenario(args.scenario)
    vehicle = vehicle_factory(args.vehicle)
    pedestrian_name = args.pedestrian or scenario.pedestrian_model
    pedestrian = pedestrian_factory(pedestrian_name)
    recorder = None
    if args.rrd or args.spawn:
        from negotiation.recording import Recorder

        recorder = Recorder.to_file(args.rrd) if args.rrd else Recorder.spawn()
    env = SharedSpaceEnv(scenario, n_pedestrians=args.pedestrians, recorder=recorder)
    agents = {VEHICLE: vehicle(VEHICLE, env.scenario)}
    for name in env.pedestrian_agents:
        agents[name] = pedestrian(name, env.scenario)
    metrics = run_episode(env, agents, seed=args.seed)
    if recorder is not None:
        recorder.close()
    summary = metrics.as_dict()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"scenario {scenario.name}, seed {args.seed}, vehicle {args.vehicle}, "
              f"pedestrian {pedestrian_name} x{env.scenario.n_pedestrians}")
        for key, value in summary.items():
            if key == "compute_time":
                for agent, (mean, p99) in metrics.compute_time.items():
                    print(f"  act time {agent:<16} mean {mean * 1e6:9.1f} us  p99 "
                          f"{p99 * 1e6:9.1f} us")
            elif isinstance(value, float):
                print(f"  {key:<22} {value:10.3f}")
            else:
                print(f"  {key:<22} {value!s:>10}")
        if args.rrd:
            print(f"recording written to {args.rrd}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from negotiation.bench import bench_env

    if args.target != "env":
        raise ValueError(f"unknown benchmark {args.target!r}; known: env")
    targets_us = {1: 50.0, 20: 200.0}
    rows = [bench_env(n, steps=args.steps) for n in (1, 20)]
    if args.json:
        print(json.dumps([asdict(row) | {"target_us": targets_us[row.n_pedestrians]}
                          for row in rows], indent=2))
        return 0
    print("env.step without recording (fixed actions, agents' decisions excluded)")
    for row in rows:
        target = targets_us[row.n_pedestrians]
        verdict = "meets" if row.median_us < target else "MISSES"
        print(f"  {row.n_pedestrians:>2} pedestrian(s): median {row.median_us:7.1f} us, "
              f"mean {row.mean_us:7.1f} us, p99 {row.p99_us:7.1f} us over {row.steps} steps "
              f"-> {verdict} target {target:.0f} us")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = argparse.ArgumentParser(
        prog="negotiation",
        description="Automated vehicles and pedestrians negotiating a shared space.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("run", help="run one episode and print its metrics",
                              description="Run one episode and print its metrics.")
    run.add_argument("--scenario", default="crossing", help="scenario name (default: crossing)")
    run.add_argument("--seed", type=int, default=0, help="episode seed (default: 0)")
    run.add_argument("--vehicle", default="cruise",
                     help="vehicle controller: registry name, entry point or module:attribute")
    run.add_argument("--pedestrian", default=None,
                     help="pedestrian policy: registry name, entry point, scripted:PATH, "
                          "replay:PATH or module:attribute (default: the scenario's model)")
    run.add_argument("--pedestrians", type=int, default=None, metavar="N",
                     help="number of pedestrians (default: the scenario's)")
    target = run.add_mutually_exclusive_group()
    target.add_argument("--rrd", metavar="PATH", help="write a Rerun recording to PATH")
    target.add_argument("--spawn", action="store_true", help="stream to a new Rerun viewer")
    run.add_argument("--json", action="store_true", help="print the metrics as JSON")
    run.set_defaults(handler=_run)

    bench = commands.add_parser("bench", help="print benchmark figures",
                                description="Print benchmark figures.")
    bench.add_argument("target", choices=["env"], help="what to benchmark")
    bench.add_argument("--steps", type=int, default=20_000, help="steps per configuration")
    bench.add_argument("--json", action="store_true", help="print the figures as JSON")
    bench.set_defaults(handler=_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``negotiation`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result: int = args.handler(args)
    except ValueError as error:
        print(f"negotiation: error: {error}", file=sys.stderr)
        return 2
    return result


if __name__ == "__main__":
    sys.exit(main())
