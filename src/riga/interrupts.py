"""One signal policy for every ``riga`` command.

SIGINT, SIGTERM and SIGHUP stop a command with exit code 128 + the signal's number
(SIGINT 130, SIGHUP 129, SIGTERM 143) and one line on stderr; a signal riga was started
with ignored (``nohup``, a background job's SIGINT) stays ignored. The handler never raises
into the program: unwinding the main thread while C threads (SciPy's KD-tree workers,
OpenMP, torch's pool) still read its arrays crashed ``riga batch`` with a segfault. It
removes the run's temporary files and new folders (:func:`riga.atomic.discard_all`) and
ends the process with ``os._exit``, so no output of the interrupted run is left and no
interpreter teardown runs beside those threads. A signal that arrives while outputs are
being committed waits for the commit to end (all of them are there, then it exits).

Commands with work worth keeping (``riga batch``, ``riga map``) call :func:`graceful`:
the first signal is only noted (:func:`requested`), they stop at their next safe point
(after the pair in hand is stored) and exit with :func:`exit_code`; a second signal
stops at once.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from typing import Iterator

from riga import atomic

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_STATE: dict = {"graceful": 0, "requested": None, "deferred": None, "installed": False}


def exit_code(signum: int) -> int:
    return 128 + int(signum)


def message(signum: int) -> str:
    if signum == signal.SIGINT:
        return "riga: interrupted"
    return f"riga: stopped by {signal.Signals(signum).name}"


def stop_now(signum: int) -> None:
    """Remove this run's temporary files and new folders, print one line, exit 128 + signum."""
    try:
        atomic.discard_all()
    finally:
        with contextlib.suppress(OSError):
            os.write(2, (message(signum) + "\n").encode())
        os._exit(exit_code(signum))


def _install(signum: int, handler) -> None:
    """Handle ``signum``, unless it is ignored: ``nohup riga ...`` (SIGHUP) and a shell's
    background job (SIGINT) ask riga to carry on, and it does."""
    if signal.getsignal(signum) is not signal.SIG_IGN:
        signal.signal(signum, handler)


def _handler(signum, frame) -> None:
    if atomic.committing():  # the outputs are being renamed: let the commit end, then stop
        _STATE["deferred"] = signum
        return
    if _STATE["graceful"] and _STATE["requested"] is None:
        _STATE["requested"] = signum
        return
    stop_now(signum)


def _after_commit() -> None:
    signum = _STATE["deferred"]
    if signum is not None:
        stop_now(signum)


def install() -> bool:
    """Install the policy for SIGINT, SIGTERM and SIGHUP (main thread only; False elsewhere)."""
    if threading.current_thread() is not threading.main_thread():
        return False
    for s in SIGNALS:
        _install(s, _handler)
    if _after_commit not in atomic.AFTER_COMMIT:
        atomic.AFTER_COMMIT.append(_after_commit)
    _STATE.update(installed=True, requested=None, deferred=None, graceful=0)
    return True


def _train_handler(signum, frame) -> None:
    # riga train stops after the step in hand and writes a checkpoint when its own SIGTERM handler
    # (riga.training.trainer) has run; before the trainer installs it there is nothing to keep
    other = signal.getsignal(signal.SIGTERM)
    if callable(other) and other is not _train_handler:
        _STATE["requested"] = signum
        other(signal.SIGTERM, frame)
        return
    stop_now(signum)


def install_for_train() -> bool:
    """``riga train``: SIGINT and SIGHUP go to the trainer's SIGTERM handler once it has one (it
    stops after the step in hand and writes a checkpoint), else stop at once; the exit code is
    still 128 + the signal. Never a KeyboardInterrupt: raised inside an import (Open3D's) it
    broke the import with a traceback."""
    if threading.current_thread() is not threading.main_thread():
        return False
    for s in SIGNALS:
        _install(s, _train_handler)
    _STATE.update(installed=True, requested=None, deferred=None, graceful=0)
    return True


def installed() -> bool:
    return bool(_STATE["installed"])


def requested() -> int | None:
    """The signal a graceful command was asked to stop by, or None."""
    return _STATE["requested"]


class Stopped(BaseException):
    """A graceful command stops at a safe point (:func:`checkpoint`). A BaseException, so the
    per-pair ``except Exception`` that records failures does not swallow it."""

    def __init__(self, signum: int) -> None:
        super().__init__(message(signum))
        self.signum = signum


@contextlib.contextmanager
def graceful() -> Iterator[None]:
    """Within the block the first signal is noted, not acted on: call :func:`checkpoint` often."""
    _STATE["graceful"] += 1
    try:
        yield
    finally:
        _STATE["graceful"] -= 1


def checkpoint() -> None:
    """Raise :class:`Stopped` if a signal asked this command to stop."""
    signum = _STATE["requested"]
    if signum is not None:
        raise Stopped(signum)


def clear() -> None:
    _STATE.update(requested=None, deferred=None, graceful=0)
