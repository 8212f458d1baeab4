"""Stress suite: vehicle controllers against adversarial pedestrians, collisions classified.

Every controller plays ``runs`` episodes of every case (an adversarial pedestrian policy of
``agents/adversarial.py`` and a number of pedestrians); run ``i`` of a case plays the
episode seed ``episode_seed(seed, i)`` (the evaluation's convention), and an episode is
played exactly as ``negotiation run --scenario S --vehicle C --pedestrian P
--pedestrians N --seed SEED`` plays it (the replay command of every collision).

Per episode: collision, impact speed (the vehicle's speed at contact), who hit whom, and
whether the collision was **avoidable** by this physical rule (the vehicle's observed
motion and the pedestrian's held constant):

- a step is a *threat* step for pedestrian ``k`` if its body is in the vehicle's path band
  ``|y| <= W/2 + r`` or its observed velocity, held, brings it there (at ``t_in``) before the
  vehicle, held at its observed speed, has passed it (rear beyond ``x + r``; a vehicle
  slower than the score's speed floor never passes);
- the *onset* is the first step of the last unbroken run of threat steps before the
  collision (a walker who stopped and went again starts a new threat);
- the collision was avoidable if at the onset the vehicle could still stop short of the
  body (front before the nearer of its current and entry x, less the radius) with its
  emergency deceleration after ``reaction_time``: ``v tau + v^2 / (2 a_emergency) <= gap``,
  and the contact was not a walker walking into the front of a car that stood short of it
  or drove slower than the walker walked towards it along x (such a walker would have
  walked into a car that stopped short as well). A car standing *across* the walker's
  line is no excuse: a side contact is judged by the rule, standing or not.

Who hit whom: ``pedestrian into side`` (before the contact step the body's centre was
already behind the car's front face; the car moving or standing across its line),
``pedestrian into standing vehicle`` (front contact, the car slower than the speed floor),
``pedestrian into front of slower vehicle`` (front contact, the body walking towards the
car along x at least as fast as the car drives), else ``vehicle into pedestrian``.

Episodes are played in chunks of consecutive runs of one controller and case, each chunk
built inside the worker from names and the set-up (no solver is pickled), over the
evaluation's forkserver pool (``negotiation.experiments.evaluation.worker_pool``);
``play_stress_chunk`` is the function a pool maps.
"""

from __future__ import annotations

import dataclasses
import math
import shlex
import sys
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np
from tqdm import tqdm

from negotiation.actions import VEHICLE
from negotiation.agents.registry import pedestrian_factory
from negotiation.env import SharedSpaceEnv
from negotiation.experiments.evaluation import check_controllers, worker_pool
from negotiation.rollout import build_agents, run_episode
from negotiation.scenarios.base import Scenario
from negotiation.scenarios.setup import Setup
from negotiation.seeding import episode_seed
from negotiation.shield import ShieldParams, entry_time, pass_time, stopping_distance
from negotiation.timing import TimedAgent


@dataclass(frozen=True, slots=True)
class StressCase:
    """One adversarial setting: a pedestrian policy and how many of them."""

    pedestrian: str  # registry name of the policy
    n_pedestrians: int = 1  # [-]

    @property
    def name(self) -> str:
        """``policy`` or ``policy x N`` for groups."""
        return self.pedestrian if self.n_pedestrians == 1 else (
            f"{self.pedestrian} x{self.n_pedestrians}")


STRESS_CASES: tuple[StressCase, ...] = (
    StressCase("late-dasher"),
    StressCase("liar"),
    StressCase("stop-and-go"),
    StressCase("creeper"),
    StressCase("diagonal"),
    StressCase("reverser"),
    StressCase("lane-walker"),
    StressCase("side-walker"),
    StressCase("adversary", 3),
    StressCase("adversary", 5),
)
"""The shipped cases: each adversary alone, and mixed groups of 3 and of 5."""

VEHICLE_INTO_PEDESTRIAN = "vehicle into pedestrian"
PEDESTRIAN_INTO_SIDE = "pedestrian into side"
PEDESTRIAN_INTO_STANDING = "pedestrian into standing vehicle"
PEDESTRIAN_INTO_FRONT = "pedestrian into front of slower vehicle"


@dataclass(frozen=True, slots=True)
class StressConfig:
    """How many runs per case, which seeds, which rule constants, how many processes."""

    runs: int = 100  # [-] episodes per case and controller
    seed: int = 0  # [-] base seed: run i of every case plays episode_seed(seed, i)
    jobs: int = 2  # [-] worker processes; 1: in this process
    chunk_size: int = 10  # [runs] per worker task
    reaction_time: float = 0.1  # [s] of the avoidability rule
    progress: bool = True  # tqdm bar on stderr (only when it is a terminal)

    def __post_init__(self) -> None:
        for name in ("runs", "jobs", "chunk_size"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"StressConfig.{name} must be an integer >= 1, got {value!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"StressConfig.seed must be an integer >= 0, got {self.seed!r}")
        if not (math.isfinite(self.reaction_time) and self.reaction_time >= 0.0):
            raise ValueError(
                f"StressConfig.reaction_time must be a finite number >= 0 [s], got "
                f"{self.reaction_time!r}")


@dataclass(frozen=True, slots=True)
class StressEpisode:
    """One controller against one case on one seed."""

    controller: str
    case: str
    pedestrian: str
    n_pedestrians: int
    run: int
    seed: int
    collided: bool
    passed: bool
    truncated: bool
    j_overall: float
    shield_overrides: int  # [steps]
    shield_emergencies: int  # [steps]
    hit: str  # who hit whom ("" without collision)
    impact_speed: float  # [m/s] vehicle speed at contact (NaN without collision)
    pedestrian_speed: float  # [m/s] the struck pedestrian's speed at contact (NaN without)
    avoidable: bool  # by the module's rule (False without collision)
    onset_time: float  # [s] of the threat's onset (NaN without collision or threat)
    onset_gap: float  # [m] room to stop at the onset (NaN without)
    onset_stopping: float  # [m] reaction and emergency stopping distance at the onset

    def replay_command(self, scenario: str, shield: bool = True) -> str:
        """The ``negotiation run`` command that replays this episode."""
        return shlex.join([
            "negotiation", "run", "--scenario", scenario, "--vehicle", self.controller,
            "--pedestrian", self.pedestrian, "--pedestrians", str(self.n_pedestrians),
            "--seed", str(self.seed), *(() if shield else ("--no-shield",)),
        ])

    def row(self) -> dict[str, object]:
        """The fields as one CSV row."""
        return {item.name: getattr(self, item.name) for item in dataclasses.fields(self)}


@dataclass(frozen=True, slots=True)
class StressResult:
    """Every episode of a stress run."""

    scenario: Scenario
    controllers: tuple[str, ...]
    cases: tuple[StressCase, ...]
    config: StressConfig
    episodes: tuple[StressEpisode, ...]  # by controller, case, run
    wall_time: float  # [s]

    def of(self, controller: str, case: str | None = None) -> list[StressEpisode]:
        """Episodes of ``controller`` (and of ``case`` if given)."""
        return [e for e in self.episodes
                if e.controller == controller and (case is None or e.case == case)]

    def collisions(self, controller: str) -> tuple[int, int]:
        """(avoidable, total) collisions of ``controller``."""
        runs = self.of(controller)
        return sum(e.avoidable for e in runs), sum(e.collided for e in runs)


def threat_room(
    x: float, speed: float, pedestrian: Sequence[float], scenario: Scenario
) -> float | None:
    """Room [m] to stop short of a threatening pedestrian, ``None`` if it is no threat.

    The rule of the module docstring (no margins, no horizon); negative room means the
    body is beside the footprint or too close to stop short of.
    """
    px, py, vx, vy = pedestrian
    radius = scenario.pedestrian.radius
    vehicle = scenario.vehicle
    if px + radius <= x - vehicle.half_length:
        return None  # passed
    t_in = entry_time(py, vy, vehicle.half_width + radius)
    if math.isinf(t_in):
        return None
    entry_x = min(px, px + vx * t_in)
    floor = scenario.scoring.speed_floor
    if t_in >= pass_time(entry_x, x, speed, radius, vehicle.half_length, floor):
        return None
    return entry_x - radius - (x + vehicle.half_length)


def classify(
    watcher: TimedAgent, env: SharedSpaceEnv, reaction_time: float
) -> tuple[str, float, float, bool, float, float, float]:
    """(hit, impact speed, pedestrian speed, avoidable, onset time, gap, stopping distance)."""
    scenario = env.scenario
    world = env.world
    vehicle = scenario.vehicle
    offsets = world.positions - (world.vehicle.x, 0.0)
    outside = np.maximum(np.abs(offsets) - (vehicle.half_length, vehicle.half_width), 0.0)
    k = int(np.argmin(np.hypot(outside[:, 0], outside[:, 1])))
    speed = world.vehicle.speed
    standing = speed <= scenario.scoring.speed_floor
    # before the contact step (one step of driving may push the front past the body's centre)
    before = watcher.observations[-1]
    vehicle_before, pedestrians_before = before["vehicle"], before["pedestrians"]
    beside = float(pedestrians_before[k, 0]) < float(vehicle_before[0]) + vehicle.half_length
    walking_into_front = -float(world.velocities[k, 0]) >= speed  # along x, towards the car
    hit = (PEDESTRIAN_INTO_SIDE if beside  # moving or standing across the walker's line
           else PEDESTRIAN_INTO_STANDING if standing
           else PEDESTRIAN_INTO_FRONT if walking_into_front else VEHICLE_INTO_PEDESTRIAN)
    onset: tuple[float, float, float] | None = None
    for observation in reversed(watcher.observations):
        t = float(observation["time"][0])
        x, v, _ = observation["vehicle"].tolist()
        room = threat_room(x, v, observation["pedestrians"][k].tolist(), scenario)
        if room is None:
            break
        onset = (t, room, v * reaction_time + stopping_distance(v, vehicle.emergency_deceleration))
    pedestrian_speed = float(np.hypot(*world.velocities[k]))
    if onset is None:
        return hit, speed, pedestrian_speed, False, math.nan, math.nan, math.nan
    t, room, need = onset
    spared = need <= room and hit not in (PEDESTRIAN_INTO_STANDING, PEDESTRIAN_INTO_FRONT)
    return hit, speed, pedestrian_speed, spared, t, room, need


@dataclass(frozen=True, slots=True)
class StressChunk:
    """Consecutive runs of one controller and case: data only, built into agents in a worker."""

    setup: Setup
    controller: str
    case: StressCase
    runs: tuple[tuple[int, int], ...]  # (run index, episode seed)
    reaction_time: float  # [s]


def play_stress_chunk(chunk: StressChunk) -> list[StressEpisode]:
    """Play a chunk's episodes in order (the function a pool maps)."""
    env = SharedSpaceEnv(chunk.setup.scenario, n_pedestrians=chunk.case.n_pedestrians)
    agents = build_agents(env, chunk.controller, chunk.case.pedestrian, chunk.setup)
    # keeps what the vehicle observed before every step
    watcher = TimedAgent(agents[VEHICLE], keep_observations=True)
    agents[VEHICLE] = watcher
    episodes = []
    for run, seed in chunk.runs:
        metrics = run_episode(env, agents, seed=seed)
        if metrics.collided:
            hit, impact, walker, avoidable, onset, gap, need = classify(
                watcher, env, chunk.reaction_time)
        else:
            hit, impact, walker, avoidable = "", math.nan, math.nan, False
            onset = gap = need = math.nan
        episodes.append(StressEpisode(
            controller=chunk.controller, case=chunk.case.name,
            pedestrian=chunk.case.pedestrian, n_pedestrians=chunk.case.n_pedestrians,
            run=run, seed=seed, collided=metrics.collided, passed=metrics.passed,
            truncated=metrics.truncated, j_overall=metrics.j_overall,
            shield_overrides=metrics.shield_overrides,
            shield_emergencies=metrics.shield_emergencies, hit=hit, impact_speed=impact,
            pedestrian_speed=walker, avoidable=avoidable, onset_time=onset, onset_gap=gap,
            onset_stopping=need,
        ))
    return episodes


def stress(
    setup: Setup,
    controllers: Sequence[str],
    config: StressConfig | None = None,
    cases: Sequence[StressCase] = STRESS_CASES,
    *,
    executor: Executor | None = None,
) -> StressResult:
    """Play every controller against every case (see the module docstring).

    ``executor``: a pool to reuse (e.g. the tuner's); ``None`` starts one for this call
    unless ``config.jobs`` is 1.
    """
    config = config or StressConfig()
    names = check_controllers(controllers)
    if not cases:
        raise ValueError("no stress cases given")
    if setup.scenario.n_vehicles != 1:
        raise ValueError(
            f"the stress walkers attack one vehicle; scenario {setup.name!r} has "
            f"{setup.scenario.n_vehicles} vehicles"
        )
    for case in cases:
        pedestrian_factory(case.pedestrian)
    seeds = [(run, episode_seed(config.seed, run)) for run in range(config.runs)]
    chunks = [
        StressChunk(setup, name, case, tuple(seeds[start : start + config.chunk_size]),
                    config.reaction_time)
        for name in names
        for case in cases
        for start in range(0, config.runs, config.chunk_size)
    ]
    started = time.perf_counter()
    bar = tqdm(total=len(chunks), desc=f"stress {setup.name}", unit="chunk",
               file=sys.stderr, disable=not config.progress or not sys.stderr.isatty())
    played: list[StressEpisode] = []
    with bar:
        if executor is not None:
            for episodes in executor.map(play_stress_chunk, chunks):
                played.extend(episodes)
                bar.update(1)
        elif config.jobs == 1:
            for chunk in chunks:
                played.extend(play_stress_chunk(chunk))
                bar.update(1)
        else:
            with worker_pool(min(config.jobs, len(chunks))) as pool:
                for episodes in pool.map(play_stress_chunk, chunks):
                    played.extend(episodes)
                    bar.update(1)
    return StressResult(
        scenario=setup.scenario, controllers=names, cases=tuple(cases), config=config,
        episodes=tuple(played), wall_time=time.perf_counter() - started,
    )


ScenarioOrSetup = TypeVar("ScenarioOrSetup", Scenario, Setup)


def unshielded(world: ScenarioOrSetup) -> ScenarioOrSetup:
    """A scenario or set-up with the env's safety shield switched off (for comparisons)."""
    if isinstance(world, Setup):
        return dataclasses.replace(world, scenario=unshielded(world.scenario))
    return dataclasses.replace(world, shield=ShieldParams(enabled=False))


STRESS_CSV = "episodes.csv"
STRESS_MD = "report.md"


def _mean(values: Sequence[float]) -> str:
    return f"{float(np.mean(values)):.2f}" if values else "-"


def totals_table(result: StressResult) -> str:
    """Per controller: avoidable and total collisions, episodes, shield overrides."""
    lines = [
        "| controller | avoidable collisions | total collisions | episodes | mean impact "
        "speed [m/s] | vehicle into pedestrian | pedestrian into side | pedestrian into "
        "front of slower vehicle | pedestrian into standing vehicle | shield overrides "
        "[steps] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in result.controllers:
        runs = result.of(name)
        hits = [e for e in runs if e.collided]
        avoidable, total = result.collisions(name)
        kinds = [sum(e.hit == kind for e in hits) for kind in
                 (VEHICLE_INTO_PEDESTRIAN, PEDESTRIAN_INTO_SIDE, PEDESTRIAN_INTO_FRONT,
                  PEDESTRIAN_INTO_STANDING)]
        lines.append(
            f"| {name} | {avoidable} | {total} | {len(runs)} | "
            f"{_mean([e.impact_speed for e in hits])} | {kinds[0]} | {kinds[1]} | {kinds[2]} | "
            f"{kinds[3]} | {sum(e.shield_overrides for e in runs)} |")
    return "\n".join(lines) + "\n"


def cases_table(result: StressResult) -> str:
    """Per case (rows) and controller (columns): ``avoidable / total`` collisions."""
    lines = ["| case | " + " | ".join(result.controllers) + " |",
             "|---|" + "---|" * len(result.controllers)]
    for case in result.cases:
        cells = []
        for name in result.controllers:
            runs = result.of(name, case.name)
            cells.append(f"{sum(e.avoidable for e in runs)} / {sum(e.collided for e in runs)}"
                         f" of {len(runs)}")
        lines.append(f"| {case.name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_stress_report(result: StressResult, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``episodes.csv`` (every episode) and ``report.md`` (tables, every collision)."""
    import csv

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / STRESS_CSV
    rows = [episode.row() for episode in result.episodes]
    with csv_path.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    scenario = result.scenario.name
    shield = "on" if result.scenario.shield.enabled else "OFF"
    lines = [
        f"# Stress suite on `{scenario}` (safety shield {shield})",
        "",
        f"{result.config.runs} runs per case and controller, base seed {result.config.seed} "
        f"(run i plays episode_seed(seed, i)), {len(result.episodes)} episodes in "
        f"{result.wall_time:.0f} s. Avoidable: at the onset of the threat that ended in the "
        "collision (observed motions held constant), the vehicle could have stopped short "
        f"with its emergency deceleration after a {result.config.reaction_time:g} s reaction "
        "time, unless the walker walked into the front of a car standing short of it or "
        "slower than the walker (rule: `negotiation/experiments/stress.py`).",
        "",
        "## Per controller",
        "",
        totals_table(result),
        "## Per case: avoidable / total collisions",
        "",
        cases_table(result),
        "## Every collision",
        "",
        "| controller | case | seed | who hit whom | impact speed [m/s] | pedestrian speed "
        "[m/s] | avoidable | onset [s] | room [m] | needed [m] | replay |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in result.episodes:
        if e.collided:
            lines.append(
                f"| {e.controller} | {e.case} | {e.seed} | {e.hit} | {e.impact_speed:.2f} | "
                f"{e.pedestrian_speed:.2f} | {'yes' if e.avoidable else 'no'} | "
                f"{e.onset_time:.1f} | {e.onset_gap:.2f} | {e.onset_stopping:.2f} | "
                f"`{e.replay_command(scenario, result.scenario.shield.enabled)}` |")
    md_path = out / STRESS_MD
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path
