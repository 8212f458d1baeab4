"""The ``negotiation`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, TypeVar

from negotiation.apps.cli_bench import bench_command
from negotiation.apps.cli_common import add_ray_option, staged
from negotiation.apps.cli_errors import OneLineParser, integer_at_least, run_guarded
from negotiation.apps.cli_studies import add_stress_parser, add_sweep_parser

if TYPE_CHECKING:
    from pathlib import Path


T = TypeVar("T")


def vehicle_controllers(option: str | None, n_vehicles: int) -> str | list[str]:
    """The controllers of ``--vehicle``: one name for every vehicle, or one per vehicle.

    ``None`` (no option): ``cruise`` with one vehicle, ``explicit-mpc`` for every vehicle
    with several. ``a,b`` names each vehicle's controller, in agent order.
    """
    if option is None:
        return "cruise" if n_vehicles == 1 else "explicit-mpc"
    names = [name.strip() for name in option.split(",")]
    if len(names) == 1:
        return names[0]
    if len(names) != n_vehicles or not all(names):
        raise ValueError(
            f"--vehicle takes one controller or one per vehicle ({n_vehicles}), got {option!r}"
        )
    return names


def _run(args: argparse.Namespace) -> int:
    from negotiation.env import SharedSpaceEnv
    from negotiation.rollout import build_agents, play_episode
    from negotiation.scenarios.setup import get_setup

    setup = get_setup(args.scenario)
    scenario = setup.scenario
    if args.no_shield:
        from negotiation.experiments.stress import unshielded

        scenario = unshielded(scenario)
    pedestrian_name = args.pedestrian or setup.pedestrian_model
    _check_recording_target(args)
    env = SharedSpaceEnv(scenario, n_pedestrians=args.pedestrians)
    controllers = vehicle_controllers(args.vehicle, scenario.n_vehicles)
    agents = build_agents(env, controllers, pedestrian_name, setup)
    recorder = None
    if args.rrd or args.spawn:
        from negotiation.recording import Recorder

        recorder = Recorder.to_file(args.rrd) if args.rrd else Recorder.spawn()
        env.recorder = recorder
    played = play_episode(env, agents, seed=args.seed)
    metrics = played.metrics
    if recorder is not None:
        recorder.close()
    summary = metrics.as_dict()
    per_vehicle = {
        name: {key: value for key, value in each.as_dict().items() if key != "compute_time"}
        for name, each in played.vehicles.items()
    }
    if scenario.n_vehicles > 1:  # each vehicle's own metrics besides the episode's
        summary["vehicles"] = per_vehicle
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        driven = controllers if isinstance(controllers, str) else ",".join(controllers)
        print(f"scenario {scenario.name}, seed {args.seed}, vehicle {driven}, "
              f"pedestrian {pedestrian_name} x{env.scenario.n_pedestrians}")
        for key, value in summary.items():
            if key == "compute_time":
                for agent, (mean, p99) in metrics.compute_time.items():
                    print(f"  act time {agent:<16} mean {mean * 1e6:9.1f} us  p99 "
                          f"{p99 * 1e6:9.1f} us")
            elif key == "vehicles":
                _print_vehicles(per_vehicle)
            elif isinstance(value, float):
                print(f"  {key:<22} {value:10.3f}")
            else:
                print(f"  {key:<22} {value!s:>10}")
        if args.rrd:
            print(f"recording written to {args.rrd}")
    return 0


def _print_vehicles(vehicles: dict[str, dict[str, Any]]) -> None:
    """Each vehicle's own metrics, one column per vehicle."""
    names = list(vehicles)
    print("  per vehicle            " + "".join(f"{name:>12}" for name in names))
    for key in ("ttc_min", "total_time", "max_abs_acceleration", "min_clearance", "collided",
                "passed", "j_overall", "fallbacks", "shield_overrides"):
        cells = [vehicles[name][key] for name in names]
        print(f"    {key:<20} " + "".join(
            f"{cell:12.3f}" if isinstance(cell, float) else f"{cell!s:>12}" for cell in cells))


def _check_recording_target(args: argparse.Namespace) -> None:
    """Fail now, not after the episode or a hung viewer: a usable --rrd path or display."""
    from negotiation.apps.viewer_check import check_recording_path, require_spawnable

    if args.rrd is not None:
        check_recording_path(args.rrd)
    if args.spawn:
        require_spawnable()


def _play(args: argparse.Namespace) -> int:
    try:
        from negotiation.apps.play import play
    except ImportError as error:
        raise ValueError(f"negotiation play needs pygame-ce and matplotlib: {error}") from None
    saved = play(args.controller, scenario=args.scenario, seed=args.seed, out=args.out,
                 speed_factor=args.speed_factor, max_seconds=args.max_seconds)
    if not saved:
        print("nothing played: no step was taken, so nothing was saved")
    for run in saved:
        print(run.describe())
    return 0


def _add_scaling_options(bench: argparse.ArgumentParser) -> None:
    """Options of ``bench scale`` and ``bench ray``."""
    bench.add_argument("--plot", metavar="PATH", default="results/bench/scale.png",
                       help="scale: the log-log plot (default: results/bench/scale.png)")
    bench.add_argument("--runs", type=int, default=600,
                       help="ray: episodes of the evaluation timed on both (default: 600)")
    add_ray_option(bench)


def _evaluate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from negotiation.experiments.evaluation import EvaluationConfig, EvaluationResult, evaluate
    from negotiation.experiments.executors import ray_executor
    from negotiation.experiments.report import (
        ReportFiles,
        markdown_table,
        paired_table,
        table_caption,
        vehicle_table,
        write_report,
    )
    from negotiation.experiments.result_folder import StagedFolder
    from negotiation.scenarios.setup import get_setup

    config = EvaluationConfig(runs=args.runs, seed=args.seed, jobs=args.jobs,
                              trajectory_runs=args.trajectories, progress=not args.quiet)
    setup = get_setup(args.scenario)
    controllers = [name.strip() for name in args.controllers.split(",") if name.strip()]
    out = Path(args.out or Path("results") / setup.name)
    folder = StagedFolder.open(out, force=args.force)  # before any episode is played

    def produce(staging: Path) -> tuple[EvaluationResult, ReportFiles, dict[str, Path]]:
        with ray_executor(args.ray, config.workers) as executor:
            result = evaluate(setup, controllers, config, executor=executor)
        files = write_report(result, staging)
        recordings: dict[str, Path] = {}
        if args.record:
            from negotiation.experiments.evaluation import record_representative_runs

            recordings = record_representative_runs(result, staging)
        return result, files, recordings

    made = staged(folder, produce)
    if made is None:
        return 130
    result, files, recordings = made
    for controller, path in recordings.items():
        print(f"recording of {controller}'s median-J run: {out / path.name}", file=sys.stderr)
    print(table_caption(result))
    print()
    print(markdown_table(result), end="")
    vehicles = vehicle_table(result)
    if vehicles:
        print()
        print(vehicles, end="")
    paired = paired_table(result)
    if paired:
        print()
        print(paired, end="")
    print(f"\nreport {out / files.report_md.name}; runs {out / files.runs_csv.name}; summary "
          f"{out / files.summary_json.name}; plots {files.j_distribution_png.name}, "
          f"{files.trajectories_png.name}, {files.speed_profiles_png.name} "
          f"({result.wall_time:.1f} s)")
    return 0


def _tune(args: argparse.Namespace) -> int:
    import optuna

    from negotiation.experiments.report import markdown_table, table_caption
    from negotiation.experiments.tuning import TuningConfig, tune, tune_command
    from negotiation.scenarios.setup import get_setup

    config = TuningConfig(trials=args.trials, train_runs=args.train_runs,
                          holdout_runs=args.holdout_runs, seed=args.seed,
                          sampler_seed=args.sampler_seed, storage=args.storage,
                          study_name=args.study_name, timeout=args.timeout, jobs=args.jobs,
                          progress=not args.quiet, stress_runs=args.stress_runs)
    setup = get_setup(args.scenario)
    command = tune_command(args.controller, setup.name, config)
    optuna.logging.set_verbosity(optuna.logging.WARNING if args.quiet else optuna.logging.INFO)
    try:
        result = tune(setup, args.controller, config)
    except KeyboardInterrupt:
        print(f"negotiation: interrupted; finished trials are kept. Resume with:\n  {command}",
              file=sys.stderr)
        return 130
    print(f"study {result.study_name} in {result.storage}: {result.finished_trials} finished "
          f"trials ({result.trials_run} by this process)")
    print(f"best trial {result.best_trial}: mean J_overall {result.best_train_j:.3f} on "
          f"{result.train_runs} training runs (base seed {result.train_seed})")
    print(f"held-out evaluation of the best parameters: {table_caption(result.holdout)}")
    print()
    print(markdown_table(result.holdout))
    print("paste into the set-up (scenarios/setup.py):")
    print(f"    {result.configs_snippet()},")
    print("command:")
    print(f"    {command}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = OneLineParser(
        prog="negotiation",
        description="Automated vehicles and pedestrians negotiating a shared space.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("run", help="run one episode and print its metrics",
                              description="Run one episode and print its metrics.")
    run.add_argument("--scenario", default="crossing", help="scenario name (default: crossing)")
    run.add_argument("--seed", type=integer_at_least(0), default=0,
                     help="episode seed, an integer >= 0 (default: 0)")
    run.add_argument("--vehicle", default=None,
                     help="vehicle controller: registry name, entry point or module:attribute; "
                          "a comma-separated list names one per vehicle (default: cruise, "
                          "explicit-mpc for every vehicle in a scene with several)")
    run.add_argument("--pedestrian", default=None,
                     help="pedestrian policy: registry name, entry point, scripted:PATH, "
                          "replay:PATH or module:attribute (default: the scenario's model)")
    run.add_argument("--pedestrians", type=int, default=None, metavar="N",
                     help="number of pedestrians (default: the scenario's)")
    target = run.add_mutually_exclusive_group()
    target.add_argument("--rrd", metavar="PATH", help="write a Rerun recording to PATH")
    target.add_argument("--spawn", action="store_true", help="stream to a new Rerun viewer")
    run.add_argument("--json", action="store_true", help="print the metrics as JSON")
    run.add_argument("--no-shield", action="store_true",
                     help="switch the env's safety shield off (for comparisons)")
    run.set_defaults(handler=_run)

    bench = commands.add_parser("bench", help="print benchmark figures",
                                description="Print benchmark figures.")
    bench.add_argument("target", choices=["env", "pedestrians", "mpc", "recording", "scale",
                                          "ray"],
                       help="what to benchmark: env step, social force model, MPC solves, "
                            "recording cost, step time against the crowd size, Ray against the "
                            "local pool")
    bench.add_argument("--steps", type=integer_at_least(10), default=None,
                       help="steps per configuration, >= 10 (default: 20000; pedestrians: "
                            "STEPS // 10 calls; scale: 60)")
    bench.add_argument("--seeds", type=integer_at_least(1), default=20, help="mpc: closed-loop "
                       "episodes per configuration; recording: seeds 0..SEEDS-1, in blocks "
                       "of 4 (default: 20)")
    bench.add_argument("--rounds", type=integer_at_least(1), default=4,
                       help="recording: rounds of timed blocks of each kind (default: 4)")
    bench.add_argument("--no-reference", action="store_true",
                       help="mpc: skip the Ipopt reference")
    bench.add_argument("--tuned", action="store_true",
                       help="mpc: the scenarios' tuned weights instead of the defaults")
    bench.add_argument("--json", action="store_true", help="print the figures as JSON")
    _add_scaling_options(bench)
    bench.set_defaults(handler=bench_command)

    play = commands.add_parser(
        "play", help="drive the pedestrian from the keyboard in a window",
        description="Drive the pedestrian from the keyboard against a vehicle controller "
        "(window: pygame). Saves run.rrd, inputs.toml (replayable) and fig4.png into --out.")
    play.add_argument("--controller", required=True,
                      help="vehicle controller: registry name, entry point or module:attribute")
    play.add_argument("--scenario", default="crossing", help="scenario name (default: crossing)")
    play.add_argument("--seed", type=integer_at_least(0), default=0,
                      help="episode seed, an integer >= 0 (default: 0)")
    play.add_argument("--out", metavar="DIR", default=None,
                      help="folder of the saved run (default: results/play/<timestamp>)")
    play.add_argument("--speed-factor", type=float, default=1.0, metavar="F",
                      help="simulated seconds per wall-clock second (default: 1.0)")
    play.add_argument("--max-seconds", type=float, default=None, metavar="S",
                      help="quit after S seconds of app time, pauses included (default: none)")
    play.set_defaults(handler=_play)

    evaluation = commands.add_parser(
        "evaluate", help="compare vehicle controllers over Monte-Carlo runs (Tables I/II)",
        description="Play RUNS episodes of a scenario with every controller (the same episode "
        "seeds for each), print the Markdown table and write runs.csv, summary.json, "
        "table.md, PNG plots and report.md into --out.")
    evaluation.add_argument("--scenario", default="paper-sfm",
                            help="scenario name (default: paper-sfm)")
    evaluation.add_argument("--controllers", default="rule-based,implicit-mpc,explicit-mpc",
                            help="comma-separated vehicle controllers: registry names, entry "
                                 "points or module:attribute (default: the paper's three)")
    evaluation.add_argument("--runs", type=int, default=100, help="runs per controller "
                            "(default: 100)")
    evaluation.add_argument("--seed", type=integer_at_least(0), default=0,
                            help="base seed: run i plays episode_seed(seed, i) (default: 0)")
    evaluation.add_argument("--out", metavar="DIR", default=None,
                            help="output folder (default: results/<scenario>)")
    evaluation.add_argument("--jobs", type=int, default=None, metavar="J",
                            help="worker processes (default: CPU count; 1: no workers)")
    evaluation.add_argument("--trajectories", type=int, default=100, metavar="K",
                            help="keep the trajectories of the first K runs; the plots show 3 "
                                 "of them, runs with an interaction first (default: 100)")
    evaluation.add_argument("--quiet", action="store_true", help="no progress bar")
    evaluation.add_argument("--force", action="store_true",
                            help="replace an earlier result in --out (the whole folder); "
                                 "without it such a folder is refused")
    evaluation.add_argument("--record", action="store_true",
                            help="also write <out>/<controller>.rrd: a Rerun recording of each "
                                 "controller's representative run (the one with the median J)")
    add_ray_option(evaluation)
    evaluation.set_defaults(handler=_evaluate)

    tuning = commands.add_parser(
        "tune", help="tune a controller's parameters with Optuna on training seeds",
        description="Search TUNING_SPACES[CONTROLLER] by mean J_overall on training runs "
        "(base seed SEED + 1000), then evaluate the best on held-out runs (base seed SEED). "
        "The study is resumable and may be shared by several processes through --storage.")
    tuning.add_argument("--controller", required=True, help="vehicle controller to tune")
    tuning.add_argument("--scenario", default="paper-sfm",
                        help="scenario name (default: paper-sfm)")
    tuning.add_argument("--trials", type=int, default=50,
                        help="finished trials the study should reach (default: 50)")
    tuning.add_argument("--storage", default=None, metavar="URL",
                        help="Optuna storage URL, e.g. postgresql://user:pw@host/db (default: "
                             "sqlite:///results/tuning/<controller>-<scenario>.db)")
    tuning.add_argument("--study-name", default=None, metavar="NAME",
                        help="study name (default: <controller>-<scenario>)")
    tuning.add_argument("--train-runs", type=int, default=50,
                        help="runs per trial (default: 50)")
    tuning.add_argument("--holdout-runs", type=int, default=100,
                        help="held-out runs of the best parameters (default: 100)")
    tuning.add_argument("--seed", type=integer_at_least(0), default=0,
                        help="held-out base seed; training uses SEED + 1000 (default: 0)")
    tuning.add_argument("--sampler-seed", type=int, default=None, metavar="S",
                        help="TPE sampler seed (default: SEED); give parallel workers "
                             "different ones")
    tuning.add_argument("--timeout", type=float, default=None, metavar="SECONDS",
                        help="start no new trial after SECONDS (default: none)")
    tuning.add_argument("--jobs", type=int, default=None, metavar="J",
                        help="worker processes per evaluation (default: CPU count)")
    tuning.add_argument("--quiet", action="store_true",
                        help="no per-trial log and no progress bar")
    tuning.add_argument("--stress-runs", type=int, default=2, metavar="K",
                        help="episodes per stress case per trial; a trial with an avoidable "
                             "stress collision is infeasible (default: 2; 0: no constraint)")
    tuning.set_defaults(handler=_tune)
    add_stress_parser(commands)
    add_sweep_parser(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``negotiation`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    return run_guarded(lambda: int(args.handler(args)))


if __name__ == "__main__":
    sys.exit(main())
