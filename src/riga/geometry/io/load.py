""":func:`load_cloud`: a file, an array or an Open3D cloud as a checked
:class:`~riga.geometry.cloud.PointCloud`; each file format family has its own module."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import finish, first_line, library_error, open3d, split_array
from riga.geometry.sampling import voxel_downsample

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
    ".las",
    ".laz",
    ".e57",
)

_STREAMED = (".las", ".laz", ".e57")  # read in chunks, voxelised while reading


def load_cloud(
    source: Any,
    *,
    use_file_normals: bool = False,
    mesh_samples: int = 20000,
    seed: int = 0,
    name: str | None = None,
    voxel_size: float | None = None,
) -> PointCloud:
    """Load a point cloud from a file, an array or an existing cloud.

    Args:
        source: one of
            - a path (``str`` or ``os.PathLike``) with an extension in
              :data:`SUPPORTED_EXTENSIONS` (see :mod:`riga.geometry.io`);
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
        voxel_size: when > 0, keep only the first point of each occupied voxel of
            ``floor(p / voxel_size)`` (:func:`~riga.geometry.sampling.voxel_downsample`,
            the pipeline's own rule, so the result is the same points). LAS/LAZ and
            E57 files are voxelised while they are read in chunks, so a large survey
            file never sits in memory at full size. None or 0 keeps every point.

    Returns:
        A :class:`PointCloud` with (N, 3) float64 ``points``, N >= 1, all finite.
        ``extra`` holds ``"name"`` and, for KITTI ``.bin``, LAS/LAZ, E57 and PLY/PCD
        files with an intensity field, ``"intensity"`` as an (N,) float64 array.

    Raises:
        InputError: missing / unreadable / corrupt / empty file, unknown
            extension, wrong array shape or dtype, nothing finite left, a
            ``.pth`` file that holds anything but an array, or a survey format
            whose optional reader (``laspy``, ``pye57``) is not installed.
    """
    if isinstance(mesh_samples, bool) or not isinstance(mesh_samples, (int, np.integer)) or mesh_samples < 1:
        raise InputError(f"mesh_samples must be a positive integer, got {mesh_samples!r}")
    voxel = _voxel(voxel_size)

    if isinstance(source, PointCloud):
        label = name or "point cloud"
        cloud = finish(label, source.points, normals=source.normals, colors=source.colors,
                       extra=dict(source.extra), sensor=source.sensor, warn_normals=True)
    elif isinstance(source, np.ndarray):
        label = name or "array"
        xyz, normals = split_array(source, label, allow_wide=False)
        cloud = finish(label, xyz, normals=normals if use_file_normals else None, extra={"name": label})
    elif _is_open3d_cloud(source):
        label = name or "open3d point cloud"
        cloud = _from_open3d(source, label, use_file_normals, extra={"name": label})
    elif isinstance(source, (str, os.PathLike)):
        path = Path(os.fspath(source)).expanduser()
        cloud = _load_path(path, use_file_normals, int(mesh_samples), seed, name, voxel)
        if path.suffix.lower() in _STREAMED:
            return cloud  # already voxelised while reading
    else:
        raise InputError(
            f"cannot load a point cloud from a {type(source).__name__}: "
            "expected a file path, a NumPy array, an open3d PointCloud or a riga PointCloud"
        )
    return _voxelised(cloud, voxel) if voxel else cloud


def _voxel(voxel_size) -> float:
    if voxel_size is None:
        return 0.0
    try:
        v = float(voxel_size)
    except (TypeError, ValueError):
        raise InputError(f"voxel_size must be a number or None, got {voxel_size!r}") from None
    if isinstance(voxel_size, bool) or not np.isfinite(v) or v < 0:
        raise InputError(f"voxel_size must be a finite number >= 0, got {voxel_size!r}")
    return v


def _voxelised(cloud: PointCloud, voxel: float) -> PointCloud:
    """``cloud`` restricted to :func:`voxel_downsample`'s rows (per-point ``extra`` arrays too)."""
    rows = voxel_downsample(cloud.points, voxel)
    n = len(cloud)
    extra = {key: value[rows] if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == n else value
             for key, value in cloud.extra.items()}
    return dataclasses.replace(cloud.select(rows), extra=extra)


def _load_path(path: Path, use_file_normals: bool, mesh_samples: int, seed: int, name: str | None,
               voxel: float) -> PointCloud:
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
        return _read(path, ext, label, use_file_normals, mesh_samples, seed, voxel, extra)
    except InputError:
        raise
    except (OSError, MemoryError) as exc:
        raise InputError(f"could not read {label}: {getattr(exc, 'strerror', None) or exc}") from exc
    except BaseException as exc:  # numpy / open3d / torch / lazrs internals: never leak a deep trace
        if not library_error(exc):
            raise  # Ctrl-C, SystemExit
        raise InputError(f"could not read {label}: {type(exc).__name__}: {first_line(exc)}") from exc


def _read(path: Path, ext: str, label: str, use_file_normals: bool, mesh_samples: int, seed: int,
          voxel: float, extra: dict) -> PointCloud:
    """The format family's reader (imported on use: a survey reader's library only then)."""
    if ext == ".ply":
        from riga.geometry.io.ply import load_ply

        return load_ply(path, label, use_file_normals, extra)
    if ext == ".pcd":
        from riga.geometry.io.pcd import load_pcd

        return load_pcd(path, label, use_file_normals, extra)
    if ext in (".xyz", ".xyzn", ".pts"):
        from riga.geometry.io.text import load_text

        return load_text(path, ext, label, use_file_normals, extra)
    if ext in (".npy", ".pth", ".bin"):
        from riga.geometry.io import arrays

        if ext == ".npy":
            return arrays.load_npy(path, label, use_file_normals, extra)
        if ext == ".pth":
            return arrays.load_pth(path, label, use_file_normals, extra)
        return arrays.load_kitti_bin(path, label, extra)
    if ext in (".las", ".laz"):
        from riga.geometry.io.las import load_las

        return load_las(path, label, extra, voxel_size=voxel)
    if ext == ".e57":
        from riga.geometry.io.e57 import load_e57

        return load_e57(path, label, extra, voxel_size=voxel)
    from riga.geometry.io.meshes import load_mesh

    return load_mesh(path, ext, label, use_file_normals, mesh_samples, seed, extra)


def _is_open3d_cloud(obj: Any) -> bool:
    mod = type(obj).__module__ or ""
    if not mod.startswith("open3d"):
        return False
    return isinstance(obj, open3d().geometry.PointCloud)


def _from_open3d(pc, label: str, use_file_normals: bool, extra: dict) -> PointCloud:
    xyz = np.asarray(pc.points, dtype=np.float64).copy()
    normals = np.asarray(pc.normals, dtype=np.float64).copy() if use_file_normals and pc.has_normals() else None
    colors = np.asarray(pc.colors, dtype=np.float64).copy() if pc.has_colors() else None
    if normals is not None and normals.shape != xyz.shape:
        normals = None
    if colors is not None and colors.shape != xyz.shape:
        colors = None
    return finish(label, xyz, normals=normals, colors=colors, extra=extra)
