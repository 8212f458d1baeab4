"""Benchmarks that print figures: the env's step time, the social force model."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from negotiation.actions import VEHICLE
from negotiation.agents.protocol import Agent, pedestrian_action, vehicle_action
from negotiation.agents.social_force import (
    SfmState,
    SocialForceParams,
    VehicleSnapshot,
    initial_state,
    predict_positions,
    sample_pedestrians,
    sfm_step,
    vectorised_step,
)
from negotiation.env import SharedSpaceEnv
from negotiation.scenarios import get_scenario


@dataclass(frozen=True, slots=True)
class StepTiming:
    """Step time of the env without recording."""

    n_pedestrians: int
    steps: int
    median_us: float
    mean_us: float
    p99_us: float


def bench_env(n_pedestrians: int, steps: int = 20_000, seed: int = 0) -> StepTiming:
    """Time ``env.step`` with fixed, valid actions (agents' decisions excluded)."""
    scenario = get_scenario("crossing")
    env = SharedSpaceEnv(scenario, n_pedestrians=n_pedestrians)
    horizon = env.scenario.plan_horizon
    plan = np.zeros((horizon, 2))
    actions = {VEHICLE: vehicle_action(1.0, plan=plan, horizon=horizon)}
    for name in env.pedestrian_agents:
        actions[name] = pedestrian_action([0.0, 1.2], intention=0.8, plan=plan, horizon=horizon)
    durations = np.empty(steps)
    clock = time.perf_counter
    env.reset(seed=seed)
    for i in range(steps):
        if not env.agents:
            env.reset()
        live = {name: actions[name] for name in env.agents}
        start = clock()
        env.step(live)
        durations[i] = clock() - start
    micro = durations * 1e6
    return StepTiming(
        n_pedestrians=n_pedestrians,
        steps=steps,
        median_us=float(np.median(micro)),
        mean_us=float(micro.mean()),
        p99_us=float(np.percentile(micro, 99)),
    )


@dataclass(frozen=True, slots=True)
class CallTiming:
    """Median wall time of one call."""

    what: str
    n_pedestrians: int
    median_us: float
    target_us: float | None


def _median_call_us(call: Callable[[], object], calls: int, batch: int = 10) -> float:
    for _ in range(20):
        call()  # warm up
    samples = np.empty(max(calls // batch, 1))
    clock = time.perf_counter
    for i in range(samples.size):
        start = clock()
        for _ in range(batch):
            call()
        samples[i] = (clock() - start) / batch
    return float(np.median(samples) * 1e6)


def _crowd(n: int, rng: np.random.Generator, params: SocialForceParams) -> SfmState:
    """``n`` pedestrians spread over 20 m before the kerb, walking towards the road."""
    positions = np.column_stack((rng.uniform(-10, 10, n), rng.uniform(-6.0, -2.5, n)))
    goals = np.column_stack((positions[:, 0], np.full(n, 6.0)))
    velocities = np.column_stack((np.zeros(n), rng.normal(1.4, 0.1, n)))
    speeds, gaps = sample_pedestrians(rng, n, params)
    return initial_state(
        positions, goals, np.ones(n, dtype=bool), speeds, gaps, params, velocities=velocities
    )


def bench_pedestrians(calls: int = 2000, seed: int = 0) -> list[CallTiming]:
    """Time ``sfm_step`` for 1 and 50 pedestrians and a 30-step ``predict_positions``.

    Also ``vectorised_step`` for 50, the numpy definition that ``sfm_step``'s
    compiled kernel replaces (no target: it is the reference, not the hot path).
    """
    rng = np.random.default_rng(seed)
    params = SocialForceParams()
    vehicle = VehicleSnapshot(-12.5, 6.0)
    rows = []
    targets: dict[int, float | None] = {1: None, 50: 100.0}
    for n, target in targets.items():
        crowd = _crowd(n, rng, params)

        def step(crowd: SfmState = crowd) -> SfmState:
            return sfm_step(crowd, vehicle, params, 0.1)

        rows.append(CallTiming("sfm_step", n, _median_call_us(step, calls), target))

    def numpy_step(crowd: SfmState = crowd) -> SfmState:
        return vectorised_step(crowd, vehicle, params, 0.1)

    rows.append(CallTiming("vectorised_step (numpy)", n, _median_call_us(numpy_step, calls), None))
    alone = _crowd(1, rng, params)
    rows.append(CallTiming(
        "predict_positions (30 steps)", 1,
        _median_call_us(lambda: predict_positions(alone, vehicle, params, 0.1, 30), calls // 2),
        100.0,
    ))
    return rows


@dataclass(frozen=True, slots=True)
class MpcTiming:
    """Closed-loop solve times and score of one MPC configuration."""

    variant: str  # explicit | explicit-mixed
    solver: str  # fast | reference
    tuned: bool  # the scenario's tuned weights (else the defaults)
    scenario: str
    episodes: int
    solves: int
    median_ms: float
    p99_ms: float
    mean_j: float
    fallbacks: int
    collisions: int


def bench_mpc(seeds: int = 20, reference: bool = True, tuned: bool = False) -> list[MpcTiming]:
    """Closed-loop episodes of ``paper-sfm`` (and ``paper-mixed`` for the mixed variant).

    The explicit MPC runs with the default weights (``tuned``: the scenario's
    shipped ones), once with the fast solver and once with the Ipopt reference on
    the same NLP (``ReferenceIpoptProblem``). Every
    configuration plays the same ``seeds`` episodes; the solve time is the wall
    time of the MPC's ``solve`` (all its multistart attempts) per step.
    """
    from negotiation.agents.mpc.config import MpcConfig, build_mpc
    from negotiation.agents.protocol import Seat
    from negotiation.agents.registry import pedestrian_factory
    from negotiation.rollout import run_episode
    from negotiation.scenarios.setup import get_setup

    solvers = ("fast", "reference") if reference else ("fast",)
    configurations = [
        (variant, scenario_name, solver)
        for variant, scenario_name in (("explicit", "paper-sfm"), ("explicit-mixed", "paper-mixed"))
        for solver in solvers
    ]
    rows = []
    for variant, scenario_name, solver in configurations:
        setup = get_setup(scenario_name)
        env = SharedSpaceEnv(setup.scenario)
        vehicle = build_mpc(env.scenario, "explicit", setup.config_as("explicit-mpc", MpcConfig),
                            solver=solver, tuned=tuned)
        model = setup.pedestrian_model
        pedestrian = pedestrian_factory(model)(
            Seat("pedestrian_0", env.scenario, setup.config_for(model))
        )
        times: list[float] = []
        scores = []
        fallbacks = collisions = 0
        for seed in range(seeds):
            metrics = run_episode(env, {VEHICLE: vehicle, "pedestrian_0": pedestrian}, seed)
            times.extend(vehicle.solve_times)
            scores.append(metrics.j_overall)
            fallbacks += metrics.fallbacks
            collisions += int(metrics.collided)
        millis = np.array(times) * 1e3
        rows.append(MpcTiming(
            variant=variant, solver=solver, tuned=tuned, scenario=scenario_name, episodes=seeds,
            solves=int(millis.size), median_ms=float(np.median(millis)),
            p99_ms=float(np.percentile(millis, 99)), mean_j=float(np.mean(scores)),
            fallbacks=fallbacks, collisions=collisions,
        ))
    return rows


@dataclass(frozen=True, slots=True)
class RecordingCost:
    """The same episodes of one controller, timed in blocks with and without recording."""

    controller: str
    scenario: str
    episodes: int  # seeds, each played once per round and kind
    rounds: int
    block: int  # seeds per block
    steps: int  # of the seeds' episodes, once each
    unrecorded_ms: float  # mean wall time per episode
    recorded_ms: float  # the same, each episode recorded to a file (Recorder.to_file)
    ratio: float  # recorded / unrecorded, over all blocks
    ratio_quartiles: tuple[float, float]  # first and third quartile of the blocks' ratios
    # recorded / unrecorded process CPU time (all threads): the work, without the waits
    cpu_ratio: float
    target_ratio: float | None


RECORDING_KINDS = ("unrecorded", "recorded")
"""The blocks of ``bench_recording``: no recorder; each episode recorded to its own file."""


def bench_recording(
    episodes: int = 20,
    controllers: tuple[str, ...] = ("rule-based", "explicit-mpc"),
    scenario: str = "paper-sfm",
    rounds: int = 4,
    block: int = 4,
    targets: dict[str, float] | None = None,
) -> list[RecordingCost]:
    """Time short blocks of the same seeds, unrecorded and recorded to ``.rrd`` files.

    The seeds ``0 .. episodes - 1`` go in blocks of ``block``; each round plays every block
    unrecorded and recorded (``Recorder.to_file`` to ``close``, a file per episode), in an
    order that turns block by block. A block holds what its episodes leave behind, which a
    neighbouring episode of the other kind would otherwise absorb (alternating single
    episodes hid about a tenth of the recording's cost in the unrecorded ones); short
    interleaved blocks see the same machine speed (a shared machine drifts within
    seconds). One warm-up block of each kind per controller is not timed. Files go to a
    temporary folder removed afterwards.
    """
    import tempfile

    from negotiation.rollout import build_agents
    from negotiation.scenarios.setup import get_setup

    targets = {"explicit-mpc": 1.2} if targets is None else targets
    blocks = [range(first, min(first + block, episodes)) for first in range(0, episodes, block)]
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-recording-") as folder:
        for controller in controllers:
            setup = get_setup(scenario)
            env = SharedSpaceEnv(setup.scenario)
            agents = build_agents(env, controller, setup=setup)
            files = Path(folder) / controller
            for kind in RECORDING_KINDS:
                _timed_block(kind, env, agents, blocks[0], files / "warm-up")
            times = {kind: np.empty((rounds, len(blocks))) for kind in RECORDING_KINDS}
            cpu = dict.fromkeys(RECORDING_KINDS, 0.0)
            steps = 0  # of the seeds' episodes, counted in the first round's unrecorded blocks
            for r in range(rounds):
                for b, seeds in enumerate(blocks):
                    turn = r * len(blocks) + b
                    for kind in RECORDING_KINDS[:: 1 if turn % 2 == 0 else -1]:
                        started = time.process_time()
                        times[kind][r, b], played_steps = _timed_block(
                            kind, env, agents, seeds, files / f"{kind}-{r}-{b}")
                        cpu[kind] += time.process_time() - started
                        steps += played_steps if r == 0 and kind == "unrecorded" else 0
            plain = times["unrecorded"]
            per_block = (times["recorded"] / plain).ravel()
            played = rounds * episodes
            rows.append(RecordingCost(
                controller=controller, scenario=scenario, episodes=episodes, rounds=rounds,
                block=block, steps=steps,
                unrecorded_ms=float(plain.sum() / played * 1e3),
                recorded_ms=float(times["recorded"].sum() / played * 1e3),
                ratio=float(times["recorded"].sum() / plain.sum()),
                ratio_quartiles=(float(np.percentile(per_block, 25)),
                                 float(np.percentile(per_block, 75))),
                cpu_ratio=cpu["recorded"] / cpu["unrecorded"],
                target_ratio=targets.get(controller),
            ))
    return rows


def _timed_block(
    kind: str, env: SharedSpaceEnv, agents: Mapping[str, Agent], seeds: range, folder: Path,
) -> tuple[float, int]:
    """Wall time [s] and steps of the episodes of ``seeds``, recorded as ``kind`` says.

    Recorded episodes go to a file each in ``folder``.
    """
    from negotiation.recording import Recorder
    from negotiation.rollout import run_episode

    start = time.perf_counter()
    steps = 0
    for seed in seeds:
        recorder = None if kind == "unrecorded" else Recorder.to_file(folder / f"{seed}.rrd")
        env.recorder = recorder
        run_episode(env, agents, seed)
        steps += env.world.step
        env.recorder = None
        if recorder is not None:
            recorder.close()
    return time.perf_counter() - start, steps
