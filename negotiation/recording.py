"""Stream a run to Rerun, level by level. The only module that imports ``rerun``.

Entity paths:

- ``world/road``, ``world/near_zone``, ``world/safe_zone`` (static), ``world/vehicle``
  (footprint), ``world/pedestrians`` (bodies with their zone as label);
- ``levels/<level>/<sender>``: one text line per step and level with every
  signal the sender sent and, per receiver, whether it was delivered or dropped;
  tactical plans are also drawn as line strips at ``levels/tactical/<sender>/plan``;
- ``series/…``: scalars on the simulation-time timeline ``sim``: vehicle speed and
  acceleration, pedestrian speeds, TTC, clearance and intention per pedestrian.

A recorder takes an explicit ``rerun.RecordingStream``; with no recorder the env
does no recording work at all.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from negotiation.actions import VEHICLE, pedestrian_name
from negotiation.levels.signals import Ehmi, Level, PedestrianDecision, VehicleDecision
from negotiation.zones import Zone

if TYPE_CHECKING:
    from negotiation.env import StepRecord
    from negotiation.scenarios.base import Scenario
    from negotiation.world import WorldState

APPLICATION_ID = "negotiation"
TIMELINE = "sim"
SCENE_HALF_LENGTH = 30.0  # [m] how far along x the static zones are drawn

ROAD_COLOUR = (90, 90, 90, 255)
NEAR_COLOUR = (230, 170, 40, 90)
SAFE_COLOUR = (60, 170, 90, 60)
VEHICLE_COLOUR = (40, 110, 220, 255)
PEDESTRIAN_COLOURS = {Zone.ROAD: (220, 50, 50, 255), Zone.NEAR: (230, 150, 30, 255),
                      Zone.SAFE: (50, 160, 80, 255)}


def default_blueprint() -> rrb.Blueprint:
    """Top-down world, one panel per level, time series."""
    levels = [
        rrb.TextLogView(origin=f"levels/{level.label}", name=level.label) for level in Level
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(
                    origin="/", contents=["world/**", "levels/tactical/**"], name="top-down"
                ),
                rrb.TimeSeriesView(origin="series", name="time series"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(*levels),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class Recorder:
    """Logs the scenario once and every step to a Rerun recording stream."""

    def __init__(self, stream: rr.RecordingStream) -> None:
        self.stream = stream

    @classmethod
    def to_file(cls, path: str | Path) -> Recorder:
        """Record into an ``.rrd`` file (its folder is created)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        stream = rr.RecordingStream(APPLICATION_ID)
        stream.save(path, default_blueprint=default_blueprint())
        return cls(stream)

    @classmethod
    def spawn(cls) -> Recorder:
        """Record into a newly spawned Rerun viewer."""
        stream = rr.RecordingStream(APPLICATION_ID)
        stream.spawn(default_blueprint=default_blueprint())
        return cls(stream)

    @classmethod
    def in_memory(cls) -> tuple[Recorder, rr.MemoryRecording]:
        """Record into memory (tests); the second value holds the data."""
        stream = rr.RecordingStream(APPLICATION_ID)
        memory = stream.memory_recording()
        return cls(stream), memory

    def close(self) -> None:
        """Flush everything to the sink."""
        self.stream.flush()
        self.stream.disconnect()

    def log_scenario(self, scenario: Scenario, world: WorldState) -> None:
        """Static geometry: road, near and safe zones."""
        log = self.stream.log
        zones = scenario.zones
        half = zones.road_half_width
        edge = zones.near_zone_edge
        far = edge + 3.0
        length = 2 * SCENE_HALF_LENGTH
        log("world/road", rr.Boxes2D(mins=[[-SCENE_HALF_LENGTH, -half]], sizes=[[length, 2 * half]],
                                     colors=[ROAD_COLOUR], labels=["road"]), static=True)
        log("world/near_zone", rr.Boxes2D(
            mins=[[-SCENE_HALF_LENGTH, half], [-SCENE_HALF_LENGTH, -edge]],
            sizes=[[length, edge - half]] * 2, colors=[NEAR_COLOUR] * 2,
            labels=["near zone"] * 2), static=True)
        log("world/safe_zone", rr.Boxes2D(
            mins=[[-SCENE_HALF_LENGTH, edge], [-SCENE_HALF_LENGTH, -far]],
            sizes=[[length, far - edge]] * 2, colors=[SAFE_COLOUR] * 2,
            labels=["safe zone"] * 2), static=True)
        self.stream.set_time(TIMELINE, duration=world.time)
        self._log_bodies(scenario, world)

    def log_step(self, record: StepRecord) -> None:
        """One step: bodies, every level's signals with their delivery, scalars."""
        world = record.world
        scenario = record.scenario
        self.stream.set_time(TIMELINE, duration=world.time)
        self._log_bodies(scenario, world)
        self._log_signals(record)
        self._log_series(record)

    # -- internals --------------------------------------------------------------------

    def _log_bodies(self, scenario: Scenario, world: WorldState) -> None:
        log = self.stream.log
        v = scenario.vehicle
        log("world/vehicle", rr.Boxes2D(centers=[[world.vehicle.x, 0.0]],
                                        half_sizes=[[v.half_length, v.half_width]],
                                        colors=[VEHICLE_COLOUR], labels=[VEHICLE]))
        zones = [Zone(int(z)) for z in world.zones]
        log("world/pedestrians", rr.Points2D(
            world.positions, radii=scenario.pedestrian.radius,
            colors=[PEDESTRIAN_COLOURS[z] for z in zones],
            labels=[f"{pedestrian_name(k)} ({z.name.lower()})" for k, z in enumerate(zones)]))

    def _log_signals(self, record: StepRecord) -> None:
        log = self.stream.log
        sent_v = record.vehicle
        sent_p = record.pedestrians
        open_ = record.delivery.channel_open
        zones = record.zones_at_send
        n = open_.shape[0]

        def status(level: Level, k: int) -> str:
            if open_[k, level]:
                return "delivered"
            return f"dropped: {Zone(int(zones[k])).name.lower()} zone"

        def receivers(level: Level) -> str:
            return "; ".join(f"{pedestrian_name(k)} {status(level, k)}" for k in range(n))

        def text(level: Level, sender: str, message: str, delivered: bool) -> None:
            log(f"levels/{level.label}/{sender}",
                rr.TextLog(message, level="INFO" if delivered else "WARN"))

        def all_open(level: Level) -> bool:
            return bool(open_[:, level].all())

        # vehicle -> every pedestrian
        text(Level.COOPERATION, VEHICLE,
             f"eHMI {Ehmi(sent_v.ehmi).name} -> {receivers(Level.COOPERATION)}",
             all_open(Level.COOPERATION))
        text(Level.STRATEGIC, VEHICLE,
             f"{VehicleDecision(sent_v.decision).name} -> {receivers(Level.STRATEGIC)}",
             all_open(Level.STRATEGIC))
        if sent_v.plan_length:
            text(Level.TACTICAL, VEHICLE,
                 f"plan of {sent_v.plan_length} steps, ends at x = "
                 f"{sent_v.plan[sent_v.plan_length - 1, 0]:.2f} m -> {receivers(Level.TACTICAL)}",
                 all_open(Level.TACTICAL))
            xs = sent_v.plan[: sent_v.plan_length, 0]
            log(f"levels/tactical/{VEHICLE}/plan",
                rr.LineStrips2D([np.column_stack([xs, np.zeros_like(xs)])],
                                colors=[VEHICLE_COLOUR]))
        brake = " EMERGENCY BRAKE" if sent_v.emergency_brake else ""
        text(Level.OPERATIONAL, VEHICLE,
             f"acceleration {sent_v.acceleration:+.2f} m/s^2{brake}", True)

        # each pedestrian -> the vehicle
        for k in range(n):
            name = pedestrian_name(k)
            text(Level.COOPERATION, name,
                 f"intention {sent_p.intention[k]:.2f} -> vehicle {status(Level.COOPERATION, k)}",
                 bool(open_[k, Level.COOPERATION]))
            text(Level.STRATEGIC, name,
                 f"{PedestrianDecision(int(sent_p.decision[k])).name} -> vehicle "
                 f"{status(Level.STRATEGIC, k)}", bool(open_[k, Level.STRATEGIC]))
            length = int(sent_p.plan_length[k])
            if length:
                text(Level.TACTICAL, name,
                     f"path of {length} steps -> vehicle {status(Level.TACTICAL, k)}",
                     bool(open_[k, Level.TACTICAL]))
                log(f"levels/tactical/{name}/plan",
                    rr.LineStrips2D([sent_p.plan[k, :length]],
                                    colors=[PEDESTRIAN_COLOURS[Zone(int(zones[k]))]]))
            vx, vy = sent_p.velocity[k]
            text(Level.OPERATIONAL, name, f"velocity ({vx:+.2f}, {vy:+.2f}) m/s", True)

    def _log_series(self, record: StepRecord) -> None:
        log = self.stream.log
        world = record.world
        log("series/vehicle/speed", rr.Scalars(world.vehicle.speed))
        log("series/vehicle/acceleration", rr.Scalars(world.vehicle.acceleration))
        log("series/vehicle/shield", rr.Scalars(int(record.shield.reason)))  # ShieldReason
        speeds = np.hypot(world.velocities[:, 0], world.velocities[:, 1])
        for k in range(speeds.shape[0]):
            name = pedestrian_name(k)
            log(f"series/pedestrians/{name}/speed", rr.Scalars(float(speeds[k])))
            log(f"series/ttc/{name}", rr.Scalars(float(record.ttc[k])))
            log(f"series/clearance/{name}", rr.Scalars(float(record.clearance[k])))
            log(f"series/intention/{name}", rr.Scalars(float(record.pedestrians.intention[k])))
