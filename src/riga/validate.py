"""Argument checks at the door of the CLI and the Python API.

Each function returns the value in its canonical type or raises
:class:`~riga.errors.InputError` naming the argument, so a bad setting fails
in one line before any work starts (never a NumPy/PyTorch trace after it).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from riga.errors import InputError

__all__ = ["seed", "integer", "real", "flag", "vector3", "output_file", "output_files", "output_dir", "coordinates",
           "torch_device", "stdout", "structured_file", "preset", "instance"]

from riga.argtypes import MAX_COORDINATE, MAX_RESTARTS, SEED_MAX  # noqa: F401 (one definition, the CLI's)

MAX_DEPTH = 64  # nesting of a config, pair list or transform file: riga's own are 4 deep
MAX_TEXT_BYTES = 64 << 20  # a config / pair list / transform file larger than this is not one


def is_int(value: Any) -> bool:
    """An integer (Python or NumPy), and not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def seed(value: Any, name: str = "seed") -> int:
    """An integer seed in [0, 2**32)."""
    if not is_int(value):
        raise InputError(f"{name} must be an integer in [0, 2**32), got {value!r}")
    if not 0 <= int(value) < SEED_MAX:
        raise InputError(f"{name} must be in [0, 2**32) = [0, {SEED_MAX - 1}], got {int(value)}")
    return int(value)


def integer(value: Any, name: str, *, minimum: int | None = None, maximum: int | None = None,
            allow_none: bool = False) -> int | None:
    if value is None and allow_none:
        return None
    if not is_int(value):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if minimum is not None and int(value) < minimum:
        raise InputError(f"{name} must be >= {minimum}, got {int(value)}")
    if maximum is not None and int(value) > maximum:
        raise InputError(f"{name} must be <= {maximum}, got {int(value)}")
    return int(value)


def real(value: Any, name: str, *, minimum: float | None = None, strict: bool = False,
         allow_none: bool = False, maximum: float | None = None) -> float | None:
    """A finite real number, optionally >= (or > with ``strict``) ``minimum`` and <= ``maximum``."""
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{name} must be a finite number, got {v}")
    if minimum is not None and (v <= minimum if strict else v < minimum):
        raise InputError(f"{name} must be {'>' if strict else '>='} {minimum:g}, got {v:g}")
    if maximum is not None and v > maximum:
        raise InputError(f"{name} must be <= {maximum:g}, got {v:g}")
    return v


def flag(value: Any, name: str, *, allow_none: bool = True) -> bool | None:
    """True/False (or None = the preset's choice); strings such as 'no' are refused, not truthy."""
    if value is None and allow_none:
        return None
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be True, False{' or None' if allow_none else ''}, got {value!r}")
    return bool(value)


def vector3(value: Any, name: str, *, allow_none: bool = True) -> np.ndarray | None:
    """A finite (3,) float64 position."""
    if value is None and allow_none:
        return None
    if isinstance(value, (str, bytes)):
        raise InputError(f"{name} must be 3 numbers (x, y, z), got {value!r}")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be 3 numbers (x, y, z), got {value!r}") from None
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise InputError(f"{name} must be 3 finite numbers (x, y, z), got {value!r}")
    return arr


def output_file(path: Any, name: str) -> Path | None:
    """A file path riga can create or replace; checked before the work that fills it.

    A symbolic link is followed; a character device or a FIFO with a reader is written into;
    other special files are refused (:func:`riga.atomic.check_target`)."""
    from riga.atomic import check_target

    if path is None:
        return None
    p = Path(os.fspath(path)).expanduser()
    target, kind = check_target(p, name)
    if kind == "stream":
        if not os.access(target, os.W_OK):
            raise InputError(f"{name}: {p} is not writable")
        return p
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{name}: folder does not exist: {folder}")
    _probe(folder, name)
    if target.exists() and not os.access(target, os.W_OK):
        raise InputError(f"{name}: {p} exists and is not writable")
    return p


def output_files(paths: dict[str, Any]) -> dict[str, Path]:
    """:func:`output_file` of each ``{option: path}`` given, refusing two options on one file."""
    from riga.atomic import check_target

    out: dict[str, Path] = {}
    seen: dict[str, str] = {}
    for name, path in paths.items():
        p = output_file(path, name)
        if p is None:
            continue
        target, kind = check_target(p, name)
        key = str(target.resolve()) if kind == "file" else f"stream:{target}"
        if key in seen and kind == "file":
            raise InputError(f"{seen[key]} and {name} name the same file {p}: one output would overwrite the other")
        seen[key] = name
        out[name] = p
    return out


def _probe(folder: Path, name: str) -> None:
    """Create and remove a file in ``folder``: the only test that also holds for root, read-only
    mounts and pseudo file systems (os.access says yes to root everywhere)."""
    import tempfile

    try:
        fd, tmp = tempfile.mkstemp(prefix=".riga-probe-", dir=folder)
    except OSError as exc:
        raise InputError(f"{name}: cannot write into {folder} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(tmp)


def output_dir(path: Any, name: str) -> Path:
    """A folder riga can create (with parents) or write into."""
    p = Path(os.fspath(path)).expanduser()
    if p.exists() and not p.is_dir():
        raise InputError(f"{name}: {p} exists and is not a folder")
    probe = p
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"{name}: {probe} is not a folder")
    _probe(probe, name)
    return p


def coordinates(points: np.ndarray, name: str) -> None:
    """Refuse finite coordinates too large for the geometry (squared distances overflow)."""
    if len(points):
        big = float(np.abs(points).max())
        if big > MAX_COORDINATE:
            raise InputError(
                f"{name}: coordinates reach {big:.3g}; riga supports magnitudes up to {MAX_COORDINATE:.0e} "
                "(a corrupt file or wrong units?)"
            )


def torch_device(value: Any, name: str = "device"):
    """A torch.device that exists on this machine."""
    import torch

    try:
        dev = torch.device(value)
    except (RuntimeError, TypeError, ValueError):
        raise InputError(f"{name}: unknown device {value!r} (use cpu, cuda or cuda:N)") from None
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            raise InputError(f"{name} {value!r}: no CUDA GPU is available on this machine (use cpu)")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise InputError(f"{name} {value!r}: only {torch.cuda.device_count()} CUDA device(s) here")
    elif dev.type == "mps":
        if not (getattr(torch.backends, "mps", None) and torch.backends.mps.is_available()):
            raise InputError(f"{name} {value!r}: MPS is not available on this machine (use cpu)")
    elif dev.type != "cpu":
        raise InputError(f"{name}: device type {dev.type!r} is not supported (use cpu or cuda)")
    return dev


def stdout(what: str = "the result") -> None:
    """Refuse to start when standard output is closed: the result would go nowhere."""
    out = sys.stdout
    closed = out is None or getattr(out, "closed", False)
    if not closed:
        try:
            fd = out.fileno()
        except (OSError, ValueError, AttributeError):  # an in-memory stream (tests, notebooks)
            return
        try:
            os.fstat(fd)
        except OSError:
            closed = True
    if closed:
        raise InputError(f"standard output is closed: {what} would be lost (redirect it to a file)")


def structured_file(path: Any, name: str, kind: str = "yaml") -> Any:
    """The parsed content of a YAML or JSON file the user names: UTF-8 text of at most
    ``MAX_TEXT_BYTES``, nested at most ``MAX_DEPTH`` deep; anything else an InputError."""
    p = Path(os.fspath(path)).expanduser()
    try:
        size = p.stat().st_size
        if size > MAX_TEXT_BYTES:
            raise InputError(f"{name} {p}: {size} bytes is too large for a {kind.upper()} file "
                             f"(at most {MAX_TEXT_BYTES >> 20} MiB)")
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{name}: cannot read {p} ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{name} {p} is not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r})") from None
    if text.startswith("\ufeff"):
        text = text[1:]
    too_deep = InputError(f"{name} {p} is nested more than {MAX_DEPTH} levels deep")
    if _bracket_depth(text) > MAX_DEPTH:
        raise too_deep
    try:
        if kind == "json":
            import json

            try:
                data = json.loads(text)
            except ValueError as exc:  # json.JSONDecodeError
                raise InputError(f"{name} {p} is not valid JSON: {exc}") from None
        else:
            import yaml

            try:
                data = yaml.safe_load(text)
            except (yaml.YAMLError, ValueError, TypeError, OverflowError) as exc:  # bad timestamps raise ValueError
                raise InputError(f"{name} {p} is not valid YAML: {' '.join(str(exc).split())[:300]}") from None
    except RecursionError:
        raise too_deep from None
    if _depth(data) > MAX_DEPTH:
        raise too_deep
    return data


def _bracket_depth(text: str) -> int:
    """The deepest nesting of [ and { (flow YAML, JSON): refused before a recursive parser sees it."""
    depth = best = 0
    for ch in text:
        if ch in "[{":
            depth += 1
            best = max(best, depth)
        elif ch in "]}":
            depth = max(0, depth - 1)
    return best


def _depth(obj: Any) -> int:
    """Nesting depth of parsed YAML / JSON, without recursion; each container is visited once
    (YAML aliases share them: a "billion laughs" document is a few hundred containers)."""
    best, stack, seen = 0, [(obj, 1)], set()
    while stack:
        o, d = stack.pop()
        if not isinstance(o, (dict, list)) or (id(o), d) in seen:
            continue
        seen.add((id(o), d))
        best = max(best, d)
        if d <= MAX_DEPTH:
            stack.extend((v, d + 1) for v in (o.values() if isinstance(o, dict) else o))
    return best


def preset(value: Any, name: str = "--preset") -> str:
    """A preset name, or a YAML file that is readable UTF-8 and not absurdly nested (the
    config reader, riga.config, then checks its content)."""
    from riga.argtypes import preset_names

    if not isinstance(value, (str, os.PathLike)):
        raise InputError(f"{name} must be a preset name or a YAML path, got {value!r}")
    text = os.fspath(value)
    if text in preset_names() or not Path(text).expanduser().is_file():
        return text
    structured_file(text, name, "yaml")
    return text


def instance(value: Any, cls: type, name: str) -> Any:
    """``value`` if it is a ``cls``, else an InputError naming what was given."""
    if not isinstance(value, cls):
        raise InputError(f"{name} must be a {cls.__name__}, got {type(value).__name__}")
    return value
