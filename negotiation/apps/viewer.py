"""Screenshots of a recording in the real Rerun viewer, on a virtual display if there is none.

``virtual_display()`` starts Xvfb when ``DISPLAY`` is unset (and stops it on exit);
``screenshots()`` opens a recording in a fresh viewer on a free port, moves the time cursor
to each requested moment, saves a PNG of the whole window per moment, and raises if the
viewer logged an error. Needs the ``rerun`` executable beside the Python interpreter and,
without a GPU, a software Vulkan driver (``scripts/ci_viewer.sh`` installs Debian's).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
from rerun.experimental import ViewerClient

from negotiation.recording_layout import TIMELINE

WINDOW_SIZE = (1600, 1000)  # [px] the viewer window, as in the README's screenshots
XVFB_START_TIMEOUT = 10.0  # [s]
SETTLE_SECONDS = 2.0  # [s] wait after moving the cursor, so every view has repainted
NOTICE_SECONDS = 10.0  # [s] wait after loading: the viewer's start-up notices fade out
VIEWER_START_TIMEOUT = 60.0  # [s] software rendering on a busy machine starts slowly


def rerun_executable() -> str:
    """The ``rerun`` viewer installed with rerun-sdk beside this Python."""
    found = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if found is None:
        raise RuntimeError("no rerun executable beside python or on PATH; install rerun-sdk")
    return found


def _free_display() -> int:
    for number in range(90, 200):
        if not Path(f"/tmp/.X11-unix/X{number}").exists() and not Path(
            f"/tmp/.X{number}-lock"
        ).exists():
            return number
    raise RuntimeError("no free X display number in :90 … :199")


@contextlib.contextmanager
def virtual_display() -> Iterator[str]:
    """Yield a usable ``DISPLAY``: the current one, or a new Xvfb stopped on exit."""
    current = os.environ.get("DISPLAY")
    if current:
        yield current
        return
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        raise RuntimeError("no DISPLAY and no Xvfb; run `bash scripts/ci_viewer.sh` (as root)")
    number = _free_display()
    # twice the window and more: the pointer starts at the screen's centre, outside the
    # window, so no tooltip shows in the screenshots
    width, height = (2 * size + 200 for size in WINDOW_SIZE)
    process = subprocess.Popen(
        [xvfb, f":{number}", "-screen", "0", f"{width}x{height}x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + XVFB_START_TIMEOUT
        while not Path(f"/tmp/.X11-unix/X{number}").exists():
            if process.poll() is not None or time.monotonic() > deadline:
                error = process.stderr.read().decode() if process.stderr else ""
                raise RuntimeError(f"Xvfb :{number} did not start: {error.strip()[-500:]}")
            time.sleep(0.05)
        os.environ["DISPLAY"] = f":{number}"
        yield f":{number}"
    finally:
        os.environ.pop("DISPLAY", None)
        _stop(process)


def _stop(process: subprocess.Popen[bytes]) -> None:
    """Terminate ``process``; kill it if it has not ended within 10 s."""
    process.terminate()
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def screenshots(
    recording: Path, moments: Sequence[float], out: Sequence[Path], *, wait_notices: bool = True
) -> list[str]:
    """Save a screenshot of ``recording`` at each moment [s] of ``sim`` into ``out``.

    ``wait_notices``: first wait ``NOTICE_SECONDS`` for the viewer's start-up notices
    (software renderer, container) to fade, so they do not cover the views.

    Returns the viewer's warnings; raises ``RuntimeError`` if the viewer does not start or
    logs an error. The viewer is stopped before returning.
    """
    if len(moments) != len(out):
        raise ValueError(f"one output path per moment: {len(moments)} moments, {len(out)} paths")
    env = dict(os.environ)
    if not env.get("XDG_RUNTIME_DIR"):
        runtime = Path("/tmp/negotiation-viewer-runtime")
        runtime.mkdir(mode=0o700, parents=True, exist_ok=True)
        env["XDG_RUNTIME_DIR"] = str(runtime)
    port = _free_port()
    width, height = WINDOW_SIZE
    viewer = subprocess.Popen(
        [rerun_executable(), "--window-size", f"{width}x{height}", "--port", str(port),
         str(recording.resolve())],
        env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    try:
        client = _connect(port, viewer)
        if wait_notices:
            time.sleep(NOTICE_SECONDS)
        for moment, path in zip(moments, out, strict=True):
            client.set_time(TIMELINE, duration=moment, play_state="paused")
            time.sleep(SETTLE_SECONDS)
            path.parent.mkdir(parents=True, exist_ok=True)
            client.save_screenshot(str(path.resolve()))
        logs = client.get_logs()
    finally:
        _stop(viewer)
    errors = [f"{entry.target}: {entry.message}" for entry in logs if entry.level == "ERROR"]
    if errors:
        raise RuntimeError(f"the viewer logged errors: {errors}")
    return [f"{entry.target}: {entry.message}" for entry in logs if entry.level == "WARN"]


def _connect(port: int, viewer: subprocess.Popen[bytes]) -> ViewerClient:
    """A client of the viewer on ``port`` once it has loaded its recording."""
    deadline = time.monotonic() + VIEWER_START_TIMEOUT
    last: Exception | None = None
    while time.monotonic() < deadline:
        if viewer.poll() is not None:
            error = viewer.stderr.read().decode() if viewer.stderr else ""
            raise RuntimeError(f"the rerun viewer exited ({viewer.returncode}): {error[-800:]}")
        try:
            client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
            state = client.get_state()
            if state.recordings and not state.loading:
                return client
        except Exception as error:  # noqa: BLE001 - not up yet: retry until the deadline
            last = error
        time.sleep(0.2)
    raise RuntimeError(f"the rerun viewer on port {port} did not come up: {last}")


def colour_share(png: Path, colour: tuple[int, int, int], tolerance: int = 12) -> float:
    """Share of the screenshot's pixels within ``tolerance`` (per channel, of 255) of ``colour``."""
    from PIL import Image

    with Image.open(png) as image:
        pixels = np.asarray(image.convert("RGB"), dtype=np.int16)
    close = np.abs(pixels - np.asarray(colour, dtype=np.int16)).max(axis=-1) <= tolerance
    return float(close.mean())


def lit_share(png: Path, threshold: int = 20) -> float:
    """Share of the screenshot's pixels brighter than ``threshold`` (of 255) in some channel."""
    from PIL import Image

    with Image.open(png) as image:
        pixels = np.asarray(image.convert("RGB"))
    return float((pixels.max(axis=-1) > threshold).mean())
