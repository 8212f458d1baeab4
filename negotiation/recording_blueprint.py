"""A file's recording stream: opened with the default blueprint, closed with its threads freed.

The default blueprint is built once per process and layout and sent to each new file.

Building a blueprint logs each of its views and containers from Python (about 40
messages), and a blueprint's storage is emptied when it is sent, so building it for every
recording costs a few milliseconds each time. Here it is built once: saved to a temporary
``.rbl`` file and read back as chunks, which each file's own blueprint stream sends in a
single call; the file's sink then starts with them, as ``RecordingStream.save(path,
default_blueprint=...)`` does (the application's default, not made active).

Rerun 0.41 never frees a Python recording stream on its own (rerun-io/rerun#2116): a closed
file's stream and its blueprint stream keep two threads each and, with them, about 1.4 MB
of memory a file. ``close_stream`` frees the streams nothing refers to any more every
``STREAMS_PER_CLEANUP`` closes, on a thread of its own, so a process that records many files
holds at most about that many files' threads.
"""

from __future__ import annotations

import atexit
import itertools
import os
import tempfile
import threading
import warnings
from functools import cache
from pathlib import Path

import rerun as rr
import rerun_bindings as bindings
from rerun.chunk import Chunk, RrdReader

from negotiation.recording_layout import SceneLayout, default_blueprint

STREAMS_PER_CLEANUP = 64
"""Closed recording streams between two sweeps of the unreferenced ones (a sweep of 64
files' streams takes about 80 ms, 64 ms of it CPU: their threads end and their memory is
freed; about 1 ms a file, paid on the sweep's own thread)."""

_closed_streams = itertools.count(1)
_SWEEPING_PID = os.getpid()
"""The process that sweeps: a forked child inherits its parent's streams without their
threads, and Rerun raises on flushing them ("Fork detected during flush"), so a forked
child does not sweep (its closed streams stay, as without the sweep)."""
_sweep: threading.Thread | None = None  # the last sweep started
_sweep_due = False  # a sweep fell due while the last one still ran


@cache
def blueprint_chunks(application_id: str, layout: SceneLayout) -> tuple[Chunk, ...]:
    """The chunks of ``default_blueprint(layout)`` for ``application_id`` (built once)."""
    with tempfile.TemporaryDirectory(prefix="negotiation-blueprint-") as folder:
        path = Path(folder) / "default.rbl"
        default_blueprint(layout).save(application_id, path)
        reader = RrdReader(path)
        (store,) = reader.blueprints()
        return tuple(reader.stream(store=store).to_chunks())


def save_with_default_blueprint(
    stream: rr.RecordingStream, application_id: str, path: Path, layout: SceneLayout
) -> None:
    """Give ``stream`` a file sink at ``path`` that opens with the default blueprint.

    What ``RecordingStream.save(path, default_blueprint=...)`` does (the blueprint is the
    application's default, not made active), with the blueprint's chunks built once per
    process. Each file gets a blueprint stream of its own: a stream announces its store
    (``StoreInfo``) only into its first sink, and a viewer ignores a blueprint whose store
    was not announced in the file.
    """
    blueprint_stream = rr.RecordingStream._from_native(bindings.new_blueprint(
        application_id=application_id, make_default=False, make_thread_default=False,
        default_enabled=True,
    ))
    memory = blueprint_stream.memory_recording()
    rr.send_chunks(blueprint_chunks(application_id, layout), recording=blueprint_stream)
    bindings.save(str(path), default_blueprint=memory.storage, recording=stream.to_native())
    # the sink holds the blueprint's messages; disconnected, the blueprint stream can be freed
    blueprint_stream.disconnect()


def open_file(application_id: str, path: Path, layout: SceneLayout) -> rr.RecordingStream:
    """A stream of ``application_id`` saving to ``path``, opening with the default blueprint.

    Its batcher never flushes on its own: the recorder sends whole columns at its flushes,
    so a timer thread would only add work.
    """
    stream = rr.RecordingStream(application_id, batcher_config=rr.ChunkBatcherConfig.NEVER())
    save_with_default_blueprint(stream, application_id, path, layout)
    return stream


def close_stream(stream: rr.RecordingStream) -> None:
    """Disconnect ``stream`` (a file is complete on return); now and then free closed streams.

    Every ``STREAMS_PER_CLEANUP``-th call also starts a sweep on a thread of its own (if the
    last one still runs, the first call after it ends does): it frees every recording
    stream of the process that is disconnected and no longer referenced, with its threads
    (``flush_and_cleanup_orphaned_recordings``, what ``rr.init`` does; it flushes the
    others). Rerun releases the GIL meanwhile, so the caller goes on at once (on this
    thread the sweep cost the explicit MPC's recorded episode 0.07 of the recording ratio,
    ``negotiation bench recording``). Not in a process forked from the one that imported
    this module. A sweep that fails (another stream's sink cannot flush: a live viewer that
    went away raises after about 6 s) is a ``RuntimeWarning``: the files are complete anyway.
    """
    global _sweep, _sweep_due
    stream.disconnect()
    if os.getpid() != _SWEEPING_PID:
        return
    due = next(_closed_streams) % STREAMS_PER_CLEANUP == 0
    _sweep_due = _sweep_due or due
    if _sweep_due and (_sweep is None or not _sweep.is_alive()):
        _sweep_due = False
        _sweep = threading.Thread(target=_free_closed_streams, name="rerun-stream-sweep",
                                  daemon=True)
        _sweep.start()


def finish_sweep() -> None:
    """Wait for a sweep of closed streams that still runs (at exit, and for tests)."""
    if _sweep is not None:
        _sweep.join()


def _free_closed_streams() -> None:
    try:
        bindings.flush_and_cleanup_orphaned_recordings()
    except RuntimeError as error:  # another stream's sink cannot flush (a viewer gone)
        warnings.warn(f"closed Rerun streams not freed this time ({error}); the next sweep, "
                      f"{STREAMS_PER_CLEANUP} closes on, tries again", RuntimeWarning,
                      stacklevel=1)


atexit.register(finish_sweep)
