"""Reading and writing point clouds.

:func:`load_cloud` turns a file, an array or an Open3D cloud into a
:class:`~riga.geometry.cloud.PointCloud`; :func:`save_cloud` writes one back.
Every problem with the input raises :class:`~riga.errors.InputError` with a
one-line message that names the file (or ``name``) and the problem.

Formats read (extension, case-insensitive):

=========================  ===================================================
``.ply``, ``.pcd``          riga's validating readers (:mod:`riga.geometry.ply`
                            on ``plyfile``, :mod:`riga.geometry.pcd`: ascii,
                            binary, binary_compressed). The header must account
                            for exactly the data: a truncated, padded or
                            malformed file is refused, never zero-filled.
                            Colours carried, normals read when present,
                            intensity kept in ``extra`` when the file has an
                            intensity field. A PLY mesh gives its vertices.
``.xyz``                    text, ``x y z`` per line, further columns ignored.
``.xyzn``                   text, ``x y z nx ny nz`` per line.
``.pts``                    text columns ``x y z ...``; an optional first line
                            holding a single integer (the point count) is
                            skipped.
``.npy``                    ``np.load(allow_pickle=False)``: (N, 3), or (N, >=6)
                            with normals in columns 3:6, or a structured array
                            with fields ``x``, ``y``, ``z``.
``.pth``                    3DMatch fragments: a ``torch.save`` (legacy or zip
                            format) of an (N, 3) NumPy array or a torch tensor.
                            Loaded with ``torch.load(weights_only=True)`` and
                            only NumPy's array-reconstruction globals allowed,
                            so no arbitrary object is ever unpickled.
``.bin``                    KITTI velodyne: float32 records ``x y z
                            reflectance``; reflectance in ``extra["intensity"]``.
``.obj``, ``.stl``          meshes read with Open3D, ``.off`` with riga's own
                            parser (it accepts ModelNet's ``OFF1892 3780 0``
                            glued header). ``mesh_samples`` points are sampled
                            uniformly on the surface (seeded, in NumPy); their
                            normals are the face normals. A mesh without faces
                            gives its vertices.
=========================  ===================================================

Text formats accept comma or whitespace separators and ``#`` comment lines.
Rows with a non-finite coordinate are dropped with a warning; normals that are
non-finite or zero are discarded (with a warning) as a whole.

Formats written by :func:`save_cloud`: ``.ply`` and ``.pcd`` (Open3D, binary),
``.xyz`` (text) and ``.npy``.
"""

from __future__ import annotations

import io as _io
import os
import re
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.sampling import sample_triangles

__all__ = ["SUPPORTED_EXTENSIONS", "SAVE_EXTENSIONS", "load_cloud", "save_cloud", "read_mesh"]

#: Extensions :func:`load_cloud` reads (lower case, with the dot).
SUPPORTED_EXTENSIONS: tuple[str, ...] = (
    ".ply",
    ".pcd",
    ".xyz",
    ".xyzn",
    ".pts",
    ".npy",
    ".pth",
    ".bin",
    ".obj",
    ".off",
    ".stl",
)

#: Extensions :func:`save_cloud` writes.
SAVE_EXTENSIONS: tuple[str, ...] = (".ply", ".pcd", ".xyz", ".npy")

_MESH_EXTENSIONS = (".obj", ".off", ".stl")
_INTENSITY_NAMES = ("intensity", "scalar_intensity", "reflectance", "remission", "scalar_reflectance")


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------


def load_cloud(
    source: Any,
    *,
    use_file_normals: bool = False,
    mesh_samples: int = 20000,
    seed: int = 0,
    name: str | None = None,
) -> PointCloud:
    """Load a point cloud from a file, an array or an existing cloud.

    Args:
        source: one of
            - a path (``str`` or ``os.PathLike``) with an extension in
              :data:`SUPPORTED_EXTENSIONS` (see the module docstring);
            - a NumPy array of shape (N, 3) (xyz) or (N, 6) (xyz + normals), real
              numbers (integers are converted to float64);
            - an ``open3d.geometry.PointCloud`` (points, colours, normals);
            - a :class:`PointCloud`, returned after the same finite check (its
              normals are kept regardless of ``use_file_normals``).
        use_file_normals: keep normals found in the source (file columns, file
            fields, array columns 3:6, mesh face normals). When False the
            returned cloud has ``normals=None`` and riga estimates them itself.
        mesh_samples: number of points sampled on a mesh surface (> 0).
        seed: seed of the mesh surface sampling; the same seed gives the same
            points.
        name: how messages refer to the source (default: the path, or "array").

    Returns:
        A :class:`PointCloud` with (N, 3) float64 ``points``, N >= 1, all finite.
        ``extra`` holds ``"name"`` and, for KITTI ``.bin`` and PLY/PCD files
        with an intensity field, ``"intensity"`` as an (N,) float64 array.

    Raises:
        InputError: missing / unreadable / corrupt / empty file, unknown
            extension, wrong array shape or dtype, nothing finite left, or a
            ``.pth`` file that holds anything but an array.
    """
    if isinstance(mesh_samples, bool) or not isinstance(mesh_samples, (int, np.integer)) or mesh_samples < 1:
        raise InputError(f"mesh_samples must be a positive integer, got {mesh_samples!r}")

    if isinstance(source, PointCloud):
        label = name or "point cloud"
        return _finish(
            label,
            source.points,
            normals=source.normals,
            colors=source.colors,
            extra=dict(source.extra),
            sensor=source.sensor,
            warn_normals=True,
        )

    if isinstance(source, np.ndarray):
        label = name or "array"
        xyz, normals = _split_array(source, label, allow_wide=False)
        return _finish(label, xyz, normals=normals if use_file_normals else None, extra={"name": label})

    if _is_open3d_cloud(source):
        label = name or "open3d point cloud"
        return _from_open3d(source, label, use_file_normals, extra={"name": label})

    if isinstance(source, (str, os.PathLike)):
        return _load_path(Path(os.fspath(source)).expanduser(), use_file_normals, int(mesh_samples), seed, name)

    raise InputError(
        f"cannot load a point cloud from a {type(source).__name__}: "
        "expected a file path, a NumPy array, an open3d PointCloud or a riga PointCloud"
    )


def save_cloud(path: str | os.PathLike, cloud: PointCloud) -> Path:
    """Write ``cloud`` to ``path``; the format follows the extension.

    ``.ply`` (binary, float64) and ``.pcd`` (binary, float32) are written by
    Open3D with normals and colours when the cloud has them; ``.xyz`` is text
    ``x y z`` with 17 significant digits; ``.npy`` holds an (N, 3) float64
    array, or (N, 6) with the normals in columns 3:6 when the cloud has normals.

    Args:
        path: output file; its folder must exist.
        cloud: the cloud to write (N >= 1 points).

    Returns:
        The path written.

    Raises:
        InputError: unknown extension, missing folder, empty cloud, or a write
            that failed.
    """
    p = Path(os.fspath(path)).expanduser()
    ext = p.suffix.lower()
    if ext not in SAVE_EXTENSIONS:
        raise InputError(
            f"cannot save {p}: unknown extension {p.suffix or '(none)'!r}; "
            f"supported: {', '.join(SAVE_EXTENSIONS)}"
        )
    if not isinstance(cloud, PointCloud):
        raise InputError(f"cannot save {p}: expected a PointCloud, got {type(cloud).__name__}")
    if len(cloud) == 0:
        raise InputError(f"cannot save {p}: the cloud contains no points")
    if not p.parent.is_dir():
        raise InputError(f"cannot save {p}: folder {p.parent} does not exist")
    if p.is_dir():
        raise InputError(f"cannot save {p}: it is a directory")
    from riga.atomic import atomic_path

    try:
        with atomic_path(p) as tmp:  # a crash never leaves half a cloud under p
            _write_cloud(tmp, ext, cloud, p)
    except InputError:
        raise
    except OSError as exc:
        raise InputError(f"cannot save {p}: {exc.strerror or exc}") from exc
    return p


def _write_cloud(p: Path, ext: str, cloud: PointCloud, target: Path) -> None:
    if ext in (".ply", ".pcd"):
        o3d = _open3d()
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.points))
        if cloud.normals is not None:
            pc.normals = o3d.utility.Vector3dVector(cloud.normals)
        if cloud.colors is not None:
            pc.colors = o3d.utility.Vector3dVector(np.clip(cloud.colors, 0.0, 1.0))
        with _quiet(o3d):
            ok = o3d.io.write_point_cloud(str(p), pc, write_ascii=False, compressed=False)
        if not ok:
            raise InputError(f"cannot save {target}: Open3D could not write the file")
    elif ext == ".xyz":
        np.savetxt(p, cloud.points, fmt="%.17g")
    else:  # .npy
        data = cloud.points if cloud.normals is None else np.hstack([cloud.points, cloud.normals])
        with open(p, "wb") as fh:  # a plain handle: np.save would append .npy to odd names
            np.save(fh, np.ascontiguousarray(data, dtype=np.float64), allow_pickle=False)


# --------------------------------------------------------------------------------------
# dispatch on a path
# --------------------------------------------------------------------------------------


def _load_path(path: Path, use_file_normals: bool, mesh_samples: int, seed: int, name: str | None) -> PointCloud:
    label = f"{name} ({path})" if name else str(path)
    if not path.exists():
        if path.is_symlink():
            try:
                path.resolve(strict=True)
            except RuntimeError:
                raise InputError(f"{label}: symbolic link loop (the link points back to itself)") from None
            except OSError:
                raise InputError(f"{label}: broken symbolic link (its target {os.readlink(path)!r} does not exist)") from None
            except Exception:
                pass
        raise InputError(f"file not found: {path}")
    if path.is_dir():
        raise InputError(f"{label} is a directory, not a point cloud file")
    ext = path.suffix.lower()
    if ext not in SUPPORTED_EXTENSIONS:
        raise InputError(
            f"{label}: unknown extension {path.suffix or '(none)'!r}; "
            f"supported: {', '.join(SUPPORTED_EXTENSIONS)}"
        )
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise InputError(f"could not read {label}: {exc.strerror or exc}") from exc
    if size == 0:
        raise InputError(f"{label} is empty (0 bytes): it contains no points")
    if not os.access(path, os.R_OK):
        raise InputError(f"could not read {label}: permission denied")

    extra: dict = {"name": label}
    try:
        if ext in (".ply", ".pcd"):
            return _load_ply_pcd(path, ext, label, use_file_normals, extra)
        if ext in (".xyz", ".xyzn", ".pts"):
            table = _read_text_table(path, label, skip_count_header=(ext == ".pts"))
            need = 6 if ext == ".xyzn" else 3
            if table.shape[1] < need:
                what = "x y z nx ny nz" if need == 6 else "x y z"
                raise InputError(f"{label}: expected at least {need} columns ({what}), found {table.shape[1]}")
            normals = table[:, 3:6] if ext == ".xyzn" and use_file_normals else None
            return _finish(label, table[:, :3], normals=normals, extra=extra)
        if ext == ".npy":
            arr = _read_npy(path, label)
            xyz, normals = _split_array(arr, label, allow_wide=True)
            return _finish(label, xyz, normals=normals if use_file_normals else None, extra=extra)
        if ext == ".pth":
            arr = _read_pth(path, label)
            xyz, normals = _split_array(arr, label, allow_wide=True)
            return _finish(label, xyz, normals=normals if use_file_normals else None, extra=extra)
        if ext == ".bin":
            xyz, intensity = _read_kitti_bin(path, label, size)
            extra["intensity"] = intensity
            return _finish(label, xyz, extra=extra)
        # meshes
        vertices, triangles, vnormals = _read_mesh(path, ext, label)
        return _mesh_to_cloud(label, vertices, triangles, vnormals, use_file_normals, mesh_samples, seed, extra)
    except InputError:
        raise
    except (OSError, MemoryError) as exc:
        raise InputError(f"could not read {label}: {getattr(exc, 'strerror', None) or exc}") from exc
    except Exception as exc:  # numpy / open3d / torch internals: never leak a deep trace
        raise InputError(f"could not read {label}: {type(exc).__name__}: {_first_line(exc)}") from exc


# --------------------------------------------------------------------------------------
# final assembly and checks
# --------------------------------------------------------------------------------------


def _finish(
    label: str,
    xyz: np.ndarray,
    *,
    normals: np.ndarray | None = None,
    colors: np.ndarray | None = None,
    extra: dict | None = None,
    sensor: np.ndarray | None = None,
    warn_normals: bool = True,
) -> PointCloud:
    """Drop non-finite rows, check normals / colours, build the PointCloud."""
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
        _warn(f"{label}: dropped {n - kept} of {n} points with non-finite coordinates")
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
                _warn(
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


def _split_array(arr: Any, label: str, *, allow_wide: bool) -> tuple[np.ndarray, np.ndarray | None]:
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
        raise InputError(f"{label}: fields x, y, z are not real numbers ({_first_line(exc)})") from exc
    return xyz, normals


# --------------------------------------------------------------------------------------
# Open3D (PLY / PCD / in-memory clouds)
# --------------------------------------------------------------------------------------


def _open3d():
    try:
        import open3d as o3d
    except ImportError as exc:  # pragma: no cover - open3d is a dependency
        raise InputError("reading this format needs open3d, which is not installed") from exc
    return o3d


class _quiet:
    """Silence Open3D's console warnings; riga reports problems itself."""

    def __init__(self, o3d) -> None:
        self._cm = o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error)

    def __enter__(self):
        self._cm.__enter__()
        return self

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc)


def _is_open3d_cloud(obj: Any) -> bool:
    mod = type(obj).__module__ or ""
    if not mod.startswith("open3d"):
        return False
    o3d = _open3d()
    return isinstance(obj, o3d.geometry.PointCloud)


def _from_open3d(pc, label: str, use_file_normals: bool, extra: dict) -> PointCloud:
    xyz = np.asarray(pc.points, dtype=np.float64).copy()
    normals = np.asarray(pc.normals, dtype=np.float64).copy() if use_file_normals and pc.has_normals() else None
    colors = np.asarray(pc.colors, dtype=np.float64).copy() if pc.has_colors() else None
    if normals is not None and normals.shape != xyz.shape:
        normals = None
    if colors is not None and colors.shape != xyz.shape:
        colors = None
    return _finish(label, xyz, normals=normals, colors=colors, extra=extra)


def _load_ply_pcd(path: Path, ext: str, label: str, use_file_normals: bool, extra: dict) -> PointCloud:
    """PLY through :mod:`riga.geometry.ply`, PCD through :mod:`riga.geometry.pcd`: both validate
    the header against the payload, so Open3D's unchecked readers never see a hostile file."""
    if ext == ".ply":
        from riga.geometry.ply import read_ply

        v = read_ply(path, label)
        xyz, normals, colors, fields = v.points, v.normals, v.colors, v.fields
    else:
        from riga.geometry.pcd import read_pcd

        header, rec = read_pcd(path.read_bytes(), label)
        xyz, normals, colors, fields = _pcd_columns(header, rec, label)
    if len(xyz) == 0:
        raise InputError(f"{label} contains no points (its header declares 0)")
    intensity = next((fields[k] for k in _INTENSITY_NAMES if k in fields), None)
    if intensity is not None:
        extra["intensity"] = intensity
    if normals is not None and not use_file_normals:
        normals = None
    return _finish(label, xyz, normals=normals, colors=colors, extra=extra)


def _pcd_columns(header, rec: np.ndarray, label: str):
    """(xyz, normals, colors, scalar fields) of PCD records."""
    names = {n.lower(): n for n in rec.dtype.names}
    if not all(k in names for k in "xyz"):
        raise InputError(f"could not read {label}: PCD fields need x, y, z (have {', '.join(header.fields)[:60]})")

    def col(k):
        return np.asarray(rec[names[k]], dtype=np.float64).reshape(len(rec), -1)[:, 0]

    xyz = np.stack([col(k) for k in "xyz"], axis=1)
    normals = None
    for keys in (("normal_x", "normal_y", "normal_z"), ("nx", "ny", "nz")):
        if all(k in names for k in keys):
            normals = np.stack([col(k) for k in keys], axis=1)
            break
    colors = None
    for key in ("rgb", "rgba"):
        if key in names and rec[names[key]].dtype.itemsize == 4 and rec[names[key]].ndim == 1:
            packed = np.ascontiguousarray(rec[names[key]]).view("<u4")
            colors = np.stack([(packed >> s) & 255 for s in (16, 8, 0)], axis=1).astype(np.float64) / 255.0
            break
    fields = {k: col(k) for k in names if rec[names[k]].dtype.kind in "iuf" and rec[names[k]].ndim == 1}
    return xyz, normals, colors, fields


# --------------------------------------------------------------------------------------
# text, npy, pth, KITTI bin
# --------------------------------------------------------------------------------------


def _read_text_table(path: Path, label: str, *, skip_count_header: bool) -> np.ndarray:
    """Numeric columns of a text file: comma or whitespace separated, '#' comments."""
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"could not read {label}: not a text file (it holds binary data)") from exc
    lines = [ln for ln in text.replace(",", " ").splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if skip_count_header and lines:
        first = lines[0].split()
        if len(first) == 1 and re.fullmatch(r"[+]?\d+", first[0]):
            lines = lines[1:]
    if not lines:
        raise InputError(f"{label} contains no points")
    ncols = min(len(ln.split()) for ln in lines)  # rows may carry extra columns
    if ncols < 3:
        raise InputError(f"{label}: expected at least 3 columns (x y z), found a row with {ncols}")
    use = min(ncols, 6)
    try:
        table = np.loadtxt(_io.StringIO("\n".join(lines)), dtype=np.float64, usecols=range(use), ndmin=2)
    except ValueError as exc:
        raise InputError(f"could not read {label}: not numeric columns ({_first_line(exc)})") from exc
    return table


def _read_head(path: Path, limit: int = 1 << 16) -> bytes:
    with open(path, "rb") as fh:
        return fh.read(limit)


def _read_npy(path: Path, label: str) -> np.ndarray:
    magic = _read_head(path, 6)
    if magic.startswith(b"PK\x03\x04"):
        raise InputError(f"could not read {label}: expected one array (.npy), found an .npz archive")
    if magic != b"\x93NUMPY":
        raise InputError(f"could not read {label}: not a .npy file (no NumPy header)")
    try:
        arr = np.load(path, allow_pickle=False)
    except ValueError as exc:
        msg = _first_line(exc)
        if "pickle" in msg.lower():
            raise InputError(f"could not read {label}: it holds pickled Python objects, which riga does not load") from exc
        raise InputError(f"could not read {label}: not a valid .npy file ({msg})") from exc
    except (OSError, EOFError) as exc:
        raise InputError(f"could not read {label}: not a valid .npy file ({_first_line(exc)})") from exc
    if not isinstance(arr, np.ndarray):
        close = getattr(arr, "close", None)
        if close is not None:
            close()
        raise InputError(f"could not read {label}: expected one array (.npy), found an .npz archive")
    return arr


def _numpy_safe_globals() -> list:
    """The only globals a .pth point array may refer to: NumPy's array rebuilders.

    ``torch.load(weights_only=True)`` refuses every other global, so a file that
    names any other class or function (an exploit, a custom object) fails to load.
    """
    try:
        from numpy._core import multiarray as _ma  # NumPy >= 2
    except ImportError:  # pragma: no cover - NumPy 1.x
        from numpy.core import multiarray as _ma  # type: ignore[no-redef]
    allowed: list = [
        (_ma._reconstruct, "numpy.core.multiarray._reconstruct"),
        (_ma._reconstruct, "numpy._core.multiarray._reconstruct"),
        np.ndarray,
        np.dtype,
    ]
    dtypes = getattr(np, "dtypes", None)
    if dtypes is not None:
        for cls in (
            "Float16DType", "Float32DType", "Float64DType",
            "Int8DType", "Int16DType", "Int32DType", "Int64DType",
            "UInt8DType", "UInt16DType", "UInt32DType", "UInt64DType",
        ):  # fmt: skip
            obj = getattr(dtypes, cls, None)
            if obj is not None:
                allowed.append(obj)
    return allowed


def _read_pth(path: Path, label: str) -> np.ndarray:
    """A torch-saved array, loaded without arbitrary unpickling."""
    try:
        import torch
    except ImportError as exc:  # pragma: no cover - torch is a dependency
        raise InputError(f"reading {label} needs torch, which is not installed") from exc
    try:
        with torch.serialization.safe_globals(_numpy_safe_globals()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            payload = torch.load(str(path), weights_only=True, map_location="cpu")
    except Exception as exc:
        msg = str(exc)
        m = re.search(r"Unsupported global: GLOBAL (\S+)", msg) or re.search(r"but got (<class '[^']+'>)", msg)
        if m:
            raise InputError(
                f"could not read {label}: it refers to {m.group(1)}, which riga does not load "
                "(a .pth point file may hold only a NumPy array or a torch tensor)"
            ) from exc
        detail = _first_line(exc)
        if "weights_only" in msg or "Weights only load failed" in msg:  # torch's advice to unpickle: never give it
            raise InputError(
                f"could not read {label}: it holds Python objects other than a NumPy array or tensor, "
                "which riga does not load"
            ) from None
        raise InputError(f"could not read {label}: not a valid torch-saved file ({type(exc).__name__}: {detail})") from None
    if isinstance(payload, torch.Tensor):
        if payload.layout != torch.strided:
            raise InputError(f"could not read {label}: it holds a sparse tensor ({payload.layout}); "
                             "expected a dense (N, 3) array or tensor")
        tensor = payload.detach().cpu()
        if tensor.is_floating_point() and tensor.dtype not in (torch.float16, torch.float32, torch.float64):
            tensor = tensor.to(torch.float64)
        try:
            return tensor.numpy()
        except (TypeError, RuntimeError) as exc:
            raise InputError(f"could not read {label}: tensor of dtype {tensor.dtype} is not supported") from exc
    if isinstance(payload, np.ndarray):
        return payload
    raise InputError(
        f"could not read {label}: it holds an object of type {type(payload).__name__}, "
        "expected an (N, 3) array or tensor"
    )


def _read_kitti_bin(path: Path, label: str, size: int) -> tuple[np.ndarray, np.ndarray]:
    if size % 16:
        raise InputError(
            f"could not read {label}: size {size} bytes is not a multiple of 16 "
            "(KITTI .bin holds float32 x, y, z, reflectance records); truncated or not a KITTI scan"
        )
    data = np.fromfile(path, dtype="<f4").reshape(-1, 4)
    return data[:, :3].astype(np.float64), data[:, 3].astype(np.float64)


# --------------------------------------------------------------------------------------
# meshes
# --------------------------------------------------------------------------------------


def read_mesh(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) float64 and triangles (F, 3) int64 of a mesh file (.obj .off .stl .ply).

    OFF files are parsed here (ModelNet's glued ``OFF1892 3780 0`` header included);
    the others through Open3D. Raises InputError for missing/unreadable files.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"mesh file not found: {p}")
    ext = p.suffix.lower()
    if ext not in (".obj", ".off", ".stl", ".ply"):
        raise InputError(f"{p}: unsupported mesh type {ext!r} (use .obj, .off, .stl or .ply)")
    v, f, _ = _read_mesh(p, ext, str(p))
    if not np.all(np.isfinite(v)):
        raise InputError(f"{p}: mesh has non-finite vertices")
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise InputError(f"{p}: triangle indices out of range")
    return v, f


def _read_mesh(path: Path, ext: str, label: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(vertices (V,3) float64, triangles (F,3) int64, vertex normals (V,3) or None)."""
    if ext == ".off":
        v, f = _read_off(path, label)
        return v, f, None
    if ext == ".ply":
        from riga.geometry.ply import read_ply

        ply = read_ply(path, label, faces=True)
        if len(ply.points) == 0:
            raise InputError(f"could not read {label}: the PLY mesh has no vertices")
        return ply.points, ply.faces, ply.normals
    o3d = _open3d()
    with _quiet(o3d):
        mesh = o3d.io.read_triangle_mesh(str(path))
    vertices = np.asarray(mesh.vertices, dtype=np.float64).copy()
    if vertices.shape[0] == 0:
        raise InputError(f"could not read {label}: not a valid {ext[1:].upper()} mesh, or it has no vertices")
    triangles = np.asarray(mesh.triangles, dtype=np.int64).copy().reshape(-1, 3)
    vnormals = None
    if mesh.has_vertex_normals():
        vn = np.asarray(mesh.vertex_normals, dtype=np.float64).copy()
        if vn.shape == vertices.shape:
            vnormals = vn
    return vertices, triangles, vnormals


_OFF_HEADER = re.compile(r"^\s*((?:ST)?C?N?4?n?OFF)(.*)$")


def _read_off(path: Path, label: str) -> tuple[np.ndarray, np.ndarray]:
    """Parse an ASCII OFF file, including ModelNet's glued ``OFF1892 3780 0`` header."""
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"could not read {label}: not a text OFF file") from exc
    lines = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines:
        raise InputError(f"{label} contains no points")
    m = _OFF_HEADER.match(lines[0])
    i = 0
    if m:
        if "4" in m.group(1) or "BINARY" in m.group(2).upper():
            raise InputError(f"could not read {label}: only 3-D ASCII OFF files are supported (got {lines[0]!r})")
        rest = m.group(2).split()
        i = 1
        if not rest:
            if len(lines) < 2:
                raise InputError(f"could not read {label}: OFF header without vertex/face counts")
            rest = lines[1].split()
            i = 2
    else:
        rest = lines[0].split()  # header keyword is optional
        i = 1
    try:
        nv, nf = int(rest[0]), int(rest[1])
    except (IndexError, ValueError) as exc:
        raise InputError(f"could not read {label}: not an OFF file (bad header {lines[0]!r})") from exc
    if nv < 0 or nf < 0:
        raise InputError(f"could not read {label}: negative counts in OFF header")
    if nv == 0:
        raise InputError(f"{label} contains no points (OFF header declares 0 vertices)")
    if len(lines) < i + nv + nf:
        raise InputError(
            f"could not read {label}: the file is truncated (header declares {nv} vertices and {nf} faces, "
            f"found {len(lines) - i} data lines)"
        )
    try:
        vertices = np.array([ln.split()[:3] for ln in lines[i : i + nv]], dtype=np.float64)
    except ValueError as exc:
        raise InputError(f"could not read {label}: bad vertex lines ({_first_line(exc)})") from exc
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise InputError(f"could not read {label}: every vertex line needs 3 coordinates")
    tris: list[tuple[int, int, int]] = []
    try:
        for ln in lines[i + nv : i + nv + nf]:
            tok = ln.split()
            k = int(tok[0])
            idx = [int(t) for t in tok[1 : 1 + k]]
            if len(idx) != k:
                raise ValueError(f"face line {ln!r} has fewer than {k} indices")
            for j in range(1, k - 1):  # fan triangulation of polygons
                tris.append((idx[0], idx[j], idx[j + 1]))
    except ValueError as exc:
        raise InputError(f"could not read {label}: bad face line ({_first_line(exc)})") from exc
    triangles = np.array(tris, dtype=np.int64).reshape(-1, 3)
    return vertices, triangles


def _mesh_to_cloud(
    label: str,
    vertices: np.ndarray,
    triangles: np.ndarray,
    vnormals: np.ndarray | None,
    use_file_normals: bool,
    mesh_samples: int,
    seed: int,
    extra: dict,
) -> PointCloud:
    if triangles.size and (triangles.min() < 0 or triangles.max() >= len(vertices)):
        raise InputError(f"could not read {label}: face indices outside the {len(vertices)} vertices")
    if triangles.size:
        finite_v = np.isfinite(vertices).all(axis=1)
        tri_ok = finite_v[triangles].all(axis=1)
        if not tri_ok.all():
            _warn(
                f"{label}: dropped {int((~tri_ok).sum())} of {len(triangles)} faces with non-finite vertices"
            )
            triangles = triangles[tri_ok]
    if triangles.size:
        a, b, c = (vertices[triangles[:, k]] for k in range(3))
        cross = np.cross(b - a, c - a)
        double_area = np.linalg.norm(cross, axis=1)
        total = double_area.sum()
        if np.isfinite(total) and total > 0:
            points, normals, _ = sample_triangles(vertices, triangles, mesh_samples, np.random.default_rng(seed))
            extra["mesh"] = {"vertices": len(vertices), "triangles": len(triangles), "samples": mesh_samples}
            return _finish(label, points, normals=normals if use_file_normals else None, extra=extra)
        _warn(f"{label}: every face has zero area; using the {len(vertices)} vertices as points")
    return _finish(label, vertices, normals=vnormals if use_file_normals else None, extra=extra)


# --------------------------------------------------------------------------------------


def _warn(message: str) -> None:
    """``warnings.warn`` attributed to the first caller outside this module."""
    level, frame = 2, sys._getframe(1)
    while frame is not None and frame.f_code.co_filename == __file__:
        frame, level = frame.f_back, level + 1
    warnings.warn(message, UserWarning, stacklevel=level)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
