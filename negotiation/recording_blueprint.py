"""The default blueprint, built once per process and layout, sent to each new recording.

Building a blueprint logs each of its views and containers from Python (about 40
messages), and a blueprint's storage is emptied when it is sent, so building it for every
recording costs a few milliseconds each time. Here it is built once: saved to a temporary
``.rbl`` file and read back as chunks, which each file's own blueprint stream sends in a
single call; the file's sink then starts with them, as ``RecordingStream.save(path,
default_blueprint=...)`` does (the application's default, not made active).
"""

from __future__ import annotations

import tempfile
from functools import cache
from pathlib import Path

import rerun as rr
import rerun_bindings as bindings
from rerun.chunk import Chunk, RrdReader

from negotiation.recording_layout import SceneLayout, default_blueprint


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
