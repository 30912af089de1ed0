"""Errors a user can cause and fix, with the exit code the command-line tools return for each.

Anything raised as a :class:`UserError` is printed as one line on stderr, without a traceback.
"""


class UserError(Exception):
    """A problem with the user's input or data; ``exit_code`` is what the CLI returns."""

    exit_code = 2


class InputError(UserError):
    """A file, option or value that cannot be used as given (exit code 2)."""

    exit_code = 2


class MissingTopic(InputError):
    """A readable recording without a topic the command needs (exit code 2); ``fsw-ident
    inspect`` shows what the recording holds instead."""


class UnidentifiableError(UserError):
    """The data cannot support a value for some joint (exit code 3)."""

    exit_code = 3


class DriftAlarm(UserError):
    """A recalibration found a joint whose stiffness changed significantly (exit code 4)."""

    exit_code = 4


class CheckFailed(UserError):
    """A check of the data failed (a frame mismatch, residuals far beyond the plateaus' scatter):
    a result would be wrong, so none is written (exit code 3)."""

    exit_code = 3
