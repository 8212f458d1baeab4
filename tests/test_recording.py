import multiprocessing
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun as rr

from negotiation import recording_streams
from negotiation.actions import VEHICLE
from negotiation.agents.simple import ConstantSpeedPedestrian, CruiseVehicle
from negotiation.env import SharedSpaceEnv
from negotiation.recording import LIVE, Recorder, RecorderParams
from negotiation.recording_columns import ColumnBuffer, component_type, instances
from negotiation.recording_layout import BELIEF_VIEW, SERIES_VIEWS, SceneLayout
from negotiation.recording_streams import STREAMS_PER_CLEANUP
from negotiation.recording_tables import MESSAGES, SERIES, Owners
from negotiation.rollout import run_episode


def rerun_cli() -> str:
    found = shutil.which("rerun", path=str(Path(sys.executable).parent))
    assert found, "the rerun command comes with rerun-sdk and must sit beside python"
    return found


def record(path: Path, n_pedestrians: int = 2) -> int:
    """Record one crossing episode into ``path``; returns its number of steps."""
    recorder = Recorder.to_file(path)
    env = SharedSpaceEnv("crossing", n_pedestrians=n_pedestrians, recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario)}
    agents |= {name: ConstantSpeedPedestrian(env.scenario) for name in env.pedestrian_agents}
    run_episode(env, agents, seed=4)
    recorder.close()
    return env.world.step


def rrd_print(path: Path, *flags: str) -> str:
    printed = subprocess.run(
        [rerun_cli(), "rrd", "print", *flags, str(path)], capture_output=True, text=True,
        check=True,
    )
    return printed.stdout


def entity_rows(path: Path) -> dict[str, int]:
    """Rows per entity path of the data chunks, from ``rerun rrd print``'s summary lines."""
    rows: dict[str, int] = {}
    for count, entity in re.findall(r"with (\d+) rows .*? - (/\S+) - data columns",
                                    rrd_print(path)):
        rows[entity] = rows.get(entity, 0) + int(count)
    return rows


def test_recording_verifies_and_holds_every_level(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    record(path)
    verified = subprocess.run(
        [rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True, check=False
    )
    assert verified.returncode == 0, verified.stderr
    paths = set(entity_rows(path))
    for level in ("cooperation", "strategic", "tactical", "operational"):
        assert f"/levels/{level}" in paths, (level, sorted(paths))
    for expected in ("/world/zones", "/world/vehicles", "/world/pedestrians", "/world/plans",
                     *(f"/series/{series.quantity}" for series in SERIES)):
        assert expected in paths, (expected, sorted(paths))


def test_the_file_holds_the_default_blueprint(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    record(path, n_pedestrians=1)
    contents = rrd_print(path, "-vvv")
    for name in ("cooperation level", "strategic level", "tactical level", "operational level",
                 *(f"{quantity} [{unit}]" for quantity, unit in SERIES_VIEWS)):
        assert name in contents, name


def test_messages_name_sender_receiver_and_delivery(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    record(path, n_pedestrians=1)  # seed 4: the pedestrian starts in the safe zone
    contents = rrd_print(path, "-vvv")
    assert "vehicle: GO (I go) → pedestrian_0 DROPPED (safe zone)" in contents
    assert "vehicle: GO (I go) → pedestrian_0 delivered" in contents
    assert "pedestrian_0: intention 0.00 → vehicle delivered" not in contents  # walks: > 0
    assert re.search(r"pedestrian_0: intention \d\.\d\d → vehicle delivered", contents)
    assert "vehicle: eHMI OFF → pedestrian_0 delivered" in contents


def test_two_pedestrians_each_get_a_status(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    record(path, n_pedestrians=2)
    contents = rrd_print(path, "-vvv")
    assert re.search(r"→ pedestrian_0, pedestrian_1 (delivered|DROPPED)|"
                     r"→ pedestrian_0 (delivered|DROPPED[^;]*); pedestrian_1", contents)
    for owner in ("vehicle", "pedestrian_0", "pedestrian_1"):
        assert f"{owner} speed [m/s]" in contents


def test_a_message_is_logged_when_it_changes(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    steps = record(path, n_pedestrians=1)
    rows = entity_rows(path)
    # the eHMI and the constant intention never change: one line per sender
    assert rows["/levels/cooperation"] == 2
    assert rows["/levels/strategic"] < steps  # changes only with the zone
    assert rows["/series/speed"] == steps  # the series: every step


def test_memory_recording_needs_no_file() -> None:
    recorder, memory = Recorder.in_memory()
    env = SharedSpaceEnv("crossing-deterministic", recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario),
              "pedestrian_0": ConstantSpeedPedestrian(env.scenario)}
    run_episode(env, agents, seed=0)
    recorder.flush()
    assert len(memory.drain_as_bytes()) > 1000


@pytest.mark.parametrize("params, streams", [(LIVE, True), (RecorderParams(), False)])
def test_live_recorders_send_every_step(params: RecorderParams, streams: bool) -> None:
    recorder, memory = Recorder.in_memory(params)
    env = SharedSpaceEnv("crossing-deterministic", recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario),
              "pedestrian_0": ConstantSpeedPedestrian(env.scenario)}
    observations, _ = env.reset(seed=0)
    recorder.stream.flush()
    memory.drain_as_bytes()  # the static scene
    sizes = []
    for _ in range(3):
        env.step({name: agents[name].act(observations[name]) for name in env.agents})
        recorder.stream.flush()
        sizes.append(len(memory.drain_as_bytes()))
    sent_series = [size > 3000 for size in sizes]  # a step's columns, not just a header
    assert sent_series == [streams] * 3, sizes
    recorder.close()


def test_every_series_has_a_view_and_every_level_messages_from_both_sides() -> None:
    assert [(s.quantity, s.unit) for s in SERIES] + [BELIEF_VIEW] == list(SERIES_VIEWS)
    for level in {m.level for m in MESSAGES}:
        senders = {m.senders for m in MESSAGES if m.level is level}
        assert senders == {Owners.VEHICLES, Owners.PEDESTRIANS}, level


def test_bad_parameters_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"RecorderParams.flush_steps must be an integer >= 1"):
        RecorderParams(flush_steps=0)
    with pytest.raises(ValueError, match=r"SceneLayout.frame_x_min must be below"):
        SceneLayout(frame_x_min=5.0, frame_x_max=-5.0)
    with pytest.raises(ValueError, match=r"SceneLayout.frame_half_height must be a finite"):
        SceneLayout(frame_half_height=0.0)


@pytest.mark.parametrize("n_pedestrians", [1])
def test_recording_off_is_the_default(n_pedestrians: int) -> None:
    assert SharedSpaceEnv(n_pedestrians=n_pedestrians).recorder is None


def test_the_vehicles_belief_is_recorded_per_pedestrian_and_hypothesis(tmp_path: Path) -> None:
    from negotiation.rollout import build_agents
    from negotiation.scenarios.setup import get_setup

    path = tmp_path / "run.rrd"
    recorder = Recorder.to_file(path)
    env = SharedSpaceEnv("paper-mixed", recorder=recorder)
    run_episode(env, build_agents(env, "explicit-mpc", setup=get_setup("paper-mixed")), seed=3)
    recorder.close()
    steps = env.world.step
    assert entity_rows(path)["/series/belief"] == steps  # one row per decision
    contents = rrd_print(path, "-vvv")
    for hypothesis in ("interactive", "non-reactive", "waiting"):
        assert f"pedestrian_0 P({hypothesis}) [1]" in contents


def test_a_controller_without_belief_records_none(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    record(path, n_pedestrians=1)
    assert "/series/belief" not in entity_rows(path)


def test_a_shield_override_is_a_warning_on_the_operational_level(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    recorder = Recorder.to_file(path)
    env = SharedSpaceEnv("crossing-deterministic", recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario)}  # ignores the pedestrian: the shield brakes
    agents |= {name: ConstantSpeedPedestrian(env.scenario) for name in env.pedestrian_agents}
    metrics = run_episode(env, agents, seed=0)
    recorder.close()
    assert metrics.shield_overrides > 0
    contents = rrd_print(path, "-vvv")
    assert re.search(r"vehicle: SAFETY SHIELD OVERRIDE: (full braking|EMERGENCY BRAKE), "
                     r"pedestrian_0 ", contents)
    assert "vehicle: safety shield: command passed" in contents  # before the override


def test_every_recording_of_a_process_holds_the_default_blueprint(tmp_path: Path) -> None:
    # the blueprint is built once per process; each file still gets all of it
    for name in ("first.rrd", "second.rrd"):
        path = tmp_path / name
        record(path, n_pedestrians=1)
        contents = rrd_print(path, "-vvv")
        assert "make_active: false, make_default: true" in contents, name
        # the viewer takes a blueprint only if the file announces its store
        assert re.search(r"StoreInfo \{\s*store_id: StoreId\(\s*Blueprint", contents), name
        for level in ("cooperation level", "operational level", "speed [m/s]"):
            assert level in contents, (name, level)


@pytest.mark.parametrize("archetype, fields", [
    (rr.Boxes2D, {"centers": np.array([[1.5, -2.0], [0.25, 3.0]]),
                  "half_sizes": [[2.0, 0.9], [2.0, 0.9]],
                  "colors": [(70, 140, 255, 255), (175, 120, 255, 128)],
                  "labels": ["vehicle_0", "vehicle_1"], "radii": [0.08, 0.08]}),
    (rr.Points2D, {"positions": np.array([[0.1, -4.2]]), "labels": ["pedestrian_0 (safe)"],
                   "show_labels": [True], "draw_order": [40.0]}),
    (rr.LineStrips2D, {"strips": [np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.0]]),
                                  np.array([[3.0, -1.0], [3.0, 1.0]])],
                       "colors": [(255, 80, 80, 140), (70, 140, 255, 140)],
                       "radii": [0.08, 0.08]}),
    (rr.Scalars, {"scalars": np.array([0.5, 1.25, -3.0])}),
    (rr.SeriesLines, {"names": ["vehicle speed [m/s]", "pedestrian_0 speed [m/s]"],
                      "colors": [(70, 140, 255, 255), (255, 80, 80, 255)]}),
    (rr.TextLog, {"text": [" 1.2 s  vehicle: YIELD"], "level": ["WARN"]}),
])
def test_columns_are_the_arrays_rerun_would_build(archetype: Any, fields: dict[str, Any]) -> None:
    for name, value in fields.items():
        kind = component_type(archetype, name, value)
        (expected,) = archetype.columns(**{name: value}).partition([len(value)])
        built = instances(list(value) if not isinstance(value, np.ndarray) else [value],
                          kind.instance_type, kind.is_colour)
        assert kind.descriptor == expected.component_descriptor(), name
        assert built.equals(expected.as_arrow_array().flatten()), name


def test_rows_of_changing_size_become_one_column_each(tmp_path: Path) -> None:
    stream = rr.RecordingStream("negotiation-test")
    memory = stream.memory_recording()
    buffer = ColumnBuffer("sim")
    buffer.style("plans", rr.LineStrips2D, 1, draw_order=[20.0])
    strips = [[], [np.zeros((3, 2))], [np.zeros((2, 2)), np.ones((4, 2))]]
    for time, rows in enumerate(strips):
        buffer.add("plans", rr.LineStrips2D, float(time), len(rows), strips=rows,
                   radii=[0.08] * len(rows))
    assert buffer.rows == 3
    buffer.flush(stream)
    assert buffer.rows == 0
    stream.flush()
    path = tmp_path / "plans.rrd"
    path.write_bytes(memory.drain_as_bytes())
    assert entity_rows(path)["/plans"] == 3


def test_a_file_that_cannot_be_opened_fails_at_close(tmp_path: Path) -> None:
    # the file opens when the rows are first sent: its error comes at close
    recorder = Recorder.to_file(tmp_path)  # a folder, not a file
    env = SharedSpaceEnv("crossing-deterministic", recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario),
              "pedestrian_0": ConstantSpeedPedestrian(env.scenario)}
    run_episode(env, agents, seed=0)
    with pytest.raises(RuntimeError, match="Is a directory"):
        recorder.close()


def test_a_file_opens_when_its_rows_are_first_sent(tmp_path: Path) -> None:
    # nothing of Rerun's runs beside the episode: the file opens at close
    path = tmp_path / "run.rrd"
    recorder = Recorder.to_file(path)
    env = SharedSpaceEnv("crossing-deterministic", recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario),
              "pedestrian_0": ConstantSpeedPedestrian(env.scenario)}
    run_episode(env, agents, seed=0)
    assert not path.exists()
    recorder.close()
    assert entity_rows(path)["/series/speed"] == env.world.step


def test_a_recorder_on_a_file_stream_waits_for_the_file(tmp_path: Path) -> None:
    # another recorder on the same stream (as the play app's) also finds the file complete
    path = tmp_path / "run.rrd"
    other = Recorder(Recorder.to_file(path).stream)
    env = SharedSpaceEnv("crossing-deterministic", recorder=other)
    agents = {VEHICLE: CruiseVehicle(env.scenario),
              "pedestrian_0": ConstantSpeedPedestrian(env.scenario)}
    run_episode(env, agents, seed=0)
    other.close()
    assert entity_rows(path)["/series/speed"] == env.world.step


def test_recording_many_files_keeps_a_bounded_number_of_threads(tmp_path: Path) -> None:
    # Rerun keeps a closed stream's threads until swept (rerun-io/rerun#2116): four per file
    # (a data and a blueprint stream) without the sweep, so 3 x 64 files would leave 768
    def threads() -> int:
        return len(os.listdir("/proc/self/task"))

    Recorder.to_file(tmp_path / "warm.rrd").close()
    before = threads()
    for k in range(3 * STREAMS_PER_CLEANUP):
        Recorder.to_file(tmp_path / f"{k % 4}.rrd").close()
    recording_streams.finish_sweep()
    # at most one period's files are left (4 threads each), with slack for files closed while
    # the last sweep ran; without the blueprint stream's disconnect 384 threads are left
    assert threads() - before <= 4 * STREAMS_PER_CLEANUP + 32, (before, threads())
    # each file is still complete, with its blueprint
    verified = subprocess.run([rerun_cli(), "rrd", "verify", str(tmp_path / "3.rrd")],
                              capture_output=True, text=True, check=False)
    assert verified.returncode == 0, verified.stderr
    assert "/viewport" in entity_rows(tmp_path / "3.rrd")


def _record_files(folder: Path, count: int) -> None:
    for k in range(count):
        Recorder.to_file(folder / f"{k % 2}.rrd").close()


def test_a_forked_process_records_past_a_sweep(tmp_path: Path) -> None:
    # a forked child inherits this process's streams without their threads; sweeping would
    # flush them, which Rerun refuses ("Fork detected during flush")
    Recorder.to_file(tmp_path / "parent.rrd").close()
    child = multiprocessing.get_context("fork").Process(
        target=_record_files, args=(tmp_path, STREAMS_PER_CLEANUP + 1))
    child.start()
    child.join(timeout=120)
    assert child.exitcode == 0
    assert "/viewport" in entity_rows(tmp_path / "1.rrd")


def test_a_failed_sweep_warns_and_the_file_is_complete(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Rerun raises from the sweep when another stream cannot flush (a live viewer gone)
    def unreachable_viewer() -> None:
        raise RuntimeError("gRPC has been unable to connect for 6s")

    monkeypatch.setattr(recording_streams, "STREAMS_PER_CLEANUP", 1)
    monkeypatch.setattr(recording_streams.bindings, "flush_and_cleanup_orphaned_recordings",
                        unreachable_viewer)
    path = tmp_path / "run.rrd"
    with pytest.warns(RuntimeWarning, match="not freed this time .*unable to connect"):
        record(path, n_pedestrians=1)
        recording_streams.finish_sweep()  # the sweep runs on a thread of its own
    assert "/series/speed" in entity_rows(path)


def test_spawn_streams_every_step(monkeypatch: pytest.MonkeyPatch) -> None:
    # Recorder.spawn without a viewer: the stream's spawn is replaced by a memory sink
    memories: list[rr.MemoryRecording] = []

    def into_memory(stream: rr.RecordingStream, **_: Any) -> None:
        memories.append(stream.memory_recording())

    monkeypatch.setattr(rr.RecordingStream, "spawn", into_memory)
    recorder = Recorder.spawn()
    (memory,) = memories
    env = SharedSpaceEnv("crossing-deterministic", recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario),
              "pedestrian_0": ConstantSpeedPedestrian(env.scenario)}
    observations, _ = env.reset(seed=0)
    recorder.stream.flush()
    assert len(memory.drain_as_bytes()) > 3000  # the static zones and the start, at once
    for _ in range(3):
        env.step({name: agents[name].act(observations[name]) for name in env.agents})
        recorder.stream.flush()
        assert len(memory.drain_as_bytes()) > 3000  # this step's columns
    recorder.close()


def test_bench_recording_times_both_controllers(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from negotiation.apps.cli import main

    assert main(["bench", "recording", "--seeds", "1", "--rounds", "2", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [row["controller"] for row in rows] == ["rule-based", "explicit-mpc"]
    for row in rows:
        assert row["rounds"] == 2 and row["steps"] > 0
        assert row["recorded_ms"] > 0.0
        assert row["ratio"] == pytest.approx(row["recorded_ms"] / row["unrecorded_ms"])
        low, high = row["ratio_quartiles"]
        assert 0.0 < low <= high
        assert row["cpu_ratio"] > 0.0
    assert rows[1]["target_ratio"] == 1.2


def test_flush_writes_the_steps_kept_so_far() -> None:
    recorder, memory = Recorder.in_memory()
    env = SharedSpaceEnv("crossing-deterministic", recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario),
              "pedestrian_0": ConstantSpeedPedestrian(env.scenario)}
    observations, _ = env.reset(seed=0)
    recorder.stream.flush()
    memory.drain_as_bytes()  # the recording's header and properties
    for _ in range(3):
        observations, *_ = env.step({name: agents[name].act(observations[name])
                                     for name in env.agents})
    recorder.stream.flush()
    assert len(memory.drain_as_bytes()) < 1000  # the steps are kept, not yet sent
    recorder.flush()
    assert len(memory.drain_as_bytes()) > 3000  # now their columns
    recorder.close()


def sent_chunks(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, dict[Any, Any]]]:
    """What a ``ColumnBuffer`` hands to Rerun: (entity path, components) per chunk."""
    import negotiation.recording_columns as columns

    sent: list[tuple[str, dict[Any, Any]]] = []

    def capture(path: str, timelines: dict[str, Any], components: dict[Any, Any],
                recording: Any) -> None:
        sent.append((path, {"time": timelines["sim"], **components} if timelines
                     else components))

    monkeypatch.setattr(columns.bindings, "send_arrow_chunk", capture)
    return sent


def test_rows_added_at_once_or_as_a_block_are_the_rows_added_one_by_one(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    sent = sent_chunks(monkeypatch)
    rows = [np.array([0.5, 1.0]), np.array([1.5]), np.array([2.0, 2.5, 3.0])]
    times = [0.0, 0.1, 0.2]
    chunks = []
    for how in ("one by one", "at once", "as a block"):
        buffer = ColumnBuffer("sim")
        buffer.style("series/speed", rr.SeriesLines, 1, names=["vehicle speed [m/s]"])
        counts = [len(r) for r in rows]
        if how == "at once":
            buffer.add_rows("series/speed", rr.Scalars, times, counts, scalars=rows)
        elif how == "as a block":
            buffer.add_block("series/speed", rr.Scalars, times, counts,
                             scalars=np.concatenate(rows))
        else:
            for time, row in zip(times, rows, strict=True):
                buffer.add("series/speed", rr.Scalars, time, len(row), scalars=row)
        assert buffer.rows == 3
        buffer.flush(rr.RecordingStream("negotiation-test"))
        ((path, components),) = sent
        sent.clear()
        chunks.append(components)
    one_by_one, *others = chunks
    assert path == "series/speed"
    for other in others:
        assert one_by_one.keys() == other.keys()
        for key, array in one_by_one.items():
            assert array.equals(other[key]), key


def test_a_style_repeats_on_every_row_and_needs_one_value_per_instance(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    sent = sent_chunks(monkeypatch)
    buffer = ColumnBuffer("sim")
    with pytest.raises(ValueError, match="needs 2 instances, got 1"):
        buffer.style("world/pedestrians", rr.Points2D, 2, radii=[0.3])
    buffer.style("world/pedestrians", rr.Points2D, 2, radii=[0.3, 0.25])
    for time in (0.0, 0.1, 0.2):
        buffer.add("world/pedestrians", rr.Points2D, time, 2, positions=np.zeros((2, 2)))
    buffer.flush(rr.RecordingStream("negotiation-test"))
    ((_, components),) = sent
    (radii,) = [array for key, array in components.items()
                if getattr(key, "component", "").endswith("radii")]
    assert radii.to_pylist() == [[pytest.approx(0.3), pytest.approx(0.25)]] * 3


def test_static_components_are_one_row_sent_without_time(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from negotiation.recording_columns import static_components

    sent = sent_chunks(monkeypatch)
    components = static_components(rr.Points2D([[0.0, 1.0], [2.0, 3.0]], labels=["a", "b"]))
    assert all(len(array) == 1 for array in components.values())  # one row each
    buffer = ColumnBuffer("sim")
    buffer.log_static("world/zones", components)
    buffer.flush(rr.RecordingStream("negotiation-test"))
    assert sent == [("world/zones", components)]


def test_each_vehicle_is_drawn_at_its_pose_on_its_own_path(monkeypatch: pytest.MonkeyPatch) -> None:
    # two vehicles, the first on the identity path: one block of rows per entity must
    # not let one vehicle's centres stand for the other's
    import dataclasses
    import math

    from negotiation.paths import StraightPath, vehicle_poses
    from negotiation.scenarios import get_scenario

    sent = sent_chunks(monkeypatch)
    scenario = dataclasses.replace(get_scenario("two-way"), paths=(
        StraightPath(), StraightPath(origin=(0.0, 1.5), heading=math.pi)))
    worlds: list[Any] = []

    class Keep:
        def on_reset(self, scenario: Any, world: Any) -> None:
            worlds.append(world)

        def on_step(self, record: Any) -> None:
            worlds.append(record.world)

    recorder, _ = Recorder.in_memory()
    env = SharedSpaceEnv(scenario, observers=[Keep()], recorder=recorder)
    agents: dict[str, Any] = {name: CruiseVehicle(env.scenario) for name in env.vehicle_agents}
    agents |= {name: ConstantSpeedPedestrian(env.scenario) for name in env.pedestrian_agents}
    run_episode(env, agents, seed=0)
    recorder.flush()
    (components,) = [components for path, components in sent if path == "world/vehicles"]
    (centres,) = [array for key, array in components.items()
                  if getattr(key, "component", "").endswith("centers")]
    assert len(worlds) == len(centres) > 2
    for world, row in zip(worlds, centres.to_pylist(), strict=True):
        expected = vehicle_poses(world.vehicles, scenario.paths)[:, :2]
        np.testing.assert_allclose(np.array(row), expected, atol=1e-9)
