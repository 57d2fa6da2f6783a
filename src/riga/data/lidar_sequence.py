"""A posed LiDAR sequence on disk, and moved pairs of its scans for benchmarks.

The layout of ``lidar-indoor/balm-hall-89-posed`` (and of any sequence written the same way):
``scans/*.npy`` ((N, 3) float points in the LiDAR frame, the sensor at the origin; any readable
scan format works) and ``poses_lidar_to_world.txt``: one line per scan, ``index timestamp``
then the 16 row-major numbers of the 4×4 ``T_world_lidar`` (``#`` comment lines skipped). Line
k belongs to the k-th scan in sorted file order. The reader is strict: a line that is not 18
numbers of a rigid pose, or a count of poses that differs from the count of scans, is refused
with an :class:`~riga.errors.InputError` naming the file and line.

:func:`moved_pair` makes the benchmark pair a LiDAR user faces: two scans of the sequence, each
moved by its own seeded random motion (a uniform rotation and a translation of up to
``max_shift``), the sensor of each where its origin went, and the ground truth between them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from riga.data.pair import RegistrationPair
from riga.data.posed_sequence import check_rigid, numeric_rows
from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.se3 import inverse_transform, make_transform, random_rotation, transform_points

POSES_FILE = "poses_lidar_to_world.txt"


def read_lidar_poses(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(indices (n,) int64, timestamps (n,) float64, poses (n, 4, 4) T_world_lidar) of a poses file."""
    p = Path(path)
    idx, stamps, poses = [], [], []
    for n, vals in numeric_rows(p, comments=True):
        if vals.size != 18 or not np.isfinite(vals).all() or not float(vals[0]).is_integer():
            raise InputError(f"{p}:{n}: expected 'index timestamp' and 16 numbers of a row-major 4x4, "
                             f"got {vals.size} numbers")
        idx.append(int(vals[0]))
        stamps.append(float(vals[1]))
        poses.append(check_rigid(vals[2:].reshape(4, 4), f"{p}:{n}"))
    if not poses:
        raise InputError(f"{p}: no poses")
    return np.asarray(idx, dtype=np.int64), np.asarray(stamps), np.stack(poses)


@dataclass
class PosedLidarSequence:
    """``scan_files[k]`` has ``poses[k]`` (T_world_lidar), its sequence ``indices[k]`` and ``timestamps[k]``."""

    root: Path
    scan_files: list[Path]
    indices: np.ndarray
    timestamps: np.ndarray
    poses: np.ndarray

    @classmethod
    def open(cls, root: str | Path) -> "PosedLidarSequence":
        from riga.geometry.io import SUPPORTED_EXTENSIONS

        root = Path(root)
        folder = root / "scans"
        if not folder.is_dir():
            raise InputError(f"{root}: no scans/ folder")
        files = sorted(p for p in folder.iterdir()
                       if p.is_file() and p.suffix.lower() in SUPPORTED_EXTENSIONS and not p.name.startswith("."))
        if not files:
            raise InputError(f"{folder}: no readable scans")
        idx, stamps, poses = read_lidar_poses(root / POSES_FILE)
        if len(poses) != len(files):
            raise InputError(f"{root}: {len(poses)} poses in {POSES_FILE} for {len(files)} scans")
        return cls(root, files, idx, stamps, poses)

    def __len__(self) -> int:
        return len(self.scan_files)

    def points(self, k: int) -> np.ndarray:
        """(N, 3) float64 points of scan k in its LiDAR frame."""
        from riga.geometry.io import load_cloud

        return load_cloud(self.scan_files[k], name=f"scan {k}").points

    def relative(self, source: int, target: int) -> np.ndarray:
        """(4, 4) ground truth mapping scan ``source``'s frame into scan ``target``'s."""
        return inverse_transform(self.poses[target]) @ self.poses[source]


def scan_motion(seed: int, scan: int, max_shift: float = 5.0) -> np.ndarray:
    """(4, 4) the seeded motion of one scan: a rotation uniform on SO(3) and a translation in a
    uniform direction with a length uniform in [0, max_shift]. The same (seed, scan) gives the same
    motion in every pair the scan takes part in."""
    rng = np.random.default_rng([int(seed), int(scan)])
    R = random_rotation(rng)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    return make_transform(R, d * rng.uniform(0.0, float(max_shift)))


def moved_pair(seq: PosedLidarSequence, i: int, j: int, seed: int, max_shift: float = 5.0,
               cache: dict | None = None) -> RegistrationPair:
    """Source = scan ``i``, target = scan ``j`` (positions in the sequence), each under its
    :func:`scan_motion` of ``seed``; each cloud's sensor is where its origin went. ``cache``: a
    dict that keeps the scans read (a benchmark reads each scan once)."""
    n = len(seq)
    if not (0 <= i < n and 0 <= j < n) or i == j:
        raise InputError(f"scan positions must be two different numbers in [0, {n - 1}], got {i} and {j}")

    def scan(k: int) -> np.ndarray:
        if cache is None:
            return seq.points(k)
        if k not in cache:
            cache[k] = seq.points(k)
        return cache[k]

    Ms, Mt = scan_motion(seed, int(seq.indices[i]), max_shift), scan_motion(seed, int(seq.indices[j]), max_shift)
    src = PointCloud(transform_points(Ms, scan(i)), sensor=Ms[:3, 3])
    tgt = PointCloud(transform_points(Mt, scan(j)), sensor=Mt[:3, 3])
    T = Mt @ seq.relative(i, j) @ inverse_transform(Ms)
    return RegistrationPair(src, tgt, T, name=f"{seq.root.name}/s{seed}/{i:03d}-{j:03d}",
                            meta=dict(i=int(i), j=int(j), gap=int(j - i), seed=int(seed), scene=seq.root.name))


def gap_pairs(n: int, gaps, per_gap: int) -> list[tuple[int, int]]:
    """(i, i + g) for each gap g: ``per_gap`` starts i evenly spread over [0, n − 1 − g] (the
    gaps a sequence of n scans cannot hold are left out)."""
    out = []
    for g in gaps:
        g = int(g)
        if g < 1 or g > n - 1:
            continue
        starts = np.unique(np.linspace(0, n - 1 - g, max(1, int(per_gap))).round().astype(int))
        out += [(int(s), int(s) + g) for s in starts]
    return out


__all__ = ["PosedLidarSequence", "gap_pairs", "moved_pair", "read_lidar_poses", "scan_motion"]
