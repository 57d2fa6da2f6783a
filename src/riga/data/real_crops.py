"""Training pairs cut from real single views: two overlapping crops of one real scan under a
known random rigid motion (``data.kind: real-crops``), and a mix of data sets (``mixed``).

Real sensor views teach what the virtual scanner does not: real noise, holes, clutter and
real room geometry. Only ``train-real/`` is read (free for training; ``3dmatch/`` and
``rgbd/`` stay evaluation only). Pair i is deterministic in (seed, i):

1. a view is drawn from ``views`` and cut to a fragment-sized region (points within
   ``region_radius`` of a random point: a room scan 30 m wide becomes a 3DMatch-sized piece);
2. a random direction u splits it into two crops, x·u ≤ hi (source) and x·u ≥ lo (target),
   with quantiles chosen so that each crop shares a fraction r ~ U(overlap_range) of its
   points with the other;
3. each crop gets its own Gaussian jitter (``jitter``), so no point repeats exactly;
4. the source is expressed in a frame moved by a random rotation (any angle) and a
   translation of up to ``translation``; its sensor moves with it.

The views are sensor-centred (single Kinect / stereo frames, laser scans), so each crop's
sensor is its view's origin. Both crops are seen from one viewpoint, which real pairs are not:
the occlusions match, and only the sampling, noise and cut differ.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from riga.errors import InputError

# sensor-centred views of train-real/ (organised Kinect / stereo PCDs and two laser room scans)
DEFAULT_VIEWS = (
    "pcl-pairwise-kinect/capture0001.pcd",
    "pcl-pairwise-kinect/capture0002.pcd",
    "pcl-pairwise-kinect/capture0003.pcd",
    "pcl-pairwise-kinect/capture0004.pcd",
    "pcl-pairwise-kinect/capture0005.pcd",
    "pcl-grabber-kinect/frame_20121214T142255.814212.pcd",
    "pcl-single-views/table_scene_mug_stereo_textured.pcd",
    "pcl-room-scans/room_scan1.pcd",
    "pcl-room-scans/room_scan2.pcd",
)
# held out of DEFAULT_VIEWS, for validation
VALIDATION_VIEWS = ("pcl-single-views/office1.pcd",)


def overlap_range(value) -> tuple[float, float]:
    """``(lo, hi)`` as floats, refused unless 0 < lo <= hi <= 1 (the overlap ranges of real pairs)."""
    lo, hi = (float(v) for v in value)
    if not 0.0 < lo <= hi <= 1.0:
        raise InputError(f"overlap_range must satisfy 0 < lo <= hi <= 1, got {value}")
    return lo, hi


def read_view(path: Path, voxel: float) -> np.ndarray:
    """(N, 3) points of one real view of train-real/, thinned to ``voxel`` (0: every point)."""
    import warnings

    from riga.geometry.io import load_cloud
    from riga.geometry.sampling import voxel_downsample

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # organised clouds drop their NaN pixels, as they should
        pts = load_cloud(path).points
    return pts[voxel_downsample(pts, voxel)] if voxel > 0 else pts


def crop_pair(points: np.ndarray, rng: np.random.Generator, overlap: float, region_radius: float = 2.5,
              jitter: float = 0.003, translation: float = 1.0,
              min_points: int = 5000, keep: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two overlapping crops of one sensor-centred view (module docstring, steps 1-4).

    Args:
        points: (N, 3) the view, in its sensor's frame.
        overlap: the share r of each crop's points that lie in the other crop (before jitter).
        min_points: a region with fewer points (a sparse far corner of a laser scan) is drawn
            again, up to 20 times; then InputError.
        keep: each crop keeps an independent random share of its points (1: all), so the two
            crops sample their shared surface apart, as two scans do, instead of repeating it.
    Returns:
        source (in its moved frame), target (in the view's frame), T (4, 4) source -> target.
    """
    from riga.geometry.se3 import random_rotation

    if not 0.0 < overlap < 1.0 + 1e-9:
        raise InputError(f"overlap must be in (0, 1], got {overlap}")
    for _ in range(20):
        centre = points[rng.integers(len(points))]
        region = points[np.linalg.norm(points - centre, axis=1) <= region_radius]
        if len(region) >= min_points:
            break
    else:
        raise InputError(f"no region of radius {region_radius:g} with {min_points} points in this view")
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    x = region @ u
    s = 1.0 / (2.0 - min(overlap, 1.0))  # each crop keeps s of the region; they share 2s - 1 = r s
    lo, hi = np.quantile(x, [1.0 - s, s])
    src = region[x <= hi]
    tgt = region[x >= lo]
    src = src + rng.normal(scale=jitter, size=src.shape)
    tgt = tgt + rng.normal(scale=jitter, size=tgt.shape)
    T = np.eye(4)
    T[:3, :3] = random_rotation(rng)
    d = rng.normal(size=3)
    T[:3, 3] = d / np.linalg.norm(d) * rng.uniform(0.0, translation)
    if keep < 1.0:  # drawn last, so keep = 1 gives the pairs it always gave
        src = src[rng.random(len(src)) < keep]
        tgt = tgt[rng.random(len(tgt)) < keep]
    Ti = np.linalg.inv(T)
    return src @ Ti[:3, :3].T + Ti[:3, 3], tgt, T


@dataclass
class RealCropPairs:
    """An indexable set of :func:`crop_pair` pairs from the views of ``root`` (train-real/).

    root: the train-real folder (default ``$RIGA_DATA/train-real``); n: pairs; seed: pair i
    uses ``default_rng([seed, i, 0xC409])``; views: paths under root; overlap_range: r is drawn
    uniformly in it; preload_voxel: each view is thinned to this grid once, when first read
    (1 cm: finer than any preset); keep: the share of its points each crop keeps (:func:`crop_pair`).
    """

    root: str | Path | None = None
    n: int = 1000
    seed: int = 0
    views: tuple[str, ...] = DEFAULT_VIEWS
    overlap_range: tuple[float, float] = (0.3, 1.0)
    region_radius: float = 2.5
    jitter: float = 0.003
    translation: float = 1.0
    preload_voxel: float = 0.01
    keep: float = 1.0
    deterministic: bool = True
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        from riga.paths import data_root

        self.root = Path(self.root) if self.root is not None else data_root() / "train-real"
        self.views = tuple(self.views)
        self.overlap_range = overlap_range(self.overlap_range)
        if not self.views:
            raise InputError("real-crops needs at least one view")
        if not (isinstance(self.keep, (int, float)) and 0.0 < float(self.keep) <= 1.0):
            raise InputError(f"real-crops: keep must be in (0, 1], got {self.keep!r}")
        missing = [v for v in self.views if not (self.root / v).is_file()]
        if missing:
            raise InputError(f"real-crops: views not found under {self.root}: {', '.join(missing[:3])}")

    def __len__(self) -> int:
        return int(self.n)

    def view(self, name: str) -> np.ndarray:
        """(N, 3) points of one view, thinned to ``preload_voxel`` (read once)."""
        if name not in self._cache:
            self._cache[name] = read_view(self.root / name, self.preload_voxel)
        return self._cache[name]

    def __getitem__(self, i: int):
        from riga.data.pair import RegistrationPair
        from riga.geometry.cloud import PointCloud

        if not 0 <= int(i) < len(self):
            raise IndexError(i)
        rng = np.random.default_rng([int(self.seed), int(i), 0xC409])
        name = self.views[int(rng.integers(len(self.views)))]
        overlap = float(rng.uniform(*self.overlap_range))
        src, tgt, T = crop_pair(self.view(name), rng, overlap, self.region_radius, self.jitter, self.translation,
                                keep=self.keep)
        Ti = np.linalg.inv(T)
        return RegistrationPair(PointCloud(src, sensor=Ti[:3, 3].copy()), PointCloud(tgt, sensor=np.zeros(3)), T,
                                name=f"real-crop-{i}:{name}")


def mixed_part(seed: int, index: int, shares: np.ndarray) -> int:
    """Which part pair ``index`` of a mixed set comes from: drawn by ``default_rng([seed, index,
    0x313])`` with the normalised ``shares`` as probabilities (pure, so the pool can ask too)."""
    return int(np.random.default_rng([int(seed), int(index), 0x313]).choice(len(shares), p=shares))


def normalised_shares(shares) -> np.ndarray:
    w = np.asarray(shares, dtype=np.float64)
    if w.ndim != 1 or not len(w) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise InputError(f"mixed data shares must be non-negative with a positive sum, got {[float(x) for x in np.ravel(w)]}")
    return w / w.sum()


class MixedPairs:
    """Pair i of part k, where k is drawn by ``default_rng([seed, i, 0x313])`` with the parts'
    shares as probabilities. Every part must hold at least ``n`` pairs."""

    def __init__(self, parts, shares, n: int, seed: int = 0):
        if len(parts) != len(shares) or not parts:
            raise InputError("mixed data needs as many shares as parts, and at least one part")
        self.parts, self.p, self.n, self.seed = list(parts), normalised_shares(shares), int(n), int(seed)
        short = [k for k, part in enumerate(self.parts) if len(part) < self.n]
        if short:
            raise InputError(f"mixed data: part {short[0]} has fewer than {self.n} pairs")
        self.deterministic = all(getattr(part, "deterministic", True) for part in self.parts)

    def __len__(self) -> int:
        return self.n

    def part_of(self, i: int) -> int:
        return mixed_part(self.seed, i, self.p)

    def __getitem__(self, i: int):
        if not 0 <= int(i) < self.n:
            raise IndexError(i)
        return self.parts[self.part_of(i)][int(i)]


__all__ = ["DEFAULT_VIEWS", "VALIDATION_VIEWS", "crop_pair", "read_view", "overlap_range", "RealCropPairs", "MixedPairs", "mixed_part",
           "normalised_shares"]
