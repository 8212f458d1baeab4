import socket
from collections.abc import Iterator
from pathlib import Path

import pytest

from negotiation.apps.viewer_check import check_recording_path, spawn_problem


@pytest.fixture
def free_port() -> int:
    """A port nothing listens on (bound once, then released)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port: int = probe.getsockname()[1]
    return port


@pytest.fixture
def listening_port() -> Iterator[int]:
    """A port something listens on, as a running Rerun viewer would."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        yield server.getsockname()[1]


def test_no_display_variables_is_a_problem(free_port: int, tmp_path: Path) -> None:
    problem = spawn_problem({}, "linux", viewer_port=free_port, socket_dir=tmp_path)
    assert problem is not None
    assert "DISPLAY and WAYLAND_DISPLAY are unset" in problem
    assert "--rrd out.rrd" in problem


def test_a_local_x_display_needs_its_socket(free_port: int, tmp_path: Path) -> None:
    environ = {"DISPLAY": ":7"}
    problem = spawn_problem(environ, "linux", viewer_port=free_port, socket_dir=tmp_path)
    assert problem is not None and "DISPLAY=':7'" in problem
    (tmp_path / "X7").touch()
    assert spawn_problem(environ, "linux", viewer_port=free_port, socket_dir=tmp_path) is None
    assert spawn_problem({"DISPLAY": "unix:7.0"}, "linux", viewer_port=free_port,
                         socket_dir=tmp_path) is None


def test_a_wayland_socket_counts(free_port: int, tmp_path: Path) -> None:
    environ = {"WAYLAND_DISPLAY": "wayland-0", "XDG_RUNTIME_DIR": str(tmp_path)}
    assert spawn_problem(environ, "linux", viewer_port=free_port, socket_dir=tmp_path)
    (tmp_path / "wayland-0").touch()
    assert spawn_problem(environ, "linux", viewer_port=free_port, socket_dir=tmp_path) is None


def test_a_remote_x_display_must_answer(
    free_port: int, listening_port: int, tmp_path: Path
) -> None:
    assert free_port > 6000 and listening_port > 6000  # ephemeral ports
    silent = {"DISPLAY": f"127.0.0.1:{free_port - 6000}"}
    assert spawn_problem(silent, "linux", viewer_port=free_port, socket_dir=tmp_path)
    answering = {"DISPLAY": f"127.0.0.1:{listening_port - 6000}.0"}
    assert spawn_problem(answering, "linux", viewer_port=free_port, socket_dir=tmp_path) is None


def test_a_running_viewer_is_enough(listening_port: int, tmp_path: Path) -> None:
    assert spawn_problem({}, "linux", viewer_port=listening_port, socket_dir=tmp_path) is None


@pytest.mark.parametrize("platform", ["darwin", "win32"])
def test_macos_and_windows_have_a_window_system(platform: str, free_port: int) -> None:
    assert spawn_problem({}, platform, viewer_port=free_port) is None


def test_recording_path_checks(tmp_path: Path) -> None:
    assert check_recording_path(tmp_path / "new" / "out.rrd") == tmp_path / "new" / "out.rrd"
    with pytest.raises(ValueError, match="is a folder; give a file path such as"):
        check_recording_path(tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match="is not a folder"):
        check_recording_path(tmp_path / "file" / "out.rrd")
    with pytest.raises(ValueError, match="--rrd needs a file path"):
        check_recording_path("")
