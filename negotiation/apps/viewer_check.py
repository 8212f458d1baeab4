"""Can ``negotiation run --spawn`` show a Rerun viewer here? Answered before any work.

``Recorder.spawn`` starts the ``rerun`` viewer, a window, and streams to it on TCP port
9876 (or reuses a viewer already listening there). Without a display the window never
opens and the stream waits for minutes, so the CLI asks first. Spawning can work when

- a viewer already listens on ``127.0.0.1:9876`` (any display, e.g. a forwarded port), or
- on Linux and other X11/Wayland systems: ``WAYLAND_DISPLAY`` names a socket that exists,
  or ``DISPLAY`` names an X server that answers (a local ``:N`` has the socket
  ``/tmp/.X11-unix/XN``; ``host:N`` accepts a TCP connection on port 6000 + N);
- on macOS and Windows: always (their window systems need no variable).
"""

from __future__ import annotations

import os
import re
import socket
import sys
from collections.abc import Mapping
from pathlib import Path

VIEWER_PORT = 9876  # [-] the Rerun viewer's default gRPC port, as rr.spawn uses it
CONNECT_TIMEOUT = 0.5  # [s] per TCP probe (a viewer, a remote X server): a LAN answers in ms
X11_SOCKET_DIR = Path("/tmp/.X11-unix")


def _answers(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT):
            return True
    except OSError:
        return False


def _x_display_answers(display: str, socket_dir: Path) -> bool:
    match = re.fullmatch(r"(?P<host>[^:]*):(?P<number>\d+)(\.\d+)?", display)
    if match is None:
        return False
    host, number = match["host"], int(match["number"])
    if host in ("", "unix"):
        return (socket_dir / f"X{number}").exists()
    return _answers(host, 6000 + number)


def _wayland_socket_exists(name: str, environ: Mapping[str, str]) -> bool:
    path = Path(name)
    if not path.is_absolute():
        path = Path(environ.get("XDG_RUNTIME_DIR", "")) / name
    return path.exists()


def spawn_problem(
    environ: Mapping[str, str] | None = None,
    platform: str | None = None,
    viewer_port: int = VIEWER_PORT,
    socket_dir: Path = X11_SOCKET_DIR,
) -> str | None:
    """Why a spawned viewer cannot show here, or ``None`` when it can (see the module doc)."""
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if _answers("127.0.0.1", viewer_port):
        return None
    if platform.startswith(("darwin", "win32", "cygwin")):
        return None
    wayland = environ.get("WAYLAND_DISPLAY", "")
    if wayland and _wayland_socket_exists(wayland, environ):
        return None
    display = environ.get("DISPLAY", "")
    if display and _x_display_answers(display, socket_dir):
        return None
    if not display and not wayland:
        found = "DISPLAY and WAYLAND_DISPLAY are unset"
    else:
        found = f"no display answers (DISPLAY={display!r}, WAYLAND_DISPLAY={wayland!r})"
    return (f"--spawn needs a display for the Rerun viewer, but {found} and no viewer listens "
            f"on port {viewer_port}; write a recording instead with --rrd out.rrd and open it "
            "on a machine with a screen: rerun out.rrd")


def require_spawnable() -> None:
    """Raise ``ValueError`` with ``spawn_problem``'s reason when no viewer can show."""
    problem = spawn_problem()
    if problem is not None:
        raise ValueError(problem)


def check_recording_path(path: str | Path) -> Path:
    """``path`` as a file for ``--rrd``: not a folder, inside a folder that exists or can be made.

    Raises:
        ValueError: naming the path and what is allowed.

    """
    target = Path(path)
    if str(path).strip() == "":
        raise ValueError("--rrd needs a file path, e.g. --rrd out.rrd")
    if target.is_dir() or str(path).endswith(os.sep):
        raise ValueError(f"--rrd {str(path)!r} is a folder; give a file path such as "
                         f"{str(target / 'out.rrd')!r}")
    parent = next((p for p in target.absolute().parents if p.exists()), None)
    if parent is None or not parent.is_dir():
        raise ValueError(f"--rrd {str(path)!r}: {str(parent)!r} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"--rrd {str(path)!r}: cannot write into {str(parent)!r}")
    return target
