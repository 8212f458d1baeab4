"""The ``negotiation stress`` and ``negotiation sweep`` commands."""

from __future__ import annotations

import argparse

from negotiation.apps.cli_common import add_ray_option, staged
from negotiation.apps.cli_errors import OneLineParser, integer_at_least


def stress_command(args: argparse.Namespace) -> int:
    """``negotiation stress``: the adversarial suite over the chosen controllers and cases."""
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


def add_stress_parser(commands: argparse._SubParsersAction[OneLineParser]) -> None:
    """Add the ``stress`` command and its options to ``commands``."""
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
    add_ray_option(stress)
    stress.add_argument("--out", metavar="DIR", default=None,
                        help="output folder (default: results/stress/<scenario>)")
    stress.add_argument("--no-shield", action="store_true",
                        help="switch the env's safety shield off (for comparisons)")
    stress.add_argument("--quiet", action="store_true", help="no progress bar")
    stress.set_defaults(handler=stress_command)


def sweep_command(args: argparse.Namespace) -> int:
    """``negotiation sweep``: the one-at-a-time sensitivity study and its plots."""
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

    made = staged(folder, produce)
    if made is None:
        return 130
    result, files = made
    print(f"sweep on {setup.name}: {result.evaluations} points x {len(result.controllers)} "
          f"controllers x {config.runs} runs ({result.wall_time:.1f} s)")
    print(f"report {out / files.report_md.name}; points {out / files.points_csv.name}; paired "
          f"{out / files.paired_csv.name}; plots "
          f"{', '.join(path.name for path in files.pngs)}")
    return 0


def add_sweep_parser(commands: argparse._SubParsersAction[OneLineParser]) -> None:
    """Add the ``sweep`` command and its options to ``commands``."""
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
    add_ray_option(sweep)
    sweep.add_argument("--out", metavar="DIR", default="results/sweep",
                       help="output folder (default: results/sweep)")
    sweep.add_argument("--force", action="store_true",
                       help="replace an earlier result in --out; without it such a folder is "
                            "refused")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=sweep_command)
