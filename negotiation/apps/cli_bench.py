"""The ``negotiation bench`` command: run a benchmark and print its figures."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict


def bench_command(args: argparse.Namespace) -> int:
    """``negotiation bench TARGET``: run one benchmark and print (or dump as JSON) its figures."""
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


def _bench_recording(args: argparse.Namespace) -> int:
    from negotiation.apps.bench import bench_recording

    rows = bench_recording(episodes=args.seeds, rounds=args.rounds)
    if args.json:
        print(json.dumps([asdict(row) for row in rows], indent=2))
        return 0
    print(f"{rows[0].scenario}: seeds 0-{args.seeds - 1} in blocks of {rows[0].block}, each "
          f"block unrecorded "
          f"and recorded to .rrd files, interleaved, {args.rounds} rounds (mean wall time per "
          f"episode; ratio of the total times)")
    for row in rows:
        low, high = row.ratio_quartiles
        verdict = ("" if row.target_ratio is None else
                   f" -> target <= {row.target_ratio}: "
                   f"{'met' if row.ratio <= row.target_ratio else 'MISSED'}")
        print(f"  {row.controller:<13} unrecorded {row.unrecorded_ms:7.2f} ms "
              f"({row.steps / row.episodes:.0f} steps per episode)")
        print(f"      recorded, a file per episode  {row.recorded_ms:7.2f} ms, ratio "
              f"{row.ratio:.3f} (blocks' quartiles {low:.3f}-{high:.3f}){verdict}")
        print(f"      process CPU time, recorded / unrecorded  {row.cpu_ratio:.3f}")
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


def _bench_scaling(args: argparse.Namespace) -> int:
    from negotiation.apps import scaling
    from negotiation.scenarios import get_scenario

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
    episodes = [row for scenario in scaling.CROWD_SCENARIOS
                for row in scaling.crowd_episodes(scenario=scenario)]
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
        print("50-pedestrian crowd episodes, explicit-mpc, every full step timed [ms]")
        for ep in episodes:
            dt_ms = get_scenario(ep.scenario).dt * 1e3
            real_time = "below dt" if ep.max_ms < dt_ms else "ABOVE dt"
            print(f"  {ep.scenario:<13} seed {ep.seed}: {ep.steps} steps, median "
                  f"{ep.median_ms:.1f}, p99 {ep.p99_ms:.1f}, max {ep.max_ms:.1f} ({real_time}); "
                  f"collided {ep.collided}, passed {ep.passed}, truncated {ep.truncated}; "
                  f"slot overflows {ep.overflow_steps}")
    path = scaling.plot_scale(rows, args.plot)
    print(f"plot: {path}", file=sys.stderr)
    return 0


def _verdict(value_us: float, target_us: float | None) -> str:
    if target_us is None:
        return "no target"
    return f"{'meets' if value_us < target_us else 'MISSES'} target {target_us:.0f} us"
