"""The CI's PostgreSQL bootstrap survives a server that was killed without a shutdown.

A session's processes are killed before CI runs, so the server's lock files outlive it. When
a lock names a process ID that a later boot has given to another process of user postgres,
PostgreSQL refuses to start ("lock file ... already exists"). This test kills a throwaway
cluster of its own (a unique name, a free port: two test runs at once do not meet), points its
locks at such a process and runs the script again. The script runs with ``--no-install``: the
tests never install anything (``make test`` does, with ``--install-only``).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.postgres_server import INSTALL_HINT, free_port

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "ci_postgres.sh"
CLUSTER = f"negotiation_stale_lock_{os.getpid()}_{uuid.uuid4().hex[:8]}"
PORT = str(free_port())


def _bootstrap() -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "NEGOTIATION_PG_PORT": PORT, "NEGOTIATION_PG_CLUSTER": CLUSTER}
    return subprocess.run(["bash", str(SCRIPT), "--no-install"], capture_output=True,
                          text=True, env=env, stdin=subprocess.DEVNULL, timeout=300)


def _cluster_line() -> list[str] | None:
    """This test's cluster's fields in pg_lsclusters (version, name, port, status, ...)."""
    listed = subprocess.run(["pg_lsclusters", "-h"], capture_output=True, text=True, check=True)
    for line in listed.stdout.splitlines():
        fields = line.split()
        if fields[1] == CLUSTER:
            return fields
    return None


def _cluster_field(index: int) -> str:
    fields = _cluster_line()
    assert fields is not None, f"cluster {CLUSTER} is not listed by pg_lsclusters"
    return fields[index]


def _drop_cluster() -> None:
    fields = _cluster_line()
    if fields is not None:
        subprocess.run(["pg_dropcluster", "--stop", fields[0], CLUSTER], capture_output=True)


@pytest.fixture
def throwaway_cluster() -> Iterator[None]:
    message = ""
    if os.geteuid() != 0:
        message = "the bootstrap script starts PostgreSQL clusters, which needs root"
    elif shutil.which("pg_createcluster") is None:
        message = f"PostgreSQL is not installed; install it with {INSTALL_HINT}"
    if message:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"{message}; CI=true, so this test may not be skipped")
        pytest.skip(message)
    _drop_cluster()
    try:
        yield
    finally:
        _drop_cluster()


def _kill_server(data_dir: Path) -> None:
    postmaster = int((data_dir / "postmaster.pid").read_text().split()[0])
    children = subprocess.run(["pgrep", "-P", str(postmaster)], capture_output=True, text=True)
    for pid in [postmaster, *map(int, children.stdout.split())]:
        os.kill(pid, signal.SIGKILL)
    deadline = time.monotonic() + 30
    while Path(f"/proc/{postmaster}").exists() and time.monotonic() < deadline:
        time.sleep(0.1)


def _point_lock_at(lock: Path, pid: int) -> None:
    lines = lock.read_text().splitlines()
    lock.write_text("\n".join([str(pid), *lines[1:]]) + "\n")


def test_bootstrap_removes_locks_of_a_killed_server(throwaway_cluster: None) -> None:
    first = _bootstrap()
    assert first.returncode == 0, first.stderr
    assert first.stdout.strip().endswith(f"@127.0.0.1:{PORT}/negotiation")

    data_dir = Path(_cluster_field(5))
    _kill_server(data_dir)
    assert _cluster_field(3) == "down"
    # Another process of user postgres now holds the ID the locks name.
    impostor = subprocess.Popen(["runuser", "-u", "postgres", "--", "sleep", "300"])
    sleeper = impostor.pid
    try:
        time.sleep(0.3)
        # runuser forks the command for its PAM session, or runs it in its own process.
        children = subprocess.run(["pgrep", "-P", str(impostor.pid)], capture_output=True,
                                  text=True).stdout.split()
        sleeper = int(children[0]) if children else impostor.pid
        socket_lock = Path(f"/var/run/postgresql/.s.PGSQL.{PORT}.lock")
        for lock in (socket_lock, data_dir / "postmaster.pid"):
            _point_lock_at(lock, sleeper)

        second = _bootstrap()
        assert second.returncode == 0, second.stderr
        assert f"removing stale lock {socket_lock}" in second.stderr
        assert _cluster_field(3) == "online"
    finally:
        # runuser reaps its child and then exits itself.
        with contextlib.suppress(ProcessLookupError):
            os.kill(sleeper, signal.SIGKILL)
        try:
            impostor.wait(timeout=10)
        except subprocess.TimeoutExpired:
            impostor.kill()
            impostor.wait()
