"""What both command-line tools share in running a command: a user error as one line on stderr
and its exit code, the libraries' own log lines kept from the user, and progress lines."""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Callable

from fsw_ident.errors import UserError


def quiet_library_logs() -> None:
    """Keep the libraries' own log lines (python-can's "uptime library not available") from the
    user: what matters reaches them as the toolkit's messages, from the exceptions it raises."""
    logger = logging.getLogger("can")
    if not any(isinstance(handler, logging.NullHandler) for handler in logger.handlers):
        logger.addHandler(logging.NullHandler())
    logger.propagate = False


def run_command(program: str, command: Callable[[], int]) -> int:
    """Run ``command``; a :class:`UserError` becomes one line on stderr and its exit code."""
    try:
        return command()
    except UserError as error:
        print(f"{program}: error: {error}", file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt:
        print(f"{program}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader (e.g. `| head`) stopped: say nothing more, and do not fail at exit either
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


class Progress:
    """Periodic progress lines on stderr: ``label: 42 %``, at most one every ``every_s``."""

    def __init__(self, label: str, every_s: float = 2.0):
        self.label, self.every_s = label, every_s
        self._last = time.monotonic()

    def __call__(self, fraction: float) -> None:
        now = time.monotonic()
        if now - self._last >= self.every_s:
            self._last = now
            print(f"{self.label}: {100 * min(max(fraction, 0.0), 1.0):.0f} %", file=sys.stderr,
                  flush=True)
