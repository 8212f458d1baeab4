"""Closed recording streams freed: Rerun keeps each one, with its threads, until swept.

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
import threading
import warnings

import rerun as rr
import rerun_bindings as bindings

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
