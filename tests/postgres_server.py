"""A private PostgreSQL server for one test session: own data folder, own free port.

The tests never install anything: ``scripts/ci_postgres.sh --install-only`` (run by
``make test`` as root, through ``scripts/test_packages.sh``) installs PostgreSQL.
``private_server()`` runs ``initdb`` into a fresh temporary folder, starts ``postgres`` on a
free port of 127.0.0.1 with its socket in that folder, yields the URL, and stops the server
and deletes the folder afterwards, so two test runs at once never share a server, a port or
a lock file, and nothing is left running. As root the server runs as user ``postgres``
(PostgreSQL refuses to run as root).
"""

from __future__ import annotations

import contextlib
import os
import pwd
import shutil
import socket
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

INSTALL_HINT = "`bash scripts/ci_postgres.sh --install-only` (as root; `make test` does it)"
START_ATTEMPTS = 5  # [-] a free port may be taken by another process before the server binds
USER = "negotiation"


class PostgresUnavailable(RuntimeError):
    """PostgreSQL is not installed, or no private server could be started."""


def server_binaries() -> Path:
    """The folder with ``initdb``, ``pg_ctl`` and ``postgres`` (the newest version)."""
    versions = sorted(Path("/usr/lib/postgresql").glob("*/bin/initdb"),
                      key=lambda path: int(path.parts[-3]) if path.parts[-3].isdigit() else 0)
    if versions:
        return versions[-1].parent
    on_path = shutil.which("initdb")
    if on_path is None:
        raise PostgresUnavailable(f"PostgreSQL is not installed; install it with {INSTALL_HINT}")
    return Path(on_path).parent


def free_port() -> int:
    """A TCP port of 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port: int = probe.getsockname()[1]
    return port


def _as_owner(argv: list[str]) -> list[str]:
    return ["runuser", "-u", "postgres", "--", *argv] if os.geteuid() == 0 else argv


def _run(argv: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(_as_owner(argv), capture_output=True, text=True, timeout=120,
                          stdin=subprocess.DEVNULL)


@contextlib.contextmanager
def private_server() -> Iterator[str]:
    """Start a throwaway server; yield its URL; stop it and delete its files."""
    binaries = server_binaries()
    folder = Path(tempfile.mkdtemp(prefix="negotiation-postgres-"))
    data = folder / "data"
    started = False
    try:
        if os.geteuid() == 0:
            owner = pwd.getpwnam("postgres")
            os.chown(folder, owner.pw_uid, owner.pw_gid)
        initdb = _run([str(binaries / "initdb"), "-D", str(data), "-U", USER, "--auth=trust",
                       "--no-sync", "-E", "UTF8"])
        if initdb.returncode != 0:
            raise PostgresUnavailable(f"initdb failed: {initdb.stderr.strip()[-500:]}")
        for _ in range(START_ATTEMPTS):
            port = free_port()
            options = (f"-p {port} -k {folder} -c listen_addresses=127.0.0.1 -c fsync=off "
                       "-c full_page_writes=off")
            start = _run([str(binaries / "pg_ctl"), "-D", str(data), "-l", str(folder / "log"),
                          "-o", options, "-w", "-t", "60", "start"])
            if start.returncode == 0:
                started = True
                break
        if not started:
            log = (folder / "log").read_text() if (folder / "log").exists() else ""
            raise PostgresUnavailable(f"the private server did not start: {log[-500:]}")
        yield f"postgresql://{USER}@127.0.0.1:{port}/postgres"
    finally:
        if started:
            _run([str(binaries / "pg_ctl"), "-D", str(data), "-m", "fast", "-w", "stop"])
        shutil.rmtree(folder, ignore_errors=True)
