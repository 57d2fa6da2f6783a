"""KITTI odometry pairs (FCGF / Predator / GeoTransformer rule).

Layout (any of ``root``, ``root/dataset``, ``root/velodyne``):
``sequences/<seq>/velodyne/<frame>.bin`` (float32 (N, 4): x, y, z, reflectance),
``sequences/<seq>/calib.txt`` (``Tr:`` velodyne -> camera, 12 numbers) and
``poses/<seq>.txt`` (one camera-to-world 3×4 pose per line).

Pair rule (FCGF ``KITTIPairDataset``): from frame i, look at frames i..i+99 for the
first one more than 10 m from i (camera positions); j is the frame just before it
(the last one within 10 m). Pair (i, j), continue from j + 1; when none is found,
continue from i + 1. Test sequences 8–10 give 555 pairs after dropping (8, 15, 58).

Ground truth maps the source scan (frame i) into the target scan (frame j):
``T = Tr⁻¹ · P_j⁻¹ · P_i · Tr``; FCGF-style pipelines refine it by ICP
(``icp_refine=True``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from riga.data.pair import RegistrationPair
from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.sampling import voxel_downsample
from riga.geometry.se3 import transform_points

SPLITS = {"train": (0, 1, 2, 3, 4, 5), "val": (6, 7), "test": (8, 9, 10)}
DROPPED_PAIRS = ((8, 15, 58),)
MIN_DIST = 10.0
SEARCH_WINDOW = 100

# FCGF's hard-coded velodyne->camera matrix (the KITTI raw 2011_09_26 calibration),
# used by the peers' code instead of each sequence's calib.txt.
FCGF_VELO_TO_CAM = np.array(
    [
        [7.533745e-03, -9.999714e-01, -6.166020e-04, -4.069766e-03],
        [1.480249e-02, 7.280733e-04, -9.998902e-01, -7.631618e-02],
        [9.998621e-01, 7.523790e-03, 1.480755e-02, -2.717806e-01],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


def read_poses(path: str | os.PathLike) -> np.ndarray:
    """(F, 4, 4) camera-to-world poses from a KITTI ``poses/<seq>.txt``."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"KITTI poses file not found: {p}")
    try:
        arr = np.loadtxt(p, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise InputError(f"{p}: unreadable poses ({exc})") from exc
    if arr.shape[1] != 12:
        raise InputError(f"{p}: expected 12 numbers per line, got {arr.shape[1]}")
    poses = np.tile(np.eye(4), (len(arr), 1, 1))
    poses[:, :3, :4] = arr.reshape(-1, 3, 4)
    return poses


def read_calibration(path: str | os.PathLike) -> np.ndarray:
    """(4, 4) velodyne-to-camera transform from the ``Tr:`` line of a KITTI ``calib.txt``."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"KITTI calibration file not found: {p}")
    for line in p.read_text().splitlines():
        key, _, rest = line.partition(":")
        if key.strip() == "Tr":
            vals = np.array(rest.split(), dtype=np.float64)
            if vals.size != 12:
                raise InputError(f"{p}: 'Tr:' must have 12 numbers, got {vals.size}")
            T = np.eye(4)
            T[:3, :4] = vals.reshape(3, 4)
            return T
    raise InputError(f"{p}: no 'Tr:' line (velodyne -> camera calibration)")


def select_pairs(
    positions: np.ndarray,
    frames: Sequence[int],
    min_dist: float = MIN_DIST,
    window: int = SEARCH_WINDOW,
) -> list[tuple[int, int]]:
    """FCGF's pair rule on (F, 3) ``positions`` (indexed by frame number).

    Args:
        positions: (F, 3) positions of frames 0..F−1.
        frames: frame numbers available on disk.
        min_dist: distance that ends a pair (10 m).
        window: frames searched after i (100).
    Returns:
        list of (i, j) frame pairs.
    """
    pos = np.asarray(positions, dtype=np.float64)
    available = set(int(f) for f in frames)
    if not available:
        return []
    pairs: list[tuple[int, int]] = []
    cur = min(available)
    while cur in available:
        if cur >= len(pos):
            break
        seg = pos[cur : cur + window]
        far = np.flatnonzero(np.linalg.norm(seg - pos[cur], axis=1) > min_dist)
        if len(far) == 0:
            cur += 1
            continue
        nxt = int(far[0]) + cur - 1
        if nxt in available:
            pairs.append((cur, nxt))
            cur = nxt + 1
        else:
            # FCGF's loop would spin forever here (j missing on disk); move on instead.
            cur += 1
    return pairs


def _seq_names(seq: int) -> list[str]:
    return [f"{seq:02d}", str(seq)]


def _frame_file(folder: Path, frame: int) -> Path:
    for name in (f"{frame:06d}.bin", f"{frame}.bin"):
        if (folder / name).is_file():
            return folder / name
    return folder / f"{frame:06d}.bin"


def read_scan(path: str | os.PathLike) -> np.ndarray:
    """(N, 3) float64 xyz of a KITTI velodyne ``.bin``."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"KITTI scan not found: {p}")
    raw = np.fromfile(p, dtype=np.float32)
    if raw.size % 4:
        raise InputError(f"{p}: size is not a multiple of 4 float32 (x, y, z, reflectance)")
    return raw.reshape(-1, 4)[:, :3].astype(np.float64)


def icp_refine_transform(
    source: np.ndarray, target: np.ndarray, init: np.ndarray, threshold: float = 0.2,
    voxel: float = 0.05, max_iteration: int = 200, order: str = "exact",
) -> np.ndarray:
    """Refine ``init`` (source -> target) by Open3D point-to-point ICP on 5 cm-voxelised scans.

    FCGF runs ICP on the already-moved source and composes ``M @ ΔT`` (``order="fcgf"``);
    the exact composition is ``ΔT @ M`` (``order="exact"``). They differ only by the
    (small) commutator.
    """
    import open3d as o3d

    if order not in ("exact", "fcgf"):
        raise InputError(f"order must be 'exact' or 'fcgf', got {order!r}")
    s = source[voxel_downsample(source, voxel)] if voxel else source
    t = target[voxel_downsample(target, voxel)] if voxel else target
    pcd0 = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(transform_points(init, s)))
    pcd1 = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(t)))
    reg = o3d.pipelines.registration.registration_icp(
        pcd0, pcd1, threshold, np.eye(4),
        o3d.pipelines.registration.TransformationEstimationPointToPoint(),
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=max_iteration),
    )
    delta = np.asarray(reg.transformation, dtype=np.float64)
    return init @ delta if order == "fcgf" else delta @ init


class KittiPairs:
    """KITTI odometry registration pairs.

    Args:
        root: KITTI odometry folder (``sequences/`` and ``poses/`` inside ``root``,
            ``root/dataset`` or ``root/velodyne``; poses may also sit beside ``velodyne``).
        split: ``"train"`` (0–5), ``"val"`` (6–7) or ``"test"`` (8–10).
        sequences: explicit sequence numbers instead of the split's.
        voxel_size: first-point voxel rule applied to each scan (0.3 m); None keeps all.
        icp_refine: refine the pose ground truth by ICP as the peers do.
        icp_order: ``"exact"`` or ``"fcgf"`` composition (see :func:`icp_refine_transform`).
        calibration: ``"file"`` (each sequence's ``calib.txt``) or ``"fcgf"`` (the
            constant FCGF uses).
        drop: (seq, i, j) pairs to remove (default: FCGF's (8, 15, 58)).
    """

    def __init__(
        self,
        root: str | os.PathLike,
        split: str = "test",
        sequences: Iterable[int] | None = None,
        voxel_size: float | None = 0.3,
        icp_refine: bool = False,
        icp_order: str = "exact",
        calibration: str = "file",
        drop: Iterable[tuple[int, int, int]] = DROPPED_PAIRS,
        min_dist: float = MIN_DIST,
    ) -> None:
        if split not in SPLITS:
            raise InputError(f"split must be one of {sorted(SPLITS)}, got {split!r}")
        if calibration not in ("file", "fcgf"):
            raise InputError(f"calibration must be 'file' or 'fcgf', got {calibration!r}")
        if icp_order not in ("exact", "fcgf"):
            raise InputError(f"icp_order must be 'exact' or 'fcgf', got {icp_order!r}")
        self.root = Path(root)
        if not self.root.is_dir():
            raise InputError(f"KITTI folder not found: {self.root}")
        self.split = split
        self.sequences = tuple(int(s) for s in (SPLITS[split] if sequences is None else sequences))
        self.voxel_size = voxel_size
        self.icp_refine = bool(icp_refine)
        self.icp_order = icp_order
        self.calibration = calibration
        drop = {tuple(int(v) for v in d) for d in drop}
        self._poses: dict[int, np.ndarray] = {}
        self._calib: dict[int, np.ndarray] = {}
        self._dirs: dict[int, Path] = {}
        self.pairs: list[tuple[int, int, int]] = []
        for seq in self.sequences:
            seq_dir, poses_file = self._locate(seq)
            self._dirs[seq] = seq_dir
            poses = read_poses(poses_file)
            self._poses[seq] = poses
            if calibration == "file":
                self._calib[seq] = read_calibration(self._calib_file(seq, seq_dir))
            else:
                self._calib[seq] = FCGF_VELO_TO_CAM
            frames = sorted(int(p.stem) for p in (seq_dir / "velodyne").glob("*.bin") if p.stem.isdigit())
            if not frames:
                raise InputError(f"no velodyne/*.bin scans in {seq_dir}")
            for i, j in select_pairs(poses[:, :3, 3], frames, min_dist):
                if (seq, i, j) not in drop:
                    self.pairs.append((seq, i, j))

    def _locate(self, seq: int) -> tuple[Path, Path]:
        bases = [self.root, self.root / "dataset", self.root / "velodyne"]
        seq_dir = None
        for b in bases:
            for name in _seq_names(seq):
                if (b / "sequences" / name / "velodyne").is_dir():
                    seq_dir = b / "sequences" / name
                    break
            if seq_dir is not None:
                break
        if seq_dir is None:
            raise InputError(f"KITTI sequence {seq:02d} not found (sequences/{seq:02d}/velodyne under {self.root})")
        pose_bases = [seq_dir.parent.parent, self.root, self.root / "dataset"]
        for b in pose_bases:
            for name in _seq_names(seq):
                if (b / "poses" / f"{name}.txt").is_file():
                    return seq_dir, b / "poses" / f"{name}.txt"
        raise InputError(f"KITTI poses/{seq:02d}.txt not found under {self.root}")

    def _calib_file(self, seq: int, seq_dir: Path) -> Path:
        cands = [seq_dir / "calib.txt"]
        for b in (self.root, self.root / "dataset", self.root / "calib", self.root / "calib" / "dataset"):
            cands += [b / "sequences" / name / "calib.txt" for name in _seq_names(seq)]
        for c in cands:
            if c.is_file():
                return c
        return cands[0]

    def __len__(self) -> int:
        return len(self.pairs)

    def pose_transform(self, seq: int, i: int, j: int) -> np.ndarray:
        """(4, 4) odometry ground truth mapping velodyne frame i into velodyne frame j."""
        P = self._poses[seq]
        if max(i, j) >= len(P):
            raise InputError(f"sequence {seq:02d} has {len(P)} poses, frame {max(i, j)} requested")
        V = self._calib[seq]
        return np.linalg.inv(V) @ np.linalg.inv(P[j]) @ P[i] @ V

    def __getitem__(self, item: int) -> RegistrationPair:
        item = int(item)
        if not -len(self) <= item < len(self):
            raise IndexError(f"index {item} out of range for {len(self)} pairs")
        seq, i, j = self.pairs[item]
        folder = self._dirs[seq] / "velodyne"
        src = read_scan(_frame_file(folder, i))
        tgt = read_scan(_frame_file(folder, j))
        T = self.pose_transform(seq, i, j)
        T_odometry = T.copy()
        if self.icp_refine:
            T = icp_refine_transform(src, tgt, T, order=self.icp_order)
        if self.voxel_size:
            src = src[voxel_downsample(src, self.voxel_size)]
            tgt = tgt[voxel_downsample(tgt, self.voxel_size)]
        return RegistrationPair(
            source=PointCloud(src, sensor=np.zeros(3)),
            target=PointCloud(tgt, sensor=np.zeros(3)),
            transform=T,
            overlap=None,
            name=f"kitti/{seq:02d}/{i}_{j}",
            meta=dict(dataset="KITTI", split=self.split, sequence=seq, i=i, j=j, odometry_transform=T_odometry),
        )
