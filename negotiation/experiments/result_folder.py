"""An evaluation's output folder, written all at once or not at all.

``negotiation evaluate --out DIR`` never leaves a partial report and never mixes two runs:

1. before any episode is played, ``StagedFolder.open`` checks ``DIR``: a folder that holds an
   earlier result is refused unless ``force`` is given, a folder with other content (or a
   file) is always refused, and a hidden staging folder ``.DIR.staging-<random>`` is made
   beside it, which proves that the place is writable;
2. every output (report, data, plots, recordings) is written into the staging folder;
3. ``commit`` moves the staging folder to ``DIR`` by a rename; with ``force`` the earlier
   result is first renamed away and deleted only after the new one is in place, so a
   reader finds either the old folder or the new one, whole. ``discard`` (on an error or
   Ctrl-C) removes the staging folder and leaves ``DIR`` as it was.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

RESULT_MARKERS = ("report.md", "summary.json", "runs.csv", "table.md")
"""Files whose presence marks a folder as an earlier evaluation's result."""


def holds_result(folder: Path) -> bool:
    """Whether ``folder`` holds an earlier evaluation's output."""
    return any((folder / name).exists() for name in RESULT_MARKERS)


@dataclass(frozen=True, slots=True)
class StagedFolder:
    """Where the outputs go (``staging``) until ``commit`` puts them at ``target``."""

    target: Path
    staging: Path
    force: bool

    @classmethod
    def open(cls, target: str | Path, *, force: bool = False) -> StagedFolder:
        """Check ``target`` and make the staging folder beside it (see the module doc).

        Raises:
            ValueError: ``target`` is a file, a folder with other content, an earlier
                result without ``force``, or a place that cannot be written.

        """
        target = Path(target)
        if target.exists() and not target.is_dir():
            raise ValueError(f"--out {str(target)!r} is a file; give a folder")
        if target.is_dir() and any(target.iterdir()):
            if not holds_result(target):
                raise ValueError(
                    f"--out {str(target)!r} is a folder with other content, not an earlier "
                    "result; give a new or empty folder"
                )
            if not force:
                raise ValueError(
                    f"--out {str(target)!r} already holds a result; give another folder, or "
                    "--force to replace it (the whole folder, recordings included)"
                )
        parent = target.absolute().parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.staging-", dir=parent))
        except OSError as error:
            raise ValueError(
                f"--out {str(target)!r} is not writable: {error.strerror or error}"
            ) from None
        return cls(target=target, staging=staging, force=force)

    def commit(self) -> Path:
        """Put the staged outputs at ``target`` (replacing an earlier result if forced)."""
        os.chmod(self.staging, 0o777 & ~_umask())  # mkdtemp makes it private (0700)
        previous = None
        if not self.force and self.target.exists() and (
            not self.target.is_dir() or any(self.target.iterdir())
        ):
            raise ValueError(f"--out {str(self.target)!r} was filled by someone else while this "
                             f"evaluation ran; its outputs are in {str(self.staging)!r}")
        if self.target.is_dir():
            if any(self.target.iterdir()):
                previous = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.replaced-",
                                                 dir=self.staging.parent))
                os.replace(self.target, previous / self.target.name)
            else:
                self.target.rmdir()
        os.replace(self.staging, self.target)
        if previous is not None:
            shutil.rmtree(previous, ignore_errors=True)
        return self.target

    def discard(self) -> None:
        """Remove the staging folder; ``target`` stays as it was."""
        shutil.rmtree(self.staging, ignore_errors=True)


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) that replaces ``path`` on success.

    Write the file to the yielded path; when the block ends without an error it is renamed
    to ``path`` in one step, so a reader never sees half a file. On an error it is removed.
    """
    path = Path(path)
    descriptor, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix,
                                        dir=path.parent)
    os.close(descriptor)
    temporary = Path(name)
    try:
        yield temporary
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
