"""What several commands share: the ``--ray`` option and staged result folders."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from pathlib import Path

    from negotiation.experiments.result_folder import StagedFolder

T = TypeVar("T")


def staged(folder: StagedFolder, produce: Callable[[Path], T]) -> T | None:
    """``produce(folder.staging)``, then commit the folder; on any error discard it.

    Returns ``None`` after Ctrl-C (said on stderr), leaving the target as it was.
    """
    try:
        made = produce(folder.staging)
        folder.commit()
    except KeyboardInterrupt:
        folder.discard()
        print(f"negotiation: interrupted; nothing written, {str(folder.target)!r} is as it was",
              file=sys.stderr)
        return None
    except BaseException:
        folder.discard()
        raise
    return made


def add_ray_option(parser: argparse.ArgumentParser) -> None:
    """``--ray ADDRESS``: run the episodes as Ray tasks (``negotiation.experiments.executors``)."""
    parser.add_argument("--ray", default=None, metavar="ADDRESS",
                        help="run the episodes as tasks on the Ray cluster at ADDRESS (e.g. "
                             "auto, HOST:6379, ray://HOST:10001; 'local' starts one in this "
                             "process; needs negotiation[ray]); default: local process pool")
