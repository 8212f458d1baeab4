"""An ``.rrd`` file opened on a worker thread while the episode runs.

Opening a file is Rerun's work more than Python's: the file sink and its writer thread, a
blueprint stream, the blueprint's chunks handed on (``recording_blueprint``). The recorder
buffers its rows until a flush, and rows a stream gets before it has a sink wait in the
stream and go to the file once it opens, so nothing needs the file before the first flush.
``open_in_background`` starts the opening and returns at once; ``wait_until_open`` (the
recorder calls it before flushing) waits for it and raises what opening raised, so a file is
still complete when ``Recorder.close`` returns.
"""

from __future__ import annotations

import os
import weakref
from concurrent.futures import Future, ThreadPoolExecutor
from functools import cache
from pathlib import Path

import rerun as rr

from negotiation.recording_blueprint import save_with_default_blueprint
from negotiation.recording_layout import SceneLayout

_OPENING: weakref.WeakKeyDictionary[rr.RecordingStream, Future[None]] = (
    weakref.WeakKeyDictionary())


@cache
def _opener(pid: int) -> ThreadPoolExecutor:
    """The worker thread that opens files, one per process (a forked child makes its own)."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"rerun-file-opener-{pid}")


def open_in_background(
    stream: rr.RecordingStream, application_id: str, path: Path, layout: SceneLayout
) -> None:
    """Give ``stream`` its file sink at ``path`` and the default blueprint, on a worker thread.

    ``application_id`` is the stream's (the blueprint's must match). Rows logged before the
    sink exists wait in the stream and go to the file when it opens; ``wait_until_open``
    (called before flushing) waits for it and raises what opening raised.
    """
    opener = _opener(os.getpid())
    _OPENING[stream] = opener.submit(
        save_with_default_blueprint, stream, application_id, path, layout)


def wait_until_open(stream: rr.RecordingStream) -> None:
    """Wait until ``stream``'s file (``open_in_background``) is open; nothing if none."""
    opening = _OPENING.pop(stream, None)
    if opening is not None:
        opening.result()
