"""Descriptors coloured by a joint 3-D t-SNE (paper Fig. 2 and 8).

How the colours are made (``tsne_colors``):

1. Both clouds' descriptors are stacked and ONE embedding is computed for both, so
   that matching regions of source and target get the same colour.
2. t-SNE is quadratic-ish and slow in 3-D, so it runs on a fixed seeded subset of at most
   ``max_points`` descriptors drawn from the stack. Near-duplicate descriptors (closer
   than ``dedupe_tol`` x the median nearest-neighbour distance of the subset) are kept
   once: two copies of the same descriptor must not get two (slightly different)
   embedding positions.
3. Every point, embedded or not, takes the embedding of its nearest embedded descriptor
   in descriptor space (1-nearest-neighbour assignment, Euclidean), so identical
   descriptors get bit-identical colours and the colouring is a function of the
   descriptor alone.
4. Each embedding axis is mapped to [0, 1] by a robust min/max (the 1st and 99th
   percentiles over both clouds, clipped) and read as R, G, B.

Deterministic for a given ``seed`` (subset, t-SNE ``random_state`` and PCA init).
"""

from __future__ import annotations

import numpy as np

from riga.errors import InputError
from riga.viz.render import (
    DEFAULT_DPI,
    DEFAULT_SIZE,
    MAX_POINTS,
    _fontsize,
    _frame_axes,
    _marker_size,
    as_points,
    as_transform,
    draw_points,
    new_figure,
    parse_size,
    pca_frame,
    resolve_views,
    side_by_side,
    subsample,
    transform_points,
    view_basis,
)

TSNE_POINTS = 3000


def _as_desc(x, name: str) -> np.ndarray:
    d = np.asarray(x, dtype=np.float64)
    if d.ndim != 2 or len(d) == 0 or d.shape[1] == 0:
        raise InputError(f"{name} must be a non-empty (N, c) array of descriptors, got shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise InputError(f"{name} has non-finite values")
    return d


def _nearest(queries: np.ndarray, refs: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Row of the nearest ``refs`` row for every query (exact, brute force, chunked)."""
    rn = np.einsum("ij,ij->i", refs, refs)
    out = np.empty(len(queries), dtype=np.int64)
    for i in range(0, len(queries), chunk):
        q = queries[i:i + chunk]
        d2 = rn[None, :] - 2.0 * (q @ refs.T)  # |q|^2 is constant per row
        out[i:i + chunk] = np.argmin(d2, axis=1)
    return out


def _dedupe(X: np.ndarray, rtol: float) -> np.ndarray:
    """Positions of the rows of ``X`` to keep, dropping later near-duplicates."""
    from scipy.spatial import cKDTree

    if len(X) < 2:
        return np.arange(len(X))
    tree = cKDTree(X)
    d, _ = tree.query(X, k=2)
    pos = d[:, 1][d[:, 1] > 0]
    scale = float(np.median(pos)) if len(pos) else 0.0
    tol = rtol * scale
    keep = np.ones(len(X), dtype=bool)
    if np.any(d[:, 1] <= tol):
        for i, j in sorted(tree.query_pairs(tol, p=2.0, output_type="set")):  # i < j
            if keep[i]:
                keep[j] = False
    return np.flatnonzero(keep)


def embed(desc: np.ndarray, seed: int = 0, max_points: int = TSNE_POINTS, perplexity: float = 30.0,
          dedupe_tol: float = 1e-2, max_iter: int | None = None, n_threads: int | None = 1) -> np.ndarray:
    """(N, 3) t-SNE coordinates for every row of ``desc`` (subset + 1-NN; see module doc).

    ``n_threads``: OpenMP/BLAS threads of the t-SNE (default 1: on shared or small
    machines OpenMP threads that wait for busy cores make it many times slower; None
    leaves the libraries' default).
    """
    from sklearn.manifold import TSNE
    from threadpoolctl import threadpool_limits

    X = _as_desc(desc, "descriptors")
    if not (isinstance(max_points, (int, np.integer)) and max_points >= 5):
        raise InputError(f"max_points must be an integer >= 5, got {max_points!r}")
    rng = np.random.default_rng(seed)
    sub = np.sort(rng.permutation(len(X))[:max_points])
    sub = sub[_dedupe(X[sub], dedupe_tol)]
    if len(sub) < 5:
        # (almost) all descriptors equal: one colour for all
        return np.zeros((len(X), 3))
    perp = float(min(perplexity, max(1.0, (len(sub) - 1) / 3.0)))
    kw = {} if max_iter is None else {"max_iter": int(max_iter)}
    with threadpool_limits(limits=n_threads):
        Y_sub = TSNE(n_components=3, random_state=seed, init="pca", perplexity=perp, **kw).fit_transform(X[sub])
    return np.asarray(Y_sub, dtype=np.float64)[_nearest(X, X[sub])]


def to_rgb(Y: np.ndarray, robust: tuple[float, float] = (1.0, 99.0)) -> np.ndarray:
    """(N, 3) in [0, 1]: each axis scaled by its ``robust`` percentiles, clipped."""
    lo, hi = np.percentile(Y, robust, axis=0)
    return np.clip((Y - lo) / np.maximum(hi - lo, 1e-12), 0.0, 1.0)


def tsne_colors(desc_src, desc_tgt, seed: int = 0, max_points: int = TSNE_POINTS, perplexity: float = 30.0,
                robust: tuple[float, float] = (1.0, 99.0), dedupe_tol: float = 1e-2,
                max_iter: int | None = None, n_threads: int | None = 1) -> tuple[np.ndarray, np.ndarray]:
    """RGB colours of both clouds' descriptors from ONE joint 3-D t-SNE.

    Args:
        desc_src, desc_tgt: (N, c) and (M, c) descriptors (e.g. ``Descriptors.point_desc``).
        seed: seeds the subset and sklearn's ``TSNE(random_state=seed, init="pca")``.
        max_points: size of the embedded subset drawn from both clouds together; every
            other point takes the colour of its nearest embedded descriptor.
        robust: percentiles used as min/max of each axis (over both clouds).
        dedupe_tol: near-duplicates within this fraction of the median neighbour distance
            are embedded once.
        max_iter: t-SNE iterations (sklearn's default 1000 when None, at least 250).
        n_threads: threads of the t-SNE (see :func:`embed`).
    Returns:
        (rgb_src (N, 3), rgb_tgt (M, 3)) in [0, 1]; identical descriptors get identical
        colours, and the same inputs and seed give the same colours.
    """
    a = _as_desc(desc_src, "source descriptors")
    b = _as_desc(desc_tgt, "target descriptors")
    if a.shape[1] != b.shape[1]:
        raise InputError(f"source descriptors have {a.shape[1]} channels, target {b.shape[1]}")
    rgb = to_rgb(embed(np.concatenate([a, b]), seed, max_points, perplexity, dedupe_tol, max_iter, n_threads), robust)
    return rgb[:len(a)], rgb[len(a):]


def render_tsne_pair(src_points, tgt_points, rgb_src, rgb_tgt, transform=None, views=("top",),
                     size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI, max_points: int | None = MAX_POINTS, seed: int = 0,
                     title: str | None = None, shade: float = 0.2):
    """Both clouds side by side coloured by t-SNE (source left, target right).

    The source is first moved by ``transform`` (source -> target) so both are seen from
    the same viewpoint, as in the paper; one row per view (from the target's PCA).
    """
    src = as_points(src_points, "source points")
    tgt = as_points(tgt_points, "target points")
    cs = np.asarray(rgb_src, dtype=np.float64)
    ct = np.asarray(rgb_tgt, dtype=np.float64)
    if cs.shape != src.shape or ct.shape != tgt.shape:
        raise InputError(f"colours {cs.shape} / {ct.shape} do not match points {src.shape} / {tgt.shape}")
    T = None if transform is None else as_transform(transform)
    si, ti = subsample(len(src), max_points, seed), subsample(len(tgt), max_points, seed + 1)
    src, cs, tgt, ct = transform_points(T, src[si]), cs[si], tgt[ti], ct[ti]
    views = resolve_views(views)
    w, h = parse_size(size)
    fs = _fontsize(size)
    fig = new_figure(size, dpi)
    centre, frame = pca_frame(tgt)
    top = 1 - (1.8 * fs + (1.8 * fs if title else 0.0)) / h
    gs = fig.add_gridspec(len(views), 1, left=0.01, right=0.99, bottom=0.01, top=top, hspace=0.1)
    for r, view in enumerate(views):
        name, B = view_basis(frame, view)
        ax = fig.add_subplot(gs[r, 0])
        ps, pt = side_by_side(src, tgt, centre, B)
        xyz = np.concatenate([ps, pt])
        draw_points(ax, xyz, np.concatenate([cs, ct]), _marker_size(len(xyz) * 0.5, min(w / 2, h / len(views)), dpi),
                    shade)
        _frame_axes(ax, xyz[:, :2])
        aligned = "aligned" if T is not None else "input pose"
        ax.set_title(f"t-SNE of descriptors · source ({aligned}) left, target right · {name} view",
                     fontsize=fs, pad=3)
    if title:
        fig.suptitle(title, fontsize=fs * 1.1, y=0.995, va="top")
    return fig
