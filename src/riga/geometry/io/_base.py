"""What every reader shares: the final checks that turn columns into a
:class:`~riga.geometry.cloud.PointCloud`, array shape checks, Open3D access and
warnings attributed to the caller."""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import warnings
from typing import Any

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud

#: Per-point scalar fields kept as ``extra["intensity"]`` (first match wins).
INTENSITY_NAMES = ("intensity", "scalar_intensity", "reflectance", "remission", "scalar_reflectance")

_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))


def finish(
    label: str,
    xyz: np.ndarray,
    *,
    normals: np.ndarray | None = None,
    colors: np.ndarray | None = None,
    extra: dict | None = None,
    sensor: np.ndarray | None = None,
    warn_normals: bool = True,
) -> PointCloud:
    """Drop non-finite rows, check normals / colours, build the PointCloud.

    xyz (N, 3); normals / colors (N, 3) or None; arrays in ``extra`` with N rows
    are filtered with the points.
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    extra = dict(extra or {})
    n = xyz.shape[0]
    if n == 0:
        raise InputError(f"{label} contains no points")
    finite = np.isfinite(xyz).all(axis=1)
    kept = int(finite.sum())
    if kept == 0:
        raise InputError(f"{label}: all {n} points have non-finite coordinates (NaN or inf); nothing left")
    if kept < n:
        warn(f"{label}: dropped {n - kept} of {n} points with non-finite coordinates")
        xyz = xyz[finite]
        normals = None if normals is None else np.asarray(normals)[finite]
        colors = None if colors is None else np.asarray(colors)[finite]
        for key, value in list(extra.items()):
            if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == n:
                extra[key] = value[finite]

    if normals is not None:
        normals = np.asarray(normals, dtype=np.float64)
        lengths = np.linalg.norm(normals, axis=1) if normals.size else np.zeros(0)
        bad = ~np.isfinite(normals).all(axis=1) | ~np.isfinite(lengths) | (lengths < 1e-12)
        if bad.any():
            if warn_normals:
                warn(
                    f"{label}: ignoring the file's normals: {int(bad.sum())} of {len(normals)} "
                    "are non-finite or zero"
                )
            normals = None
        else:
            off = np.abs(lengths - 1.0) > 1e-9  # rescale only what is not unit already
            if off.any():
                normals = normals.copy()
                normals[off] /= lengths[off, None]

    if colors is not None:
        colors = np.asarray(colors, dtype=np.float64)
        colors = np.clip(colors, 0.0, 1.0) if np.isfinite(colors).all() else None

    try:
        return PointCloud(points=xyz, normals=normals, sensor=sensor, colors=colors, extra=extra)
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from exc


def split_array(arr: Any, label: str, *, allow_wide: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Check an array's dtype and shape; return (xyz (N,3) float64, normals (N,3) or None).

    (N, 3) and (N, 6) are accepted; with ``allow_wide`` any (N, >=6) (normals in
    3:6) too. A structured array with fields x, y, z (and optionally
    normal_x/nx...) is accepted from files.
    """
    arr = np.asarray(arr)
    if arr.dtype.names:
        return _split_structured(arr, label)
    kind = arr.dtype.kind
    if kind == "b":
        raise InputError(f"{label}: expected real numbers, got a boolean array (dtype {arr.dtype})")
    if kind not in "iuf":
        raise InputError(f"{label}: expected real numbers, got dtype {arr.dtype}")
    ok = arr.ndim == 2 and (arr.shape[1] in (3, 6) or (allow_wide and arr.shape[1] >= 6))
    if not ok:
        allowed = "(N, 3) or (N, >=6)" if allow_wide else "(N, 3) or (N, 6)"
        raise InputError(f"{label}: expected an array of shape {allowed} (xyz [+ normals]), got shape {arr.shape}")
    data = arr.astype(np.float64, copy=False)
    normals = data[:, 3:6] if data.shape[1] >= 6 else None
    return data[:, :3], normals


def _split_structured(arr: np.ndarray, label: str) -> tuple[np.ndarray, np.ndarray | None]:
    names = {n.lower(): n for n in arr.dtype.names}
    if arr.ndim != 1 or not all(k in names for k in ("x", "y", "z")):
        raise InputError(
            f"{label}: a structured array needs fields x, y, z and one dimension; "
            f"got fields {arr.dtype.names} and shape {arr.shape}"
        )
    try:
        xyz = np.stack([arr[names[k]].astype(np.float64) for k in ("x", "y", "z")], axis=1)
        normals = None
        for keys in (("nx", "ny", "nz"), ("normal_x", "normal_y", "normal_z")):
            if all(k in names for k in keys):
                normals = np.stack([arr[names[k]].astype(np.float64) for k in keys], axis=1)
                break
    except (TypeError, ValueError) as exc:
        raise InputError(f"{label}: fields x, y, z are not real numbers ({first_line(exc)})") from exc
    return xyz, normals


def open3d():
    try:
        import open3d as o3d
    except ImportError as exc:  # pragma: no cover - open3d is a dependency
        raise InputError("reading this format needs open3d, which is not installed") from exc
    return o3d


class quiet:
    """Silence Open3D's console warnings; riga reports problems itself."""

    def __init__(self, o3d) -> None:
        self._cm = o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error)

    def __enter__(self):
        self._cm.__enter__()
        return self

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc)


def read_head(path, limit: int = 1 << 16) -> bytes:
    with open(path, "rb") as fh:
        return fh.read(limit)


def decode_text(raw: bytes, label: str, what: str = "a text file") -> str:
    """Text of a file: UTF-8 (a byte-order mark dropped, as spreadsheet exports write one)
    or UTF-16 with its mark; anything else is binary data."""
    try:
        if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
            return raw.decode("utf-16")
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"could not read {label}: not {what} (it holds binary data)") from exc


def warn(message: str) -> None:
    """``warnings.warn`` attributed to the first caller outside this package."""
    level, frame = 2, sys._getframe(1)
    while frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == _PACKAGE_DIR:
        frame, level = frame.f_back, level + 1
    warnings.warn(message, UserWarning, stacklevel=level)


def library_error(exc: BaseException) -> bool:
    """Whether a reading library raised ``exc`` for bad data: any Exception, or a Rust panic
    surfaced by pyo3 (lazrs: "capacity overflow"), whose PanicException is a BaseException."""
    return isinstance(exc, Exception) or type(exc).__name__ == "PanicException"


class native_stderr:
    """Hold what native code writes to file descriptor 2 while active, such as the report a
    Rust panic prints before pyo3 turns it into an exception; on exit it is written back,
    unless the block ends in an InputError (the one line riga prints instead).

    Only in a process running one Python thread: fd 2 is the whole process's, and another
    thread's output (a batch's progress) must not be held or lost, nor two holds cross."""

    def __enter__(self):
        self._saved = None
        if threading.active_count() != 1:
            return self
        try:
            sys.stderr.flush()
            self._saved = os.dup(2)
        except (OSError, AttributeError, ValueError):
            self._saved = None  # no usable stderr: nothing to hold
            return self
        try:
            self._held = tempfile.TemporaryFile()
        except OSError:
            os.close(self._saved)
            self._saved = None
            return self
        os.dup2(self._held.fileno(), 2)
        return self

    def __exit__(self, exc_type, exc, tb):
        if self._saved is None:
            return False
        try:
            sys.stderr.flush()
        except (OSError, ValueError):
            pass
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._held.seek(0)
        text = self._held.read()
        self._held.close()
        if text and not isinstance(exc, InputError):
            os.write(2, text)
        return False


def first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
