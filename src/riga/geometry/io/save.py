""":func:`save_cloud`: ``.ply`` / ``.pcd`` through Open3D, ``.xyz`` as text, ``.npy``;
written under a temporary name and moved into place, so a crash never leaves half a cloud."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import open3d, quiet

#: Extensions :func:`save_cloud` writes.
SAVE_EXTENSIONS: tuple[str, ...] = (".ply", ".pcd", ".xyz", ".npy")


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
        o3d = open3d()
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.points))
        if cloud.normals is not None:
            pc.normals = o3d.utility.Vector3dVector(cloud.normals)
        if cloud.colors is not None:
            pc.colors = o3d.utility.Vector3dVector(np.clip(cloud.colors, 0.0, 1.0))
        with quiet(o3d):
            ok = o3d.io.write_point_cloud(str(p), pc, write_ascii=False, compressed=False)
        if not ok:
            raise InputError(f"cannot save {target}: Open3D could not write the file")
    elif ext == ".xyz":
        np.savetxt(p, cloud.points, fmt="%.17g")
    else:  # .npy
        data = cloud.points if cloud.normals is None else np.hstack([cloud.points, cloud.normals])
        with open(p, "wb") as fh:  # a plain handle: np.save would append .npy to odd names
            np.save(fh, np.ascontiguousarray(data, dtype=np.float64), allow_pickle=False)
