"""A play session without a window: its attempts, their step history, and saving each one.

An attempt is one episode of the scenario with one pedestrian, the ``KeyboardPedestrian``
whose keys the app presses, seeded as ``negotiation run --seed`` seeds an episode
(``negotiation.seeding.start_episode``), so its saved inputs replay exactly. Every attempt
with at least one step is saved into its own folder — the first into ``out``, each restart
into ``out/attempt-<k>`` — as

- ``run.rrd``: the Rerun recording of the env;
- ``inputs.toml``: what the pedestrian sent, one timeline entry per step, which
  ``negotiation run --pedestrian replay:PATH`` replays exactly;
- ``fig4.png``: the Fig. 4-style plot of the run (``negotiation.apps.fig4``).

An attempt quit before its first step leaves no file and no folder the session created.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np

from negotiation.actions import VEHICLE, pedestrian_name
from negotiation.agents.keyboard import KeyboardPedestrian
from negotiation.agents.protocol import Agent, Seat
from negotiation.agents.registry import vehicle_factory
from negotiation.agents.scripted import save_script
from negotiation.apps.fig4 import Fig4Trace, plot_fig4
from negotiation.apps.play_params import PlayParams
from negotiation.env import Observation, SharedSpaceEnv
from negotiation.observers import StepRecord
from negotiation.recording import Recorder
from negotiation.scenarios.setup import get_setup
from negotiation.seeding import start_episode

PEDESTRIAN = pedestrian_name(0)
DEFAULT_OUT_ROOT = Path("results") / "play"


class _TappedRecorder(Recorder):
    """A Rerun recorder that also keeps every step record: the app's per-step history."""

    def __init__(self, recorder: Recorder) -> None:
        super().__init__(recorder.stream)
        self.records: list[StepRecord] = []

    def log_step(self, record: StepRecord) -> None:
        """Keep the record, then record it."""
        self.records.append(record)
        super().log_step(record)


@dataclass(frozen=True, slots=True)
class SavedRun:
    """Where one attempt was saved and how to replay it.

    Attributes:
        folder: the attempt's folder.
        recording: the Rerun recording ``run.rrd``.
        inputs: the pedestrian's timeline ``inputs.toml``.
        figure: the Fig. 4-style plot ``fig4.png``.
        finished: the episode ended (passed, collision or time limit) before saving.
        metrics: the episode metrics (``EpisodeMetrics.as_dict``) if finished.
        replay_command: the command line that replays the attempt.

    """

    folder: Path
    recording: Path
    inputs: Path
    figure: Path
    finished: bool
    metrics: dict[str, object] | None
    replay_command: str

    def describe(self) -> str:
        """A few lines for the terminal: files, outcome, replay command."""
        lines = [f"saved {self.folder}/: run.rrd, inputs.toml, fig4.png"]
        if self.metrics is not None:
            outcome = "collision" if self.metrics["collided"] else (
                "time limit" if self.metrics["truncated"] else "vehicle passed")
            lines.append(f"  {outcome}, J = {self.metrics['j_overall']:.3f}, "
                         f"TTC_min = {self.metrics['ttc_min']:.3f} s")
        else:
            lines.append("  episode unfinished: a replay continues with the last input")
        lines.append(f"  replay: {self.replay_command}")
        return "\n".join(lines)


@dataclass(slots=True)
class Attempt:
    """The episode being played."""

    number: int  # 1, 2, ... in the order played
    folder: Path
    env: SharedSpaceEnv
    recorder: _TappedRecorder
    vehicle: Agent
    observations: dict[str, Observation]
    trail: list[tuple[float, float]] = field(default_factory=list)  # [m] pedestrian positions
    saved: SavedRun | None = None

    @property
    def records(self) -> list[StepRecord]:
        """Every step so far."""
        return self.recorder.records

    @property
    def over(self) -> bool:
        """The episode has ended."""
        return not self.env.agents


class PlaySession:
    """The attempts of one play session: step the current one, restart, save; no window.

    Attributes:
        pedestrian: the keyboard pedestrian of every attempt (the app presses its keys).
        attempt: the attempt being played (the first one starts when the session is built).
        saved: every attempt saved so far.

    """

    def __init__(
        self,
        controller: str,
        *,
        scenario: str = "crossing",
        seed: int = 0,
        out: str | Path | None = None,
        params: PlayParams | None = None,
    ) -> None:
        """Resolve the controller and scenario and start the first attempt.

        Args:
            controller: vehicle controller name, resolved by ``vehicle_factory``.
            scenario: registered scenario name; played with one pedestrian.
            seed: episode seed of every attempt (as ``negotiation run --seed``).
            out: folder of the saved run; default ``results/play/<timestamp>``.
            params: the key steps of the keyboard pedestrian.

        Raises:
            ValueError: unknown controller or scenario.

        """
        self.controller = controller
        self.scenario_name = scenario
        self.setup = get_setup(scenario)
        self.scenario = self.setup.scenario
        self.vehicle_factory = vehicle_factory(controller)
        self.seed = seed
        self.out = Path(out) if out is not None else (
            DEFAULT_OUT_ROOT / datetime.now().strftime("%Y%m%d-%H%M%S"))
        # the folders that saving will create (removed again if nothing is played)
        self.created_folders = {
            folder for folder in (self.out, *self.out.parents) if not folder.exists()
        }
        keys = params or PlayParams()
        self.pedestrian = KeyboardPedestrian(
            self.scenario,
            speed_step=keys.speed_step,
            heading_step=keys.heading_step,
            intention_step=keys.intention_step,
        )
        self.saved: list[SavedRun] = []
        self.attempt = self._new_attempt()

    def step(self) -> None:
        """One env step: both agents act on their observations; save when the episode ends."""
        attempt = self.attempt
        observations = attempt.observations
        actions = {
            VEHICLE: attempt.vehicle.act(observations[VEHICLE]),
            PEDESTRIAN: self.pedestrian.act(observations[PEDESTRIAN]),
        }
        attempt.observations, *_ = attempt.env.step(actions)
        position = attempt.env.world.positions[0]
        attempt.trail.append((float(position[0]), float(position[1])))
        if attempt.over:
            self._save(attempt)

    def restart(self) -> None:
        """Save the attempt so far (if it has steps) and start a new one from the same seed."""
        self._save(self.attempt)
        self.attempt = self._new_attempt()

    def close(self) -> None:
        """Save the current attempt (if it has steps; else remove its empty folders)."""
        self._save(self.attempt)

    def _new_attempt(self) -> Attempt:
        number = len(self.saved) + 1
        folder = self.out if number == 1 else self.out / f"attempt-{number}"
        folder.mkdir(parents=True, exist_ok=True)
        recorder = _TappedRecorder(Recorder.to_file(folder / "run.rrd"))
        env = SharedSpaceEnv(self.scenario, n_pedestrians=1, recorder=recorder)
        vehicle = self.vehicle_factory(
            Seat(VEHICLE, env.scenario, self.setup.config_for(self.controller))
        )
        observations = start_episode(env, {VEHICLE: vehicle, PEDESTRIAN: self.pedestrian},
                                     self.seed)
        return Attempt(number=number, folder=folder, env=env, recorder=recorder, vehicle=vehicle,
                       observations=observations)

    def replay_command(self, inputs: Path) -> str:
        """The ``negotiation run`` command line that replays ``inputs``."""
        return (
            f"negotiation run --scenario {self.scenario_name} --seed {self.seed} "
            f"--vehicle {self.controller} --pedestrians 1 --pedestrian replay:{inputs} --json"
        )

    def _save(self, attempt: Attempt) -> None:
        if attempt.saved is not None:
            return
        attempt.recorder.close()
        recording = attempt.folder / "run.rrd"
        if not attempt.records:  # nothing played: leave no empty run behind
            recording.unlink(missing_ok=True)
            self._remove_empty_folders(attempt.folder)
            return
        inputs = attempt.folder / "inputs.toml"
        figure = attempt.folder / "fig4.png"
        metrics = attempt.env.episode_metrics
        summary = metrics.as_dict() if metrics is not None else None
        command = self.replay_command(inputs)
        header = [
            "Pedestrian inputs of a `negotiation play` run: one timeline entry per env step",
            "(t = observed time [s], the velocity [m/s], intention and decision sent).",
            f"scenario = {self.scenario_name}",
            f"seed = {self.seed}",
            f"controller = {self.controller}",
            f"pedestrians = 1, dt = {self.scenario.dt} s, steps = {len(attempt.records)}",
        ]
        if summary is not None:
            header.append(f"finished: j_overall = {summary['j_overall']!r}, "
                          f"ttc_min = {summary['ttc_min']!r}, collided = {summary['collided']}")
        else:
            header.append("unfinished: a replay continues with the last entry")
        header.append(f"replay: {command}")
        save_script(inputs, self.pedestrian.timeline(), comment="\n".join(header))
        plot_fig4(self.trace(attempt), figure,
                  title=f"{self.scenario_name}, seed {self.seed}, controller {self.controller}")
        attempt.saved = SavedRun(folder=attempt.folder, recording=recording, inputs=inputs,
                                 figure=figure, finished=summary is not None, metrics=summary,
                                 replay_command=command)
        self.saved.append(attempt.saved)

    def _remove_empty_folders(self, folder: Path) -> None:
        """Remove ``folder`` and the parents this session created, as long as they are empty."""
        removable = folder != self.out or folder in self.created_folders  # attempt-k: ours
        while removable:
            try:
                folder.rmdir()
            except OSError:  # not empty (a screenshot, an earlier attempt): keep it
                return
            folder = folder.parent
            removable = folder in self.created_folders

    def trace(self, attempt: Attempt | None = None) -> Fig4Trace:
        """The per-step history of an attempt (default: the current one) for Fig. 4."""
        attempt = attempt or self.attempt
        records = attempt.records
        if not records:
            raise ValueError("no step played yet: nothing to plot")
        initial = attempt.env.initial_state
        return Fig4Trace(
            time=np.array([r.world.time for r in records]),
            pedestrian_velocity=np.array([r.world.velocities[0] for r in records]),
            intention=np.array([r.pedestrians.intention[0] for r in records]),
            vehicle_speed=np.array([r.world.vehicle.speed for r in records]),
            vehicle_acceleration=np.array([r.world.vehicle.acceleration for r in records]),
            zones=np.array([int(r.world.zones[0]) for r in records], dtype=np.int64),
            initial_zone=int(self.scenario.zones.zone_of(initial.positions[0])),
            initial_vehicle_speed=float(initial.vehicle.speed),
        )
