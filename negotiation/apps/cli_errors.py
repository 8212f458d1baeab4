"""The CLI's user-error boundary: one-line messages, checked option values, no tracebacks.

A user's mistake (a bad option value, a missing file, an unknown name) ends the command
with exit status 2 and one line on stderr, ``negotiation: error: ...``, naming the value
and what is allowed. Output piped into a command that stops reading early (``| head``)
ends quietly with the status a shell gives a process killed by SIGPIPE (141).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from typing import NoReturn

USAGE_ERROR = 2  # [-] exit status of a user's mistake (argparse's too)
BROKEN_PIPE = 141  # [-] 128 + SIGPIPE, what a shell reports for `... | head`
INTERRUPTED = 130  # [-] 128 + SIGINT


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line: the message and where help is."""

    def error(self, message: str) -> NoReturn:
        """Print ``<prog>: error: <message> (see <prog> --help)`` and exit with status 2."""
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None


def integer_at_least(low: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer ``>= low``; otherwise the value and the range."""

    def parse(text: str) -> int:
        value = _integer(text)
        if value < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {value}")
        return value

    parse.__name__ = f"integer >= {low}"  # argparse names the type in some messages
    return parse


def print_error(message: object) -> None:
    """One line on stderr: ``negotiation: error: <message>``."""
    text = " ".join(line.strip() for line in str(message).splitlines())  # one line
    print(f"negotiation: error: {text}", file=sys.stderr)


def silence_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the exit flush cannot fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a real file (tests)
        pass
    finally:
        os.close(devnull)


def run_guarded(handler: Callable[[], int]) -> int:
    """Run a command: user errors become one line, a closed pipe a quiet exit.

    ``ValueError`` is how the project reports a bad value; ``OSError`` is a file or folder
    the user named that cannot be read or written. Anything else is a bug and keeps its
    traceback.
    """
    try:
        result = handler()
        sys.stdout.flush()
    except BrokenPipeError:
        silence_stdout()
        return BROKEN_PIPE
    except KeyboardInterrupt:
        print("negotiation: interrupted", file=sys.stderr)
        return INTERRUPTED
    except ValueError as error:
        print_error(error)
        return USAGE_ERROR
    except OSError as error:
        where = f" {error.filename!r}" if getattr(error, "filename", None) else ""
        print_error(f"{error.strerror or error}{where}")
        return USAGE_ERROR
    return result
