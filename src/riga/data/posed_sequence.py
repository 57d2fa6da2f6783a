"""A posed depth sequence on disk: depth images, one camera-to-world pose per image, intrinsics.

The layout of ``train-real/hololens-office-373-posed`` (and of any sequence written the same
way): ``depth/*.png`` (uint16, ``depth_scale`` units per metre, 0 = no measurement), ``poses.txt``
(one row-major 4×4 camera-to-world matrix per line, line k for the k-th depth file in sorted
order) and ``K.txt`` (the 3×3 pinhole matrix). Every reader is strict: a depth PNG that is not
one single-channel 16-bit image of the sequence's size, a pose line that is not 16 finite
numbers of a rigid transform, or a count of poses that differs from the count of images is
refused with an :class:`~riga.errors.InputError` naming the file and line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from riga.errors import InputError

RIGID_TOLERANCE = 1e-3  # |RᵀR − I| and |det R − 1| above this: not a rigid pose


def check_rigid(T: np.ndarray, where: str, tolerance: float = RIGID_TOLERANCE) -> np.ndarray:
    """``T`` (4, 4) if it is a finite rigid transform (orthonormal R with det +1 to ``tolerance``,
    last row 0 0 0 1), else an InputError naming ``where``."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"{where}: expected a finite 4x4 matrix")
    R = T[:3, :3]
    if (np.abs(R.T @ R - np.eye(3)).max() > tolerance or abs(np.linalg.det(R) - 1.0) > tolerance
            or np.abs(T[3] - (0, 0, 0, 1)).max() > 1e-9):
        raise InputError(f"{where}: not a rigid transform (rotation not orthonormal with det +1, "
                         f"or last row not 0 0 0 1)")
    return T


def numeric_rows(path: str | Path, comments: bool = False):
    """Yield (line number, float64 values) of each non-blank line of a text file of numbers
    (``comments``: lines starting with ``#`` are skipped too); anything else is an InputError."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"pose file not found: {p}")
    try:
        text = p.read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError) as e:
        raise InputError(f"{p}: cannot read the pose file as text ({e.__class__.__name__})") from None
    for k, line in enumerate(text.splitlines()):
        if not line.strip() or (comments and line.lstrip().startswith("#")):
            continue
        try:
            yield k + 1, np.array([float(x) for x in line.split()])
        except ValueError:
            raise InputError(f"{p}:{k + 1}: not numbers: {line[:60]!r}") from None


def read_pose_matrices(path: str | Path) -> np.ndarray:
    """(n, 4, 4) camera-to-world poses from lines of 16 row-major numbers (blank lines skipped)."""
    p = Path(path)
    poses = []
    for n, vals in numeric_rows(p):
        if vals.size != 16:
            raise InputError(f"{p}:{n}: expected 16 numbers (a row-major 4x4), got {vals.size}")
        poses.append(check_rigid(vals.reshape(4, 4), f"{p}:{n}"))
    if not poses:
        raise InputError(f"{p}: no poses")
    return np.stack(poses)


def read_intrinsics(path: str | Path) -> tuple[float, float, float, float]:
    """(fx, fy, cx, cy) from a 3×3 pinhole matrix file."""
    p = Path(path)
    try:
        K = np.loadtxt(p, dtype=np.float64)
    except (OSError, ValueError) as e:
        raise InputError(f"{p}: cannot read a 3x3 intrinsics matrix ({e.__class__.__name__})") from None
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0 \
            or np.abs(K[2] - (0, 0, 1)).max() > 1e-9:
        raise InputError(f"{p}: expected a 3x3 pinhole matrix [[fx 0 cx] [0 fy cy] [0 0 1]]")
    return float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])


def read_depth_png(path: str | Path, shape: tuple[int, int] | None = None) -> np.ndarray:
    """(H, W) uint16 depth of a 16-bit single-channel PNG; ``shape``: the (H, W) it must have."""
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    if not p.is_file():
        raise InputError(f"depth image not found: {p}")
    try:
        with Image.open(p) as im:
            if im.format != "PNG":
                raise InputError(f"{p}: not a PNG image ({im.format})")
            if im.mode not in ("I;16", "I;16B", "I;16L", "I"):
                raise InputError(f"{p}: expected a 16-bit single-channel depth PNG, got mode {im.mode}")
            d = np.asarray(im)
    except InputError:
        raise
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as e:
        raise InputError(f"{p}: cannot decode the depth PNG ({e.__class__.__name__}: {e})") from None
    if d.ndim != 2 or (shape is not None and d.shape != tuple(shape)):
        raise InputError(f"{p}: depth image of shape {d.shape}, expected {tuple(shape) if shape else '(H, W)'}")
    if d.dtype != np.uint16:
        if d.min() < 0 or d.max() > 65535:
            raise InputError(f"{p}: depth values outside 16 bits")
        d = d.astype(np.uint16)
    return d


def back_project(depth: np.ndarray, intrinsics: tuple[float, float, float, float], depth_scale: float,
                 max_depth: float) -> np.ndarray:
    """(N, 3) float64 camera-frame points of the valid pixels (0 < z ≤ max_depth metres) of an
    (H, W) depth image: X = ((u − cx) z / fx, (v − cy) z / fy, z)."""
    fx, fy, cx, cy = intrinsics
    z = np.asarray(depth, dtype=np.float64) / float(depth_scale)
    v, u = np.nonzero((z > 0) & (z <= max_depth))
    zz = z[v, u]
    return np.stack([(u - cx) * zz / fx, (v - cy) * zz / fy, zz], axis=1)


@dataclass
class PosedDepthSequence:
    """A posed depth sequence folder (module docstring). ``depth_files[k]`` has pose ``poses[k]``
    (camera-to-world); ``image_shape`` is (H, W) of the first image, which every image must have."""

    root: Path
    depth_files: list[Path]
    poses: np.ndarray
    intrinsics: tuple[float, float, float, float]
    depth_scale: float = 1000.0

    @classmethod
    def open(cls, root: str | Path, depth_scale: float = 1000.0) -> "PosedDepthSequence":
        root = Path(root)
        files = sorted((root / "depth").glob("*.png"))
        if not files:
            raise InputError(f"{root}: no depth/*.png images")
        poses = read_pose_matrices(root / "poses.txt")
        if len(poses) != len(files):
            raise InputError(f"{root}: {len(poses)} poses in poses.txt for {len(files)} depth images")
        return cls(root, files, poses, read_intrinsics(root / "K.txt"), float(depth_scale))

    def __len__(self) -> int:
        return len(self.depth_files)

    def depth(self, k: int) -> np.ndarray:
        """(H, W) uint16 depth of frame k."""
        if not hasattr(self, "_shape"):
            self._shape = read_depth_png(self.depth_files[0]).shape
        return read_depth_png(self.depth_files[k], self._shape)

    def points(self, k: int, max_depth: float = 4.0) -> np.ndarray:
        """(N, 3) camera-frame points of frame k."""
        return back_project(self.depth(k), self.intrinsics, self.depth_scale, max_depth)


__all__ = ["PosedDepthSequence", "back_project", "check_rigid", "read_depth_png", "read_intrinsics",
           "read_pose_matrices"]
