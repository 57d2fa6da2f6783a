"""Training pairs from two real views of one room, under self-made labels (``data.kind: real-views``).

Crops of one view (``real-crops``) share their viewpoint, so their occlusions match. Two
different views of a room do not: each sees what the other misses, with its own sampling and
noise, as in every real registration pair. ``train-real/`` has such views but no poses; their
relative poses come from ``experiments/tuning-sets/self_labelled_pairs.py`` (RIGA and FPFH + SC², each refined
by ICP, kept only where the two agree within 5 mm RMS), shipped as ``train_real_views.json``.

Pair i is deterministic in (seed, i):

1. a labelled pair (view a, view b, T_ab) is drawn, and with probability 1/2 taken in reverse
   (b, a, T_ab⁻¹);
2. a target overlap r ~ U(``overlap_range``) is drawn; a centre is drawn among the source points
   that have a target point within ``overlap_radius`` (under the label), and both views are cut
   to the ball of ``region_radius`` around it;
3. a random direction u cuts them further: the source keeps x·u ≤ c + h, the target x·u ≥ c − h,
   where c is the centre's projection and h is found by bisection so that the pair's overlap
   (the smaller of the two shares of points with a partner within ``overlap_radius``) is r. Where
   the whole balls overlap less than r, they stay whole;
4. the source is expressed in a frame moved by a random rotation (any angle) and a translation
   of up to ``translation``; its sensor moves with it.

The views are single sensor frames, so each cloud's sensor is its view's origin. The labels are
as good as the two registrations that agree on them: ICP-refined poses of overlapping Kinect
views, apart by at most ``agree_m`` between the two methods (0.2 mm measured).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from riga.data.real_crops import overlap_range, read_view
from riga.errors import InputError

LABELS_NAME = "train_real_views.json"


def default_labels() -> Path:
    """The shipped labels: pairs of ``train-real/`` views registered by ``experiments/tuning-sets/self_labelled_pairs.py``."""
    return Path(str(resources.files("riga.data") / LABELS_NAME))


def read_labels(path: str | Path) -> list[dict]:
    """The labelled pairs of a labels file: dicts with ``source`` and ``target`` (paths under
    train-real/) and ``transform`` ((4, 4) float64 rigid, source -> target). Refuses a file
    that is not such a list, or a transform that is not a finite rigid motion."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"real-views: labels file {path} not found") from None
    except (OSError, ValueError) as e:
        raise InputError(f"real-views: cannot read the labels file {path}: {e}") from None
    pairs = doc.get("pairs") if isinstance(doc, dict) else None
    if not isinstance(pairs, list) or not pairs:
        raise InputError(f"real-views: {path} has no 'pairs' list")
    out = []
    for k, p in enumerate(pairs):
        try:
            T = np.asarray(p["transform"], dtype=np.float64)
            src, tgt = str(p["source"]), str(p["target"])
        except (KeyError, TypeError, ValueError):
            raise InputError(f"real-views: pair {k} of {path} needs source, target and a numeric transform") from None
        R = T[:3, :3] if T.shape == (4, 4) else None
        if (R is None or not np.all(np.isfinite(T)) or not np.allclose(T[3], [0, 0, 0, 1])
                or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0):
            raise InputError(f"real-views: pair {k} of {path} ({src} -> {tgt}): transform is not a 4x4 rigid motion")
        out.append({"source": src, "target": tgt, "transform": T})
    return out


def _shares(covered_s: np.ndarray, covered_t: np.ndarray, keep_s: np.ndarray, keep_t: np.ndarray,
            nn_s: np.ndarray, nn_t: np.ndarray) -> float:
    """min over the two clouds of the share of kept points whose nearest partner is kept (a
    lower bound of the overlap, cheap enough to bisect on: another partner within the radius
    may survive the cut where the nearest does not)."""
    ns, nt = int(keep_s.sum()), int(keep_t.sum())
    # a point without a partner has index len(other) from cKDTree; clamped, and masked by covered
    if ns == 0 or nt == 0:
        return 0.0
    a = np.count_nonzero(keep_s & covered_s & keep_t[np.minimum(nn_s, len(keep_t) - 1)]) / ns
    b = np.count_nonzero(keep_t & covered_t & keep_s[np.minimum(nn_t, len(keep_s) - 1)]) / nt
    return min(a, b)


def cut_view_pair(source: np.ndarray, target: np.ndarray, T: np.ndarray, rng: np.random.Generator, overlap: float,
                  region_radius: float = 2.5, overlap_radius: float = 0.03, min_points: int = 3000,
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """Cut two registered views to a pair of about ``overlap`` (module docstring, steps 2-3).

    Args:
        source: (N, 3) in its own frame; target: (M, 3); T: (4, 4) source -> target.
        overlap: the wished overlap r in (0, 1].
    Returns:
        source points (in the source's frame), target points, and the overlap reached (the
        smaller of the two shares of points with a partner within ``overlap_radius``, measured
        on the cut clouds; the bisection's cheaper bound puts it 0-0.02 above the wish).
    Raises:
        InputError: the views do not overlap, or no cut keeps ``min_points`` in both after 20 tries.
    """
    from scipy.spatial import cKDTree

    if not 0.0 < overlap <= 1.0:
        raise InputError(f"overlap must be in (0, 1], got {overlap}")
    moved = source @ T[:3, :3].T + T[:3, 3]
    d_s, _ = cKDTree(target).query(moved, distance_upper_bound=overlap_radius)
    anchors = np.flatnonzero(np.isfinite(d_s))
    if len(anchors) == 0:
        raise InputError("real-views: the two views do not overlap under their label")
    for _ in range(20):
        centre = moved[anchors[rng.integers(len(anchors))]]
        in_s = np.linalg.norm(moved - centre, axis=1) <= region_radius
        in_t = np.linalg.norm(target - centre, axis=1) <= region_radius
        if in_s.sum() < min_points or in_t.sum() < min_points:
            continue
        S, Tg = moved[in_s], target[in_t]
        d1, nn_s = cKDTree(Tg).query(S, distance_upper_bound=overlap_radius)
        d2, nn_t = cKDTree(S).query(Tg, distance_upper_bound=overlap_radius)
        cov_s, cov_t = np.isfinite(d1), np.isfinite(d2)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        xs, xt, c = S @ u, Tg @ u, float(centre @ u)
        lo, hi = -region_radius, region_radius  # h = hi keeps both balls whole
        ov = _shares(cov_s, cov_t, xs <= c + hi, xt >= c - hi, nn_s, nn_t)
        if ov > overlap:
            for _ in range(30):
                h = 0.5 * (lo + hi)
                if _shares(cov_s, cov_t, xs <= c + h, xt >= c - h, nn_s, nn_t) < overlap:
                    lo = h
                else:
                    hi = h
            h = hi
        else:
            h = region_radius
        keep_s, keep_t = xs <= c + h, xt >= c - h
        if keep_s.sum() < min_points or keep_t.sum() < min_points:
            continue
        S, Tg = S[keep_s], Tg[keep_t]
        ov = min(np.isfinite(cKDTree(Tg).query(S, distance_upper_bound=overlap_radius)[0]).mean(),
                 np.isfinite(cKDTree(S).query(Tg, distance_upper_bound=overlap_radius)[0]).mean())
        return source[np.flatnonzero(in_s)[keep_s]], Tg, float(ov)
    raise InputError(f"real-views: no cut with {min_points} points in both clouds within {region_radius:g} m")


@dataclass
class RealViewPairs:
    """An indexable set of pairs cut from two labelled real views (module docstring).

    root: the train-real folder (default ``$RIGA_DATA/train-real``); labels: a labels file
    (default: the shipped one); n: pairs; seed: pair i uses ``default_rng([seed, i, 0x71E5])``;
    overlap_range: r is drawn uniformly in it; preload_voxel: each view is thinned to this grid
    once, when first read (1 cm).
    """

    root: str | Path | None = None
    labels: str | Path | None = None
    n: int = 1000
    seed: int = 0
    overlap_range: tuple[float, float] = (0.1, 0.6)
    region_radius: float = 2.5
    overlap_radius: float = 0.03
    translation: float = 1.0
    preload_voxel: float = 0.01
    min_points: int = 3000
    deterministic: bool = True
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        from riga.paths import data_root

        self.root = Path(self.root) if self.root is not None else data_root() / "train-real"
        self.labels = Path(self.labels) if self.labels is not None else default_labels()
        self.overlap_range = overlap_range(self.overlap_range)
        self.pairs = read_labels(self.labels)
        missing = sorted({v for p in self.pairs for v in (p["source"], p["target"]) if not (self.root / v).is_file()})
        if missing:
            raise InputError(f"real-views: views not found under {self.root}: {', '.join(missing[:3])}")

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
        from riga.geometry.se3 import make_transform, random_rotation, transform_points

        if not 0 <= int(i) < len(self):
            raise IndexError(i)
        rng = np.random.default_rng([int(self.seed), int(i), 0x71E5])
        lab = self.pairs[int(rng.integers(len(self.pairs)))]
        a, b, T = lab["source"], lab["target"], lab["transform"]
        if rng.random() < 0.5:
            a, b, T = b, a, np.linalg.inv(T)
        r = float(rng.uniform(*self.overlap_range))
        src, tgt, reached = cut_view_pair(self.view(a), self.view(b), T, rng, r, self.region_radius,
                                          self.overlap_radius, self.min_points)
        d = rng.normal(size=3)
        M = make_transform(random_rotation(rng), d / np.linalg.norm(d) * rng.uniform(0.0, self.translation))
        return RegistrationPair(PointCloud(transform_points(M, src), sensor=M[:3, 3].copy()),
                                PointCloud(tgt, sensor=np.zeros(3)), T @ np.linalg.inv(M),
                                name=f"real-view-{i}:{a}->{b}", meta={"overlap": reached, "wished": r})


__all__ = ["RealViewPairs", "cut_view_pair", "read_labels", "default_labels", "LABELS_NAME"]
