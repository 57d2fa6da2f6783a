"""Outputs as a transaction: staged in temporary files, committed together, never half there.

>>> with atomic_path("out/T.txt") as tmp:      # any writer that takes a path
...     np.savetxt(tmp, T)
>>> with atomic_open("out/result.json", "w") as fh:
...     json.dump(result, fh)

Each write goes to a temporary file beside its target and is renamed onto it once whole
(``os.replace``, atomic on POSIX): a reader sees the old file or the whole new one.

Inside :func:`transaction` (every ``riga`` command but ``train`` runs in one) the renames
wait for :meth:`Transaction.commit` at the end of the run, so a run that fails, or is
stopped, leaves no output of its own: :meth:`Transaction.rollback` removes the staged
files and the folders the run created. Every temporary file is recorded *before* it is
created, so :func:`discard_all` (the signal handler's last act, :mod:`riga.interrupts`)
can remove them all without unwinding the program.

Targets that are not regular files are never replaced: a symbolic link is followed (the
file it points at is written, as a shell's ``>`` does), a character device (``/dev/null``)
or a FIFO with a reader is written into at commit, and block devices, sockets and FIFOs
without a reader are refused (:func:`check_target`; the FIFO when it is committed).
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from pathlib import Path
from typing import IO, Callable, Iterator

from riga.errors import InputError

__all__ = ["atomic_path", "atomic_open", "atomic_write_bytes", "atomic_write_text", "transaction",
           "make_dirs", "check_target", "discard_all", "committing", "Transaction"]

_UMASK = os.umask(0)
os.umask(_UMASK)

_LIVE: dict[str, None] = {}  # temporary files that exist (or are about to): removed if the run stops
_MADE: list[Path] = []  # folders this process created for its outputs (make_dirs), oldest first
_STATE: dict = {"tx": None, "committing": False}
AFTER_COMMIT: list[Callable[[], None]] = []  # run once a commit is over (riga.interrupts: a signal it deferred)


def committing() -> bool:
    """True while a commit renames its files: a signal then waits for the commit's end."""
    return bool(_STATE["committing"])


def check_target(path: str | os.PathLike, name: str = "output") -> tuple[Path, str]:
    """``(path to write, kind)`` for an output path, kind ``file`` (a regular file, or none yet)
    or ``stream`` (a character device or a FIFO: written into, never replaced).

    A symbolic link resolves to the file it points at (a dangling link to the file it names).
    Raises InputError for a link loop, a block device or a socket. A FIFO that no process reads
    is refused when the output is committed (opened without blocking: riga never waits on one).
    """
    p = Path(os.fspath(path)).expanduser()
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputError(f"{name}: {p} is a symbolic link loop") from None
        if exc.errno == errno.ENOTDIR:
            raise InputError(f"{name}: {p}: a part of the path is a file, not a folder") from None
        raise InputError(f"{name}: {p}: {exc.strerror or exc}") from None
    real = Path(os.path.realpath(p)) if p.is_symlink() or st is not None else p
    if st is None:
        return real, "file"
    mode = st.st_mode
    if stat.S_ISREG(mode):
        return real, "file"
    if stat.S_ISDIR(mode):
        raise InputError(f"{name}: {p} is a directory, not a file")
    if stat.S_ISCHR(mode):
        return real, "stream"
    if stat.S_ISFIFO(mode):  # not opened here: opening and closing it would end its reader's input
        return real, "stream"
    what = "a block device" if stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode) else "a special file"
    raise InputError(f"{name}: {p} is {what}; riga writes regular files, character devices and FIFOs")


def _new_temp(folder: Path, target_name: str, suffix: str, folder_kind: bool = False) -> Path:
    """Create an empty temporary file (or, ``folder_kind``, folder) beside the target, recorded in
    _LIVE before it exists."""
    what = "folder" if folder_kind else "file"
    for _ in range(100):
        tmp = folder / f".{target_name}.{os.urandom(4).hex()}.tmp{'dir' if folder_kind else suffix}"
        _LIVE[str(tmp)] = None
        try:
            if folder_kind:
                os.mkdir(tmp, 0o700)
            else:
                os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        except FileExistsError:
            _LIVE.pop(str(tmp), None)
            continue
        except BaseException:
            _LIVE.pop(str(tmp), None)
            raise
        return tmp
    raise OSError(f"cannot create a temporary {what} in {folder}")


def _entry(tmp: Path) -> Path:
    """The recorded temporary of a staged file: the file, or the temporary folder it lies in."""
    return tmp.parent if str(tmp.parent) in _LIVE else tmp


def _forget(tmp: Path) -> None:
    entry = _entry(tmp)
    if entry != tmp or (tmp.is_dir() and not tmp.is_symlink()):  # a temporary folder (keep_name)
        import shutil

        shutil.rmtree(entry, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            tmp.unlink()
        for sibling in _siblings(tmp):  # a writer's own temporaries beside the one it was given
            with contextlib.suppress(OSError):
                sibling.unlink()
    _LIVE.pop(str(entry), None)


def _siblings(tmp: Path) -> list[Path]:
    try:
        with os.scandir(tmp.parent) as it:
            return [tmp.parent / e.name for e in it if e.name.startswith(f".{tmp.name}.")]
    except OSError:
        return []


def _commit_file(tmp: Path, target: Path) -> None:
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)  # an existing file keeps its permissions
    except OSError:
        mode = 0o666 & ~_UMASK
    os.chmod(tmp, mode)
    os.replace(tmp, target)
    entry = _entry(tmp)
    if entry != tmp:
        _forget(tmp)  # the emptied temporary folder, and what the writer left in it
    _LIVE.pop(str(entry), None)


def _commit_stream(tmp: Path, target: Path) -> None:
    """Copy the staged bytes into a device or FIFO (as ``cat tmp > target``), then drop tmp."""
    import fcntl  # POSIX: devices and FIFOs are written into only there

    try:
        fd = os.open(target, os.O_WRONLY | os.O_NONBLOCK)
    except OSError as exc:
        if exc.errno == errno.ENXIO:
            raise InputError(f"{target} is a FIFO that no process reads (riga does not wait for one)") from None
        raise
    try:
        flags = fcntl.fcntl(fd, fcntl.F_GETFL)
        fcntl.fcntl(fd, fcntl.F_SETFL, flags & ~os.O_NONBLOCK)
        with open(tmp, "rb") as src:
            while chunk := src.read(1 << 20):
                view = memoryview(chunk)
                while view:
                    view = view[os.write(fd, view):]
    finally:
        os.close(fd)
    _forget(tmp)


class Transaction:
    """The outputs of one run: staged by :func:`atomic_path`, renamed together by :meth:`commit`."""

    def __init__(self) -> None:
        self.staged: dict[Path, tuple[Path, str]] = {}  # target -> (temporary file, kind)
        self.made: list[Path] = []
        self.done = False

    def stage(self, tmp: Path, target: Path, kind: str) -> None:
        old = self.staged.pop(target, None)
        if old is not None:  # written twice in one run: the later write wins
            _forget(old[0])
        self.staged[target] = (tmp, kind)

    def commit(self) -> None:
        """Write every staged output. Streams first (they can fail: a full device), then the
        renames; a signal during the commit waits for its end (:func:`committing`)."""
        _STATE["committing"] = True
        try:
            order = sorted(self.staged.items(), key=lambda kv: kv[1][1] != "stream")
            for target, (tmp, kind) in order:
                (_commit_stream if kind == "stream" else _commit_file)(tmp, target)
                del self.staged[target]
            self.done = True
        finally:
            _STATE["committing"] = False
            for hook in list(AFTER_COMMIT):
                hook()

    def rollback(self) -> None:
        """Remove every staged file and the folders this run created (those left empty)."""
        for tmp, _kind in self.staged.values():
            _forget(tmp)
        self.staged.clear()
        for d in reversed(self.made):
            with contextlib.suppress(OSError):
                d.rmdir()
            with contextlib.suppress(ValueError):
                _MADE.remove(d)
        self.made.clear()


@contextlib.contextmanager
def transaction() -> Iterator[Transaction]:
    """Stage every atomic write until ``tx.commit()``; leaving the block without it rolls back."""
    if _STATE["tx"] is not None:
        raise RuntimeError("a riga output transaction is already open")
    tx = Transaction()
    _STATE["tx"] = tx
    try:
        yield tx
    finally:
        _STATE["tx"] = None
        if not tx.done:
            tx.rollback()


def make_dirs(path: str | os.PathLike) -> Path:
    """``mkdir -p path``; the folders it creates are removed again if the run rolls back or stops."""
    p = Path(os.fspath(path)).expanduser()
    missing = []
    q = p
    while not q.exists() and not q.is_symlink():
        missing.append(q)
        if q.parent == q:
            break
        q = q.parent
    for d in reversed(missing):
        try:
            d.mkdir()
        except FileExistsError:
            continue
        _MADE.append(d)
        tx = _STATE["tx"]
        if tx is not None:
            tx.made.append(d)
    if not p.is_dir():
        raise InputError(f"{p} exists and is not a folder")
    return p


def discard_all() -> None:
    """Remove every temporary file of this process and the folders its outputs created, as far as
    they are empty. For a signal handler: no exception, no unwinding, no lock."""
    for tmp in list(_LIVE):
        _forget(Path(tmp))
    tx = _STATE["tx"]
    if tx is not None:
        tx.staged.clear()
    for d in reversed(list(_MADE)):
        with contextlib.suppress(OSError):
            d.rmdir()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, keep_name: bool = False) -> Iterator[Path]:
    """Yield a temporary path with ``path``'s suffix; once the block ends without error it becomes
    ``path`` (now, or at the commit of the open :func:`transaction`); on an exception it is removed.

    ``keep_name``: the temporary path has ``path``'s own name, in a temporary folder beside it
    (for writers that read the name: a page title from the file's stem).
    ``path`` is resolved by :func:`check_target` (links followed, devices written into)."""
    target, kind = check_target(path)
    if kind == "stream":
        folder = Path(tempfile.gettempdir())
    else:
        folder = target.parent if str(target.parent) else Path(".")
    if keep_name:
        tmp = _new_temp(folder, target.name, "", folder_kind=True) / target.name
    else:
        tmp = _new_temp(folder, target.name, target.suffix)
    try:
        yield tmp
        if not tmp.exists():  # the writer wrote nothing (or to another name)
            raise OSError(f"nothing was written to {target}")
        tx = _STATE["tx"]
        if tx is not None:
            tx.stage(tmp, target, kind)
        else:
            (_commit_stream if kind == "stream" else _commit_file)(tmp, target)
    except BaseException:
        _forget(tmp)
        raise


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kwargs) -> Iterator[IO]:
    """``open(path, mode)`` whose file appears under ``path`` only once closed without error."""
    if not any(m in mode for m in "wx"):
        raise ValueError(f"atomic_open writes; mode {mode!r} has no 'w'")
    with atomic_path(path) as tmp, open(tmp, mode.replace("x", "w"), **kwargs) as fh:
        yield fh


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return Path(path)
