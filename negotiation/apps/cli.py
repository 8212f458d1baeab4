"""The ``negotiation`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict
from typing import TYPE_CHECKING, Any, TypeVar

from negotiation.apps.cli_errors import OneLineParser, integer_at_least, run_guarded

if TYPE_CHECKING:
    from pathlib import Path

    from negotiation.experiments.result_folder import StagedFolder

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


def _bench(args: argparse.Namespace) -> int:
    from negotiation.apps import bench

    if args.target == "env":
        targets_us = {1: 50.0, 20: 200.0}
        rows = [bench.bench_env(n, steps=args.steps or 20_000) for n in (1, 20)]
        if args.json:
            print(json.dumps([asdict(row) | {"target_us": targets_us[row.n_pedestrians]}
                              for row in rows], indent=2))
            return 0
        print("env.step without recording (fixed actions, agents' decisions excluded)")
        for row in rows:
            target = targets_us[row.n_pedestrians]
            print(f"  {row.n_pedestrians:>2} pedestrian(s): median {row.median_us:7.1f} us, "
                  f"mean {row.mean_us:7.1f} us, p99 {row.p99_us:7.1f} us over {row.steps} "
                  f"steps -> {_verdict(row.median_us, target)}")
        return 0
    if args.target == "mpc":
        return _bench_mpc(args)
    if args.target == "recording":
        return _bench_recording(args)
    if args.target in ("scale", "ray"):
        return _bench_scaling(args)
    timings = bench.bench_pedestrians(calls=(args.steps or 20_000) // 10)
    if args.json:
        print(json.dumps([asdict(row) for row in timings], indent=2))
        return 0
    print("social force model (median time per call)")
    for timing in timings:
        print(f"  {timing.what:<30} N={timing.n_pedestrians:<3} {timing.median_us:8.1f} us"
              f" -> {_verdict(timing.median_us, timing.target_us)}")
    return 0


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


def _bench_recording(args: argparse.Namespace) -> int:
    from negotiation.apps.bench import bench_recording

    rows = bench_recording(episodes=args.seeds)
    if args.json:
        print(json.dumps([asdict(row) for row in rows], indent=2))
        return 0
    print(f"{rows[0].scenario} episodes with and without a Rerun recording (.rrd file), "
          f"{args.seeds} paired seeds each")
    for row in rows:
        print(f"  {row.controller:<13} unrecorded {row.unrecorded_ms:7.2f} ms, recorded "
              f"{row.recorded_ms:7.2f} ms per episode ({row.steps // row.episodes} steps; "
              f"opening the file {row.open_ms:.2f} ms of it)")
        for what, ratio in (("recorded / unrecorded", row.ratio),
                            ("without opening the file", row.ratio_without_open)):
            verdict = ("" if row.target_ratio is None else
                       f" -> target <= {row.target_ratio}: "
                       f"{'met' if ratio <= row.target_ratio else 'MISSED'}")
            print(f"      {what:<25} {ratio:.3f}{verdict}")
    return 0


def _bench_mpc(args: argparse.Namespace) -> int:
    from negotiation.apps.bench import bench_mpc

    rows = bench_mpc(seeds=args.seeds, reference=not args.no_reference, tuned=args.tuned)
    by = {(row.variant, row.solver): row for row in rows}
    comparisons = []
    for variant, target_ms in (("explicit", 1.0), ("explicit-mixed", 2.0)):
        fast, ref = by.get((variant, "fast")), by.get((variant, "reference"))
        if fast is None:
            continue
        item: dict[str, object] = {
            "variant": variant, "median_target_ms": target_ms, "p99_target_ms": 5.0,
            "meets_median": fast.median_ms <= target_ms, "meets_p99": fast.p99_ms <= 5.0,
        }
        if ref is not None:
            item["speedup"] = ref.median_ms / fast.median_ms
            item["j_difference_percent"] = 100.0 * abs(fast.mean_j - ref.mean_j) / max(
                abs(ref.mean_j), 1e-9)
        comparisons.append(item)
    if args.json:
        print(json.dumps({"runs": [asdict(row) for row in rows], "comparison": comparisons},
                         indent=2))
        return 0
    weights = "the scenarios' tuned" if args.tuned else "default"
    print(f"closed-loop MPC solves, {args.seeds} seeds each (N = 30, dt = 0.1 s), {weights} "
          "weights")
    for row in rows:
        print(f"  {row.variant:<15} {row.solver:<9} on {row.scenario:<11}: median "
              f"{row.median_ms:7.3f} ms, p99 {row.p99_ms:7.3f} ms over {row.solves} solves; "
              f"mean J {row.mean_j:7.3f}; fallbacks {row.fallbacks}; collisions "
              f"{row.collisions}")
    for item in comparisons:
        line = (f"  {item['variant']}: median target {item['median_target_ms']} ms "
                f"{'met' if item['meets_median'] else 'MISSED'}, p99 target 5 ms "
                f"{'met' if item['meets_p99'] else 'MISSED'}")
        if "speedup" in item:
            line += (f"; {item['speedup']:.1f}x faster than the Ipopt reference (target 10x), "
                     f"mean J differs by {item['j_difference_percent']:.2f}% (target 2%)")
        print(line)
    return 0


def _add_scaling_options(bench: argparse.ArgumentParser) -> None:
    """Options of ``bench scale`` and ``bench ray``."""
    bench.add_argument("--plot", metavar="PATH", default="results/bench/scale.png",
                       help="scale: the log-log plot (default: results/bench/scale.png)")
    bench.add_argument("--runs", type=int, default=600,
                       help="ray: episodes of the evaluation timed on both (default: 600)")
    _add_ray_option(bench)


def _bench_scaling(args: argparse.Namespace) -> int:
    from negotiation.apps import scaling

    if args.target == "ray":
        if args.ray is None:
            raise ValueError("bench ray needs --ray ADDRESS (a running cluster, or 'local')")
        cmp = scaling.bench_ray(args.ray, runs=args.runs)
        if args.json:
            print(json.dumps(asdict(cmp) | {"ratio": cmp.ratio}, indent=2))
            return 0
        print(f"evaluate {cmp.scenario} {','.join(cmp.controllers)}, {cmp.episodes} episodes")
        print("  order: local, Ray, Ray, local")
        print(f"  local pool (2 processes): {', '.join(f'{t:.2f}' for t in cmp.local_s)} s")
        print(f"  Ray ({cmp.ray_cpus} CPUs at {args.ray}): "
              f"{', '.join(f'{t:.2f}' for t in cmp.ray_s)} s")
        print(f"  ratio of the totals Ray / local {cmp.ratio:.3f} -> "
              f"{'meets' if cmp.ratio <= 1.15 else 'MISSES'} target 1.15; per-run results "
              f"{'identical' if cmp.identical else 'DIFFER'}")
        return 0 if cmp.identical else 1
    rows = scaling.bench_scale(steps=args.steps or 60)
    fits = scaling.exponents(rows)
    episodes = scaling.crowd_episodes()
    if args.json:
        print(json.dumps({"steps": [asdict(row) for row in rows], "exponents": fits,
                          "crowd_episodes": [asdict(row) for row in episodes]}, indent=2))
    else:
        print("full step (every agent's act + env.step), crowd scenario, wall time [ms]")
        print("  controller     N    median     mean      p99      max  steps")
        for row in rows:
            print(f"  {row.controller:<12} {row.n_pedestrians:>3} {row.median_ms:9.2f} "
                  f"{row.mean_ms:8.2f} {row.p99_ms:8.2f} {row.max_ms:8.2f} {row.steps:>6}")
        for controller, k in fits.items():
            target = " (target <= 1.5: " + ("met)" if k <= 1.5 else "MISSED)") if (
                controller == "explicit-mpc") else ""
            print(f"  growth exponent of the median, {controller}: {k:.2f}{target}")
        print("50-pedestrian crowd episodes, explicit-mpc, every step timed [ms]")
        for ep in episodes:
            print(f"  seed {ep.seed}: {ep.steps} steps, median {ep.median_ms:.1f}, p99 "
                  f"{ep.p99_ms:.1f}, max {ep.max_ms:.1f}; collided {ep.collided}, passed "
                  f"{ep.passed}, truncated {ep.truncated}; slot overflows {ep.overflow_steps}")
    path = scaling.plot_scale(rows, args.plot)
    print(f"plot: {path}", file=sys.stderr)
    return 0


def _verdict(value_us: float, target_us: float | None) -> str:
    if target_us is None:
        return "no target"
    return f"{'meets' if value_us < target_us else 'MISSES'} target {target_us:.0f} us"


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

    made = _staged(folder, produce)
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


def _staged(folder: StagedFolder, produce: Callable[[Path], T]) -> T | None:
    """``produce(folder.staging)``, then commit the folder; on any error discard it.

    Returns ``None`` after Ctrl-C (said on stderr), leaving the target as it was.
    """
    try:
        made = produce(folder.staging)
        folder.commit()
    except KeyboardInterrupt:
        folder.discard()
        print(f"negotiation: interrupted; nothing written, {str(folder.target)!r} is as it was",
              file=sys.stderr)
        return None
    except BaseException:
        folder.discard()
        raise
    return made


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


def _add_ray_option(parser: argparse.ArgumentParser) -> None:
    """``--ray ADDRESS``: run the episodes as Ray tasks (``negotiation.experiments.executors``)."""
    parser.add_argument("--ray", default=None, metavar="ADDRESS",
                        help="run the episodes as tasks on the Ray cluster at ADDRESS (e.g. "
                             "auto, HOST:6379, ray://HOST:10001; 'local' starts one in this "
                             "process; needs negotiation[ray]); default: local process pool")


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
                       "episodes per configuration (default: 20)")
    bench.add_argument("--no-reference", action="store_true",
                       help="mpc: skip the Ipopt reference")
    bench.add_argument("--tuned", action="store_true",
                       help="mpc: the scenarios' tuned weights instead of the defaults")
    bench.add_argument("--json", action="store_true", help="print the figures as JSON")
    _add_scaling_options(bench)
    bench.set_defaults(handler=_bench)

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
    _add_ray_option(evaluation)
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
    _add_stress_parser(commands)
    _add_sweep_parser(commands)
    return parser


def _stress(args: argparse.Namespace) -> int:
    from pathlib import Path

    from negotiation.experiments.stress import (
        STRESS_CASES,
        StressConfig,
        stress,
        totals_table,
        unshielded,
        write_stress_report,
    )
    from negotiation.scenarios.setup import get_setup

    setup = get_setup(args.scenario)
    if args.no_shield:
        setup = unshielded(setup)
    scenario = setup.scenario
    controllers = [name.strip() for name in args.controllers.split(",") if name.strip()]
    cases = STRESS_CASES
    if args.cases:
        wanted = [name.strip() for name in args.cases.split(",") if name.strip()]
        known = {case.name: case for case in STRESS_CASES}
        unknown = [name for name in wanted if name not in known]
        if unknown:
            raise ValueError(f"unknown stress cases {unknown}; known: {', '.join(known)}")
        cases = tuple(known[name] for name in wanted)
    config = StressConfig(runs=args.runs, seed=args.seed, jobs=args.jobs,
                          progress=not args.quiet)
    from negotiation.experiments.executors import ray_executor

    with ray_executor(args.ray, config.jobs) as executor:
        result = stress(setup, controllers, config, cases, executor=executor)
    out = Path(args.out or Path("results") / "stress" / scenario.name)
    csv_path, md_path = write_stress_report(result, out)
    shield = "on" if scenario.shield.enabled else "OFF"
    print(f"stress suite on {scenario.name} (shield {shield}): {args.runs} runs x "
          f"{len(cases)} cases per controller")
    for name in result.controllers:
        avoidable, total = result.collisions(name)
        print(f"  {name:<16} avoidable collisions {avoidable:>4}   total collisions "
              f"{total:>4}   of {len(result.of(name))} episodes")
    print()
    print(totals_table(result), end="")
    print(f"\nreport {md_path}; episodes {csv_path} ({result.wall_time:.1f} s)")
    return 0


def _add_stress_parser(commands: argparse._SubParsersAction[OneLineParser]) -> None:
    stress = commands.add_parser(
        "stress", help="controllers against adversarial pedestrians; collisions classified",
        description="Play RUNS episodes of every adversarial case with every controller, "
        "classify each collision (who hit whom, impact speed, avoidable by the stated rule) "
        "and write report.md and episodes.csv into --out.")
    stress.add_argument("--scenario", default="crossing", help="scenario (default: crossing)")
    stress.add_argument("--controllers", default="rule-based,implicit-mpc,explicit-mpc",
                        help="comma-separated vehicle controllers (default: the paper's three)")
    stress.add_argument("--runs", type=integer_at_least(1), default=100,
                        help="runs per case and controller (default: 100)")
    stress.add_argument("--seed", type=integer_at_least(0), default=0,
                        help="base seed (default: 0)")
    stress.add_argument("--cases", default=None,
                        help="comma-separated cases (default: all; e.g. 'liar,adversary x3')")
    stress.add_argument("--jobs", type=integer_at_least(1), default=2, metavar="J",
                        help="worker processes (default: 2; 1: no workers)")
    _add_ray_option(stress)
    stress.add_argument("--out", metavar="DIR", default=None,
                        help="output folder (default: results/stress/<scenario>)")
    stress.add_argument("--no-shield", action="store_true",
                        help="switch the env's safety shield off (for comparisons)")
    stress.add_argument("--quiet", action="store_true", help="no progress bar")
    stress.set_defaults(handler=_stress)


def _sweep(args: argparse.Namespace) -> int:
    from pathlib import Path

    from negotiation.experiments.executors import ray_executor
    from negotiation.experiments.result_folder import StagedFolder
    from negotiation.experiments.sweep import (
        KNOBS,
        SweepConfig,
        SweepFiles,
        SweepResult,
        parse_knob,
        sweep,
        sweep_command,
        write_sweep,
    )
    from negotiation.scenarios.setup import get_setup

    setup = get_setup(args.scenario)
    controllers = [name.strip() for name in args.controllers.split(",") if name.strip()]
    knobs = [parse_knob(text) for text in args.knob] if args.knob else list(KNOBS)
    config = SweepConfig(runs=args.runs, seed=args.seed, jobs=args.jobs, progress=not args.quiet)
    out = Path(args.out)
    folder = StagedFolder.open(out, force=args.force)  # before any episode is played
    command = sweep_command(setup.name, controllers, knobs, config, args.ray, args.out)

    def produce(staging: Path) -> tuple[SweepResult, SweepFiles]:
        with ray_executor(args.ray, config.jobs) as executor:
            result = sweep(setup, controllers, knobs, config, executor=executor)
        return result, write_sweep(result, staging, command)

    made = _staged(folder, produce)
    if made is None:
        return 130
    result, files = made
    print(f"sweep on {setup.name}: {result.evaluations} points x {len(result.controllers)} "
          f"controllers x {config.runs} runs ({result.wall_time:.1f} s)")
    print(f"report {out / files.report_md.name}; points {out / files.points_csv.name}; paired "
          f"{out / files.paired_csv.name}; plots "
          f"{', '.join(path.name for path in files.pngs)}")
    return 0


def _add_sweep_parser(commands: argparse._SubParsersAction[OneLineParser]) -> None:
    sweep = commands.add_parser(
        "sweep", help="sensitivity study: J per controller over the paper's open choices",
        description="One at a time around the scenario: every level of every knob is an "
        "evaluation with the same episode seeds; writes points.csv, paired.csv, report.md "
        "and PNG plots into --out.")
    sweep.add_argument("--scenario", default="paper-sfm", help="base scenario (default: "
                       "paper-sfm)")
    sweep.add_argument("--controllers", default="rule-based,implicit-mpc,explicit-mpc",
                       help="comma-separated vehicle controllers (default: the paper's three)")
    sweep.add_argument("--knob", action="append", default=None, metavar="NAME[=V1,V2,...]",
                       help="a knob to sweep, over its default or the given levels; repeat "
                            "for several (default: all six: ped_character, v_ped_ref, d_min, "
                            "constant_speed_share, intention_noise, observation_noise)")
    sweep.add_argument("--runs", type=integer_at_least(2), default=20,
                       help="runs per point and controller (default: 20)")
    sweep.add_argument("--seed", type=integer_at_least(0), default=0,
                       help="base seed of every point (default: 0)")
    sweep.add_argument("--jobs", type=integer_at_least(1), default=2, metavar="J",
                       help="worker processes (default: 2; 1: no workers)")
    _add_ray_option(sweep)
    sweep.add_argument("--out", metavar="DIR", default="results/sweep",
                       help="output folder (default: results/sweep)")
    sweep.add_argument("--force", action="store_true",
                       help="replace an earlier result in --out; without it such a folder is "
                            "refused")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=_sweep)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``negotiation`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    return run_guarded(lambda: int(args.handler(args)))


if __name__ == "__main__":
    sys.exit(main())
