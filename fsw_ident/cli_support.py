"""What both command-line tools share: running a command with user errors as one line on
stderr, and parsing comma-separated numbers."""

from __future__ import annotations

import argparse

import os
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from fsw_ident.errors import InputError, UserError

#: Options whose value is a comma-separated list of numbers that may start with a minus sign.
NUMBER_LIST_OPTIONS = ("--q", "--normal", "--wrench")


def join_number_lists(argv: Sequence[str]) -> list[str]:
    """Turn ``--q -1,2`` into ``--q=-1,2`` so that argparse does not take ``-1,2`` for an option."""
    joined, tokens = [], list(argv)
    i = 0
    while i < len(tokens):
        if tokens[i] in NUMBER_LIST_OPTIONS and i + 1 < len(tokens):
            joined.append(f"{tokens[i]}={tokens[i + 1]}")
            i += 2
        else:
            joined.append(tokens[i])
            i += 1
    return joined


def parse_numbers(text: str, count: int, option: str) -> np.ndarray:
    """``count`` finite numbers from ``"a,b,c"``; ``option`` names the flag in the error."""
    parts = [part.strip() for part in text.split(",")]
    try:
        values = np.array([float(part) for part in parts])
    except ValueError:
        raise InputError(f"{option}: '{text}' is not a comma-separated list of numbers") from None
    if values.size != count:
        raise InputError(f"{option}: expected {count} values, got {values.size}")
    if not np.all(np.isfinite(values)):
        raise InputError(f"{option}: values must be finite")
    return values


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


def _number_type(kind, test, wanted: str):
    """An argparse type: ``kind(text)`` that passes ``test`` (NaN never does), else an error."""
    def convert(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not test(value):
            raise argparse.ArgumentTypeError(f"must be {wanted}, got {text}")
        return value
    convert.__name__ = wanted
    return convert


non_negative_int = _number_type(int, lambda v: v >= 0, "a whole number >= 0")
positive_int = _number_type(int, lambda v: v >= 1, "a whole number >= 1")
positive_float = _number_type(float, lambda v: 0.0 < v < float("inf"), "a positive number")
non_negative_float = _number_type(float, lambda v: 0.0 <= v < float("inf"), "a number >= 0")
