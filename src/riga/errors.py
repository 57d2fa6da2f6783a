"""Errors that riga raises for bad input.

Every error a user can cause by what they pass in (a file, an array, a weights
file, a setting) is a :class:`RigaError`. The command line turns these into a
one-line message and exit code 2; anything else is a bug in riga.
"""

from __future__ import annotations


class RigaError(ValueError):
    """Base class of every error caused by the caller's input."""


class InputError(RigaError):
    """A file, array or setting that riga cannot use (missing, unreadable, wrong shape...)."""


class DegenerateGeometryError(RigaError):
    """Geometry on which the method is undefined (duplicate-only, collinear or planar clouds)."""


class WeightsError(RigaError):
    """A weights file that is missing, corrupt, or does not match the model configuration."""


class DataGenerationError(RigaError, RuntimeError):
    """The virtual scanner found no valid scan for a seed (a boxed-in camera, no pair in
    the overlap range); the trainer skips such a pair deterministically."""


class RunFailed(Exception):
    """A command that ran and could not produce its result (``riga map`` whose registered pairs do
    not connect the scans): one line, exit ``code`` (3), and no output written."""

    def __init__(self, message: str, code: int = 3) -> None:
        super().__init__(message)
        self.code = code


def exit_on_error(main, argv=None) -> int:
    """Run a script's ``main(argv)``; a :class:`RigaError` becomes one line on stderr and
    exit code 2, as on the command line (the scripts under ``scripts/`` and ``benchmarks/``)."""
    import sys

    try:
        return main() if argv is None else main(argv)
    except RigaError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
