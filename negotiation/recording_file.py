"""An ``.rrd`` file opened and finished on a worker thread while episodes run.

Opening a file is Rerun's work more than Python's: the file sink and its writer thread, the
blueprint's chunks handed on (``recording_blueprint``); finishing it (``disconnect``) waits
for the writer to encode the data and write the footer. Both are native calls that release
the GIL, so they run on a worker thread beside the simulation; the Python part (the
blueprint's stream) runs on the caller's thread, where it does not wait for the GIL. Rows a
stream gets before it has a sink wait in the stream and go to the file once it opens.

The worker takes its jobs in order, one per process (a forked child makes its own):
``open_in_background`` queues the opening, ``finish_in_background`` the finishing (it
first raises what opening raised), ``wait_for_files`` waits for every file queued so far
and raises the first failure. At exit the worker still finishes every file queued (the
thread pool runs its queue out before the interpreter's exit handlers, Rerun's among them).
"""

from __future__ import annotations

import os
import weakref
from concurrent.futures import Future, ThreadPoolExecutor
from functools import cache
from pathlib import Path

import rerun as rr

from negotiation.recording_blueprint import default_blueprint_storage, save_with_blueprint
from negotiation.recording_layout import SceneLayout

_OPENING: weakref.WeakKeyDictionary[rr.RecordingStream, Future[None]] = (
    weakref.WeakKeyDictionary())
_FINISHING: list[tuple[str, Future[None]]] = []  # (file, its finishing) not yet waited for


class RecordingFileError(RuntimeError):
    """A recording file could not be written; the message names the file."""


@cache
def _worker(pid: int) -> ThreadPoolExecutor:
    """The worker thread that opens and finishes files, one per process."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"rerun-file-worker-{pid}")


def open_in_background(
    stream: rr.RecordingStream, application_id: str, path: Path, layout: SceneLayout
) -> None:
    """Give ``stream`` its file sink at ``path`` and the default blueprint, on the worker.

    ``application_id`` is the stream's (the blueprint's must match). Rows logged before the
    sink exists wait in the stream and go to the file when it opens.
    """
    blueprint = default_blueprint_storage(application_id, layout)
    _OPENING[stream] = _worker(os.getpid()).submit(save_with_blueprint, stream, path, blueprint)


def wait_until_open(stream: rr.RecordingStream) -> None:
    """Wait until ``stream``'s file (``open_in_background``) is open; nothing if none."""
    opening = _OPENING.pop(stream, None)
    if opening is not None:
        opening.result()


def finish_in_background(stream: rr.RecordingStream, track: str | None = None) -> Future[None]:
    """Disconnect ``stream`` on the worker: its file, if any, is complete once this is done.

    The future raises what opening the file raised. With ``track`` (the file's name)
    ``wait_for_files`` waits for it and names it in its errors; without, the caller waits
    on the future itself.
    """
    opening = _OPENING.pop(stream, None)

    def finish() -> None:
        try:
            if opening is not None:
                opening.result()
        finally:
            stream.disconnect()

    finishing = _worker(os.getpid()).submit(finish)
    if track is not None:
        _FINISHING.append((track, finishing))
    return finishing


def wait_for_files() -> list[str]:
    """Wait until every file queued to finish is complete; their names, in queue order.

    Raises ``RecordingFileError`` naming the first file that failed (after waiting for all).
    """
    done = list(_FINISHING)
    _FINISHING.clear()
    failures = []
    for path, finishing in done:
        error = finishing.exception()
        if error is not None:
            failures.append((path, error))
    if failures:
        path, error = failures[0]
        others = f" (and {len(failures) - 1} more)" if len(failures) > 1 else ""
        raise RecordingFileError(f"recording {path} was not written: {error}{others}") from error
    return [path for path, _ in done]
