"""Real training pairs made the way 3DMatch makes them (``data.kind: posed-fragments``).

A posed depth sequence (:class:`~riga.data.posed_sequence.PosedDepthSequence`) is cut into runs
of ``frames_per_fragment`` consecutive frames, one run starting every ``stride`` frames. Each run
is fused by TSDF integration (Open3D's ``VoxelBlockGrid``) in its first camera's frame, so the
sensor sits at the fragment's origin, and voxelised at 2.5 cm by the evaluation fragments' rule
(the first point of each occupied voxel, :func:`~riga.geometry.sampling.voxel_downsample`). With
``frames_per_fragment: 1`` a fragment is one back-projected frame instead (single-frame pairs).

Two fragments pair when their overlap under the poses lies in ``overlap_range`` (3DMatch
≥ 30 %, 3DLoMatch 10–30 %): the mean of the two directions' fraction of points with a partner
within ``overlap_radius`` (:func:`fragment_overlap`). Pair i is the candidate ``order[i mod n]``
with the source moved by a random rigid motion drawn from ``default_rng([seed, i, 0xF4A6])``.

The walk is split, not the pairs: ``split: val`` uses only the fragments whose frames all lie in
the last ``val_fraction`` of the sequence, ``split: train`` only those whose frames all lie
before it, so nothing of the held-out part of the walk trains.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from riga.errors import InputError

HOLOLENS_FOLDER = "hololens-office-373-posed"


def fuse_frames(seq, frames: list[int], voxel_size: float, tsdf_voxel: float = 0.01,
                sdf_trunc: float = 0.04, max_depth: float = 4.0) -> np.ndarray:
    """(N, 3) float64 points of ``frames`` of ``seq`` fused by TSDF integration, in the first
    frame's camera frame, voxelised at ``voxel_size``. One frame: its back-projection instead."""
    from riga.geometry.sampling import voxel_downsample

    if len(frames) == 1:
        pts = seq.points(frames[0], max_depth)
    else:  # Open3D's tensor TSDF (the legacy ScalableTSDFVolume extracts nothing from open3d-cpu 0.20)
        import open3d as o3d
        import open3d.core as o3c

        fx, fy, cx, cy = seq.intrinsics
        K = o3c.Tensor(np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]]), o3c.float64)
        first = seq.poses[frames[0]]
        grid = o3d.t.geometry.VoxelBlockGrid(
            attr_names=("tsdf", "weight"), attr_dtypes=(o3c.float32, o3c.float32), attr_channels=(1, 1),
            voxel_size=tsdf_voxel, block_resolution=16, block_count=50000)
        trunc = sdf_trunc / tsdf_voxel
        for k in frames:
            depth = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(seq.depth(k))))
            extrinsic = o3c.Tensor(np.linalg.inv(seq.poses[k]) @ first)  # fragment frame -> camera k
            blocks = grid.compute_unique_block_coordinates(depth, K, extrinsic, seq.depth_scale, max_depth, trunc)
            grid.integrate(blocks, depth, K, extrinsic, seq.depth_scale, max_depth, trunc)
        try:  # surfaces seen by at least 3 frames (Open3D's weight threshold)
            pts = grid.extract_point_cloud().point.positions.numpy().astype(np.float64)
        except RuntimeError:  # Open3D refuses to build an empty cloud
            pts = np.zeros((0, 3))
    if len(pts) == 0:
        raise InputError(f"{seq.root}: frames {frames[0]}-{frames[-1]} fuse to no points")
    pts = pts[np.lexsort(pts.T[::-1])]  # Open3D's hash map returns the surface in no fixed order
    return pts[voxel_downsample(pts, voxel_size)]


def fragment_overlap(a: np.ndarray, b: np.ndarray, a_to_b: np.ndarray, radius: float) -> float:
    """Mean of the two directions' overlap ratios of clouds a, b under the (4, 4) a→b pose."""
    from riga.geometry.overlap import overlap_ratio

    return 0.5 * (overlap_ratio(a, b, a_to_b, radius) + overlap_ratio(b, a, np.linalg.inv(a_to_b), radius))


@dataclass
class PosedFragmentPairs:
    """Fragment pairs of a posed depth sequence under random rigid motions (module docstring).

    root: the sequence folder (default: ``train-real/hololens-office-373-posed`` under the data
    root); n: pairs; split: train | val | all; overlap_range: [lo, hi] of a candidate pair;
    translation: largest random translation (metres); frames: use only the first this many
    frames of the sequence (None: all; for tests).
    """

    root: str | Path | None = None
    n: int = 200
    seed: int = 0
    split: str = "train"
    frames_per_fragment: int = 20
    stride: int = 10
    val_fraction: float = 0.2
    overlap_range: tuple[float, float] = (0.1, 1.0)
    overlap_radius: float = 0.0375
    voxel_size: float = 0.025
    translation: float = 1.0
    frames: int | None = None
    deterministic: bool = True
    _fragments: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        from riga.data.posed_sequence import PosedDepthSequence
        from riga.paths import data_root

        if self.split not in ("train", "val", "all"):
            raise InputError(f"posed-fragments: split must be train, val or all, got {self.split!r}")
        if int(self.frames_per_fragment) < 1 or int(self.stride) < 1:
            raise InputError("posed-fragments: frames_per_fragment and stride must be >= 1")
        if not 0.0 < float(self.val_fraction) < 1.0:
            raise InputError("posed-fragments: val_fraction must lie in (0, 1)")
        lo, hi = (float(x) for x in self.overlap_range)
        if not 0.0 <= lo < hi <= 1.0:
            raise InputError(f"posed-fragments: overlap_range must be 0 <= lo < hi <= 1, got {self.overlap_range}")
        self.overlap_range = (lo, hi)
        self.root = Path(self.root) if self.root is not None else data_root() / "train-real" / HOLOLENS_FOLDER
        self.sequence = PosedDepthSequence.open(self.root)
        count = len(self.sequence) if self.frames is None else min(int(self.frames), len(self.sequence))
        cut = int(round(count * (1.0 - float(self.val_fraction))))
        first, last = {"train": (0, cut), "val": (cut, count), "all": (0, count)}[self.split]
        f = int(self.frames_per_fragment)
        self.runs = [list(range(s, s + f)) for s in range(first, last - f + 1, int(self.stride))]
        if len(self.runs) < 2:
            raise InputError(f"posed-fragments: the {self.split} part of {self.root} makes fewer than 2 fragments")
        self.candidates = self._pairs_in_range()
        if not self.candidates:
            raise InputError(f"posed-fragments: no fragment pair of the {self.split} part overlaps by "
                             f"{lo:.0%}-{hi:.0%}")
        self.order = np.random.default_rng([int(self.seed), 0x0D3]).permutation(len(self.candidates))

    # ------------------------------------------------------------------ fragments
    def fragment(self, k: int) -> np.ndarray:
        """(N, 3) points of fragment k in its first camera's frame."""
        if k not in self._fragments:
            self._fragments[k] = fuse_frames(self.sequence, self.runs[k], self.voxel_size)
        return self._fragments[k]

    def pose(self, k: int) -> np.ndarray:
        """(4, 4) fragment-to-world pose of fragment k (its first camera's pose)."""
        return self.sequence.poses[self.runs[k][0]]

    def relative(self, a: int, b: int) -> np.ndarray:
        """(4, 4) fragment a → fragment b."""
        return np.linalg.inv(self.pose(b)) @ self.pose(a)

    def _pairs_in_range(self) -> list[tuple[int, int, float]]:
        """(a, b, overlap) for every fragment pair whose overlap lies in ``overlap_range``. The
        camera centres prune pairs too far apart to overlap (beyond twice the depth range)."""
        lo, hi = self.overlap_range
        centres = np.stack([self.pose(k)[:3, 3] for k in range(len(self.runs))])
        out = []
        for a in range(len(self.runs)):
            for b in range(a + 1, len(self.runs)):
                if set(self.runs[a]) & set(self.runs[b]) or np.linalg.norm(centres[a] - centres[b]) > 8.0:
                    continue  # fragments that share frames are not independent scans
                ov = fragment_overlap(self.fragment(a), self.fragment(b), self.relative(a, b), self.overlap_radius)
                if lo <= ov <= hi:
                    out.append((a, b, ov))
        return out

    # ------------------------------------------------------------------ pairs
    def __len__(self) -> int:
        return int(self.n)

    def __getitem__(self, i: int):
        from riga.data.pair import RegistrationPair
        from riga.geometry.cloud import PointCloud
        from riga.geometry.se3 import make_transform, random_rotation, transform_points

        if not 0 <= int(i) < len(self):
            raise IndexError(i)
        a, b, ov = self.candidates[int(self.order[int(i) % len(self.candidates)])]
        rng = np.random.default_rng([int(self.seed), int(i), 0xF4A6])
        if rng.random() < 0.5:  # either fragment may be the source
            a, b = b, a
        M = make_transform(random_rotation(rng), rng.uniform(-self.translation, self.translation, 3))
        T = self.relative(a, b) @ np.linalg.inv(M)  # moved source -> target fragment
        src = PointCloud(transform_points(M, self.fragment(a)), sensor=M[:3, 3].copy())
        tgt = PointCloud(self.fragment(b).copy(), sensor=np.zeros(3))
        fa, fb = self.runs[a], self.runs[b]
        return RegistrationPair(src, tgt, T, overlap=float(ov),
                                name=f"posed-fragments-{self.split}-{i}:frames {fa[0]}-{fa[-1]}/{fb[0]}-{fb[-1]}",
                                meta={"fragments": (a, b), "frames": (fa[0], fb[0])})


__all__ = ["PosedFragmentPairs", "fuse_frames", "fragment_overlap", "HOLOLENS_FOLDER"]
