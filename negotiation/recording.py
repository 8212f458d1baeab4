"""Record a run to Rerun, level by level.

With ``recording_*`` and ``viewer``, the only modules importing ``rerun``.

Entity paths (all on the simulation-time timeline ``sim``):

- ``world/zones`` (static): road, near and safe zones as filled strips, labelled inside
  with the levels each zone lets through; ``world/vehicles`` (footprints, labelled with
  the agent name: ``vehicle``, or ``vehicle_0``, ``vehicle_1``, … with several),
  ``world/pedestrians`` (bodies, labelled with name and zone), ``world/plans`` (each
  vehicle's tactical plan along its path and each pedestrian's path), one colour per agent;
- ``levels/<level>``: each sender's message on that level, starting with the time and the
  sender — ``" 1.2 s  vehicle: YIELD (I yield) → pedestrian_0 delivered"`` — logged when
  that sender's message changes (warning level when dropped); with several vehicles each
  vehicle sends its own lines (``vehicle_1: GO (I go) → …``) and a pedestrian's line says
  which vehicles it reached;
- ``series/<quantity>``: one scalar series per owner, named with owner and unit.

What is logged is listed in ``negotiation.recording_tables``; how it looks in
``negotiation.recording_layout``. Rows are buffered and sent as columns every
``RecorderParams.flush_steps`` steps and on ``close``: files and memory get a whole episode
in one batch, a live viewer (``spawn``) every step. With no recorder the env does no
recording work at all.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cache, partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from negotiation.actions import pedestrian_name, vehicle_names
from negotiation.levels.signals import Level
from negotiation.levels.table import SIGNALS, SignalTable
from negotiation.observers import StepRecord
from negotiation.paths import vehicle_poses
from negotiation.recording_blueprint import open_file
from negotiation.recording_columns import ColumnBuffer, StaticComponents, static_components
from negotiation.recording_layout import (
    LABEL_COLOUR,
    NEAR_COLOUR,
    ROAD_COLOUR,
    SAFE_COLOUR,
    TIMELINE,
    Rgba,
    SceneLayout,
    default_blueprint,
    pedestrian_colour,
    vehicle_colour,
)
from negotiation.recording_streams import close_stream
from negotiation.recording_tables import MESSAGES, SERIES, Message, Owners, messages
from negotiation.zones import Zone

if TYPE_CHECKING:
    from negotiation.scenarios.base import Scenario
    from negotiation.world import WorldState

APPLICATION_ID = "negotiation"
PLAN_RADIUS = 0.08  # [m] half width of a drawn plan line
PLAN_ALPHA = 140  # opacity of a drawn plan (of 255): the bodies stay visible on top
VEHICLE_OUTLINE_RADIUS = 0.08  # [m] half width of the footprint's outline
BELIEF_COLOURS = ((70, 130, 230, 255), (230, 80, 60, 255), (150, 150, 150, 255))
"""Colours of the belief's hypotheses, in the vehicle's order (interactive, non-reactive,
waiting): blue, red, grey."""


@dataclass(frozen=True, slots=True)
class RecorderParams:
    """How a recorder batches its rows and frames the scene.

    Attributes:
        flush_steps: steps buffered before the rows are sent as columns [steps]; 1 streams
            every step (a live viewer), more batch the sending (files, memory). The rest is
            sent on ``close``.
        layout: the top-down view's framing.
    """

    flush_steps: int = 1000
    layout: SceneLayout = field(default_factory=SceneLayout)

    def __post_init__(self) -> None:
        if not (isinstance(self.flush_steps, int) and self.flush_steps >= 1):
            raise ValueError(
                f"RecorderParams.flush_steps must be an integer >= 1 [steps], got "
                f"{self.flush_steps!r}"
            )


LIVE = RecorderParams(flush_steps=1)
"""Parameters for a live viewer: every step is sent at once."""


def _status(open_: bool, zone: int) -> str:
    return "delivered" if open_ else f"DROPPED ({Zone(zone).name.lower()} zone)"


def vehicle_views(record: StepRecord) -> tuple[StepRecord, ...]:
    """Per vehicle, the record with that vehicle's signals, delivery and shield verdict.

    With one vehicle, the record itself.
    """
    if len(record.vehicle_signals) <= 1:
        return (record,)
    return tuple(
        dataclasses.replace(record, vehicle=signals, delivery=delivery, shield=shield)
        for signals, delivery, shield in zip(
            record.vehicle_signals, record.deliveries, record.shields, strict=True)
    )


def _to_vehicles(message: Message, record: StepRecord, k: int) -> tuple[str, bool]:
    """`` → vehicle_0, vehicle_1 delivered`` for pedestrian ``k``'s message, per vehicle."""
    zone = int(record.zones_at_send[k])
    names = vehicle_names(len(record.deliveries))
    opens = [bool(delivery.channel_open[k, message.level]) for delivery in record.deliveries]
    statuses = [_status(open_, zone) for open_ in opens]
    if len(set(statuses)) == 1:
        return f" → {', '.join(names)} {statuses[0]}", all(opens)
    each = "; ".join(f"{name} {status}" for name, status in zip(names, statuses, strict=True))
    return f" → {each}", False


@cache
def _zone_components(
    strips: tuple[tuple[float, float, Rgba], ...], labels: tuple[str, ...], layout: SceneLayout
) -> StaticComponents:
    """The zones' strips (centre y [m], half height [m], colour) and labels, converted once."""
    x0, x1 = layout.frame_x_min - 50.0, layout.frame_x_max + 50.0
    return static_components(
        rr.LineStrips2D([[[x0, y], [x1, y]] for y, _, _ in strips],
                        radii=[h for _, h, _ in strips], colors=[c for _, _, c in strips],
                        draw_order=0.0),
        rr.Points2D([[layout.label_x, y] for y, _, _ in strips], radii=0.01, labels=labels,
                    colors=[LABEL_COLOUR] * len(strips), show_labels=True, draw_order=50.0),
    )


def _level_paths(level_messages: tuple[Message, ...]) -> tuple[str, ...]:
    """Each message's entity path, ``levels/<level>``."""
    return tuple(f"levels/{message.level.label}" for message in level_messages)


class Recorder:
    """Logs the scenario once per episode and every step to a Rerun recording stream.

    A step observer of the env (``on_reset``, ``on_step``); the level messages follow the
    signal table of the steps it is given. ``stream`` is the recording stream, or a function
    that opens it when rows are first sent (``to_file``).
    """

    def __init__(
        self, stream: rr.RecordingStream | Callable[[], rr.RecordingStream],
        params: RecorderParams | None = None,
    ) -> None:
        self._stream = stream
        self.params = params or RecorderParams()
        self._buffer = ColumnBuffer(TIMELINE)
        # per (message, sender): the content and status of its last line
        self._last_line: dict[tuple[int, int], tuple[str, str]] = {}
        self._steps = 0
        self._pending: list[StepRecord] = []  # steps kept until the next flush
        self._belief_styled = False  # the belief's series names are set on its first row
        self._labels: dict[bytes, list[str]] = {}  # pedestrians' labels per zones
        self._names: dict[tuple[int, int], dict[Owners, list[str]]] = {}  # per (N, M)
        self._delivery_key = b""
        self._statuses: dict[tuple[int, int], tuple[str, bool]] = {}
        self._signals: SignalTable = SIGNALS
        self._messages = MESSAGES
        self._paths = _level_paths(MESSAGES)

    @classmethod
    def to_file(cls, path: str | Path, params: RecorderParams | None = None) -> Recorder:
        """Record into an ``.rrd`` file (its folder is created), with the default blueprint.

        The file opens, with its blueprint (built once per process,
        ``recording_blueprint``), when rows are first sent: at ``close`` (or at a ``flush``),
        after the episode. Opened beforehand, on this thread or a worker's, the same work
        cost the episode more: Rerun's calls hold the GIL, and its threads ran beside the
        controller (``negotiation bench recording``).
        """
        params = params or RecorderParams()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        return cls(partial(open_file, APPLICATION_ID, path, params.layout), params)

    @property
    def stream(self) -> rr.RecordingStream:
        """The recording stream; for a file, opened on first use (raising what opening raised)."""
        if not isinstance(self._stream, rr.RecordingStream):
            self._stream = self._stream()
        return self._stream

    @classmethod
    def spawn(cls, params: RecorderParams = LIVE) -> Recorder:
        """Record into a newly spawned Rerun viewer, step by step."""
        stream = rr.RecordingStream(APPLICATION_ID)
        stream.spawn(default_blueprint=default_blueprint(params.layout))
        return cls(stream, params)

    @classmethod
    def in_memory(cls, params: RecorderParams | None = None) -> tuple[Recorder, rr.MemoryRecording]:
        """Record into memory (tests); the second value holds the data after ``flush``."""
        params = params or RecorderParams()
        stream = rr.RecordingStream(APPLICATION_ID)
        memory = stream.memory_recording()
        return cls(stream, params), memory

    def flush(self) -> None:
        """Send every buffered row and flush the stream to its sink."""
        self._send()
        self.stream.flush()

    def close(self) -> None:
        """Send everything to the sink and disconnect: a file is complete on return.

        Disconnecting flushes the sink (for a file: writes it out with its footer and waits).
        """
        self._send()
        close_stream(self.stream)

    def log_scenario(self, scenario: Scenario, world: WorldState) -> None:
        """Static geometry and styles (zones, bodies' sizes, series names), then the start."""
        self._write_pending()
        if not self._buffer.empty:  # rows of an earlier episode go with that episode's styles
            self._buffer.flush(self.stream)
        self._buffer.clear_styles()
        self._log_zones(scenario)
        style = self._buffer.style
        n = scenario.n_pedestrians
        m = scenario.n_vehicles
        vehicles = list(vehicle_names(m))
        v = scenario.vehicle
        style("world/vehicles", rr.Boxes2D, len(vehicles),
              half_sizes=[[v.half_length, v.half_width]] * len(vehicles),
              colors=[vehicle_colour(k) for k in range(len(vehicles))], labels=vehicles,
              radii=[VEHICLE_OUTLINE_RADIUS] * len(vehicles))
        style("world/vehicles", rr.Boxes2D, 1, show_labels=[True], draw_order=[30.0])
        style("world/pedestrians", rr.Points2D, n, radii=[scenario.pedestrian.radius] * n,
              colors=[pedestrian_colour(k) for k in range(n)])
        style("world/pedestrians", rr.Points2D, 1, show_labels=[True], draw_order=[40.0])
        style("world/plans", rr.LineStrips2D, 1, draw_order=[20.0])
        for series in SERIES:
            names = series.owners.names(n, m)
            colours = ([series.colour] * len(names) if series.colour is not None
                       else series.owners.colours(n, m))
            style(f"series/{series.quantity}", rr.SeriesLines, len(names),
                  names=[f"{name} {series.quantity} [{series.unit}]" for name in names],
                  colors=colours)
        self._last_line.clear()
        self._belief_styled = False
        self._log_bodies(scenario, [world])
        self._log_strips(world.time, [], [])  # no plans yet
        self._end_step()

    def log_belief(
        self, time: float, hypotheses: tuple[str, ...], probabilities: np.ndarray,
        rows: Sequence[str] | None = None,
    ) -> None:
        """The vehicle's belief at ``time`` [s]: ``(N, H)`` probabilities over ``hypotheses``.

        One series per row and hypothesis in ``series/belief``, each hypothesis in its own
        colour; sent with the next flush. ``rows`` names the rows (default: the pedestrians;
        with several vehicles ``vehicle_1: pedestrian_0``, the beliefs stacked).
        """
        probabilities = np.asarray(probabilities, dtype=np.float64)
        n = probabilities.shape[0]
        if not self._belief_styled:
            owners = [pedestrian_name(k) for k in range(n)] if rows is None else list(rows)
            names = [f"{owner} P({h}) [1]" for owner in owners for h in hypotheses]
            colours = [BELIEF_COLOURS[j % len(BELIEF_COLOURS)]
                       for _ in range(n) for j in range(len(hypotheses))]
            self._buffer.style("series/belief", rr.SeriesLines, len(names), names=names,
                               colors=colours)
            self._belief_styled = True
        self._buffer.add("series/belief", rr.Scalars, time, probabilities.size,
                         scalars=probabilities.reshape(-1))

    def on_reset(self, scenario: Scenario, world: WorldState) -> None:
        """A new episode: see :meth:`log_scenario`."""
        self.log_scenario(scenario, world)

    def on_step(self, record: StepRecord) -> None:
        """One step: see :meth:`log_step`."""
        self.log_step(record)

    def log_step(self, record: StepRecord) -> None:
        """One step: bodies, plans, every level's messages that changed, the series.

        The record (immutable) is kept and turned into rows at the next flush, all kept
        steps in one loop rather than between the controller's steps, where the same work
        costs several times as much (cold caches, on both sides); with ``flush_steps=1``
        (a live viewer) at once.
        """
        self._pending.append(record)
        self._end_step()

    # -- internals --------------------------------------------------------------------

    def _end_step(self) -> None:
        self._steps += 1
        if self._steps % self.params.flush_steps == 0:
            self._send()

    def _send(self) -> None:
        """The kept steps' rows into the buffer, then every buffered row to the stream."""
        self._write_pending()
        self._buffer.flush(self.stream)

    def _write_pending(self) -> None:
        """The kept steps' rows into the buffer, in order."""
        records = self._pending
        if not records:
            return
        for _, same in itertools.groupby(records, key=lambda record: id(record.scenario)):
            steps = list(same)
            self._log_bodies(steps[0].scenario, [record.world for record in steps])
        for record in records:
            self._log_plans(record)
            self._log_messages(record)
        self._log_series(records)
        self._pending = []

    def _log_zones(self, scenario: Scenario) -> None:
        zones = scenario.zones
        layout = self.params.layout
        half = zones.road_half_width
        edge = zones.near_zone_edge
        far = edge + layout.safe_zone_depth
        # (centre y, half height, colour, zone) of each strip, top to bottom
        strips = [(0.0, half, ROAD_COLOUR, Zone.ROAD)]
        for side in (-1.0, 1.0):
            strips.append((side * (half + edge) / 2, (edge - half) / 2, NEAR_COLOUR, Zone.NEAR))
            strips.append((side * (edge + far) / 2, (far - edge) / 2, SAFE_COLOUR, Zone.SAFE))
        gating = scenario.gating
        labels = []
        for _, _, _, zone in strips:
            open_ = [level.label for level in Level if gating.is_open(level, zone)]
            labels.append(f"{zone.name.lower()} zone: {', '.join(open_)} open")
        self._buffer.log_static("world/zones", _zone_components(
            tuple((y, h, c) for y, h, c, _ in strips), tuple(labels), layout))

    def _log_bodies(self, scenario: Scenario, worlds: Sequence[WorldState]) -> None:
        """The vehicles and pedestrians of ``worlds`` (of ``scenario``): one block per entity."""
        times = [world.time for world in worlds]
        steps = len(worlds)
        paths = scenario.paths
        self._buffer.add_block(
            "world/vehicles", rr.Boxes2D, times, [len(paths)] * steps,
            centers=np.concatenate([vehicle_poses(world.vehicles, paths)[:, 0:2]
                                    for world in worlds]))
        n = worlds[0].positions.shape[0]
        labels: list[str] = []
        for world in worlds:
            zones_key = world.zones.tobytes()
            known = self._labels.get(zones_key)
            if known is None:
                known = self._labels[zones_key] = [
                    f"{pedestrian_name(k)} ({Zone(int(z)).name.lower()} zone)"
                    for k, z in enumerate(world.zones)]
            labels += known
        self._buffer.add_block(
            "world/pedestrians", rr.Points2D, times, [n] * steps,
            positions=np.concatenate([world.positions for world in worlds]), labels=labels)

    def _log_plans(self, record: StepRecord) -> None:
        """Each vehicle's tactical plan along its path and each pedestrian's path."""
        world = record.world
        paths = record.scenario.paths
        strips: list[np.ndarray] = []
        colours: list[tuple[int, int, int, int]] = []
        for j, sent_v in enumerate(record.vehicle_signals or (record.vehicle,)):
            if sent_v.plan_length:
                along = np.zeros((sent_v.plan_length + 1, 2))  # (s, d = 0) on its path
                along[0, 0] = world.vehicles[j, 0]
                along[1:, 0] = sent_v.plan[: sent_v.plan_length, 0]
                strips.append(paths[j].world_coordinates(along))
                colours.append(vehicle_colour(j)[:3] + (PLAN_ALPHA,))
        sent_p = record.pedestrians
        for k, length in enumerate(sent_p.plan_length.tolist()):
            if length:
                strips.append(np.concatenate([world.positions[k : k + 1],
                                              sent_p.plan[k, :length]]))
                colours.append(pedestrian_colour(k)[:3] + (PLAN_ALPHA,))
        self._log_strips(world.time, strips, colours)

    def _log_strips(
        self, time: float, strips: list[np.ndarray], colours: list[tuple[int, int, int, int]]
    ) -> None:
        self._buffer.add("world/plans", rr.LineStrips2D, time, len(strips), strips=strips,
                         colors=colours, radii=[PLAN_RADIUS] * len(strips))

    def _log_messages(self, record: StepRecord) -> None:
        n = record.world.positions.shape[0]
        m = record.scenario.n_vehicles
        time = record.world.time
        views = vehicle_views(record)
        # what was delivered changes only with the zones: reuse the status lines until then
        delivery_key = b"".join(
            view.delivery.channel_open.tobytes() for view in views
        ) + record.zones_at_send.tobytes()
        if delivery_key != self._delivery_key:
            self._delivery_key = delivery_key
            self._statuses.clear()
        names = self._names.get((n, m))
        if names is None:
            names = self._names[(n, m)] = {owners: owners.names(n, m) for owners in Owners}
        if record.signals is not self._signals:  # another table: other messages
            self._signals = record.signals
            self._messages = messages(record.signals)
            self._paths = _level_paths(self._messages)
            self._statuses.clear()
            self._last_line.clear()
        paths = self._paths
        for index, message in enumerate(self._messages):
            by_vehicle = message.senders is Owners.VEHICLES
            for k, sender in enumerate(names[message.senders]):
                view = views[k] if by_vehicle else record  # a vehicle's own signals
                content = message.content(view, k)
                if content is None:
                    continue
                known = self._statuses.get((index, k))
                if known is None:
                    known = self._statuses[(index, k)] = self._delivery(message, view, k)
                status, delivered = known
                key = (index, k)  # a sender may send several messages per level
                line = (content, status)
                if self._last_line.get(key) == line:
                    continue
                self._last_line[key] = line
                alarm = message.alarm is not None and message.alarm(view, k)
                self._buffer.add(paths[index], rr.TextLog, time, 1,
                                 text=[f"{time:5.1f} s  {sender}: {content}{status}"],
                                 level=["INFO" if delivered and not alarm else "WARN"])

    @staticmethod
    def _delivery(message: Message, record: StepRecord, k: int) -> tuple[str, bool]:
        """`` → receivers delivered / DROPPED (zone)``, and whether all got it."""
        if not message.gated:
            return "", True
        open_ = record.delivery.channel_open[:, message.level]
        zones = record.zones_at_send
        if message.senders is Owners.PEDESTRIANS and len(record.deliveries) > 1:
            return _to_vehicles(message, record, k)
        if message.senders is Owners.PEDESTRIANS:
            return f" → vehicle {_status(bool(open_[k]), int(zones[k]))}", bool(open_[k])
        names = [pedestrian_name(j) for j in range(open_.shape[0])]
        statuses = [_status(bool(o), int(z)) for o, z in zip(open_, zones, strict=True)]
        if len(set(statuses)) == 1:
            return f" → {', '.join(names)} {statuses[0]}", bool(open_.all())
        each = "; ".join(f"{name} {status}" for name, status in zip(names, statuses, strict=True))
        return f" → {each}", False

    def _log_series(self, records: Sequence[StepRecord]) -> None:
        """Every series' rows of ``records``, one call per series."""
        times = [record.world.time for record in records]
        for series in SERIES:
            rows = [np.asarray(series.values(record), dtype=np.float64) for record in records]
            self._buffer.add_rows(f"series/{series.quantity}", rr.Scalars, times,
                                  [row.shape[0] for row in rows], scalars=rows)

