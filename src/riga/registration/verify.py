"""Hypothesis verification: several candidate poses scored by what the whole clouds say (not
in the paper).

A consensus estimator ranks its hypotheses by correspondence inliers. On a near-symmetric
shape (an airplane, a long hall) the descriptors of the two symmetric halves agree, so the
flipped pose gathers as many correspondence inliers as the true one, or more, and wins. The
clouds themselves still tell the two apart, so each candidate is scored on them:

* ``fitness`` and ``rmse``: point-to-plane ICP from the candidate (coarse to fine, a few
  iterations at each of ``icp_scales`` × τ, so a rough hypothesis reaches its basin), then
  the share of source points with a target point within τ and the RMS of those distances
  (Open3D's fitness and inlier RMSE);
* ``normal_agreement``: of those matched points, the share whose sensor-oriented normals
  agree, ``(R n_s) · n_t > cos θ`` (both clouds' normals point at their own sensor);
* ``free_space``: the share of moved source points that lie more than a margin in front of
  the target surface along the target sensor's line of sight (space the target's sensor saw
  through, so nothing can be there), and the same for target points in the source's view.
  Lines of sight are binned on a cube map around each sensor, one pixel about two point
  spacings wide; empty pixels say nothing.

:func:`verify_hypotheses` keeps the candidate of the best score (``VerifyOptions.score``).
Candidates come from the estimator (:func:`sc2_hypotheses`: SC²'s best seeds; the node-pair
poses of :func:`riga.registration.estimators.local_hypotheses`) and from
:func:`flip_candidates`: the best pose turned 180° about each principal axis of the part of
the source it overlaps the target with.

The default score, ``visibility`` (fitness − 2 × free space, margin τ), was chosen on the
flipped pairs themselves (experiments/flip-analysis/README.md): on 192 ModelNet-protocol
object pairs of the shared meshes it took the ``object`` preset from 171 to 184 within 5°,
breaking 1, and on 36 far BALM LiDAR pairs the ``outdoor`` preset from 12 to 23, breaking
none. The fitness alone misses slid and quarter-turned hall poses (they keep floor, ceiling
and long walls on each other); sensor-oriented normals agree as well under wrong poses on
LiDAR and disagree under the true one on cropped object views, so neither ranks by default.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import torch
from scipy.spatial import cKDTree

from riga.config.estimation import VERIFY_SCORES as SCORES, VerifyOptions  # noqa: F401 (the options live with the config)
from riga.errors import InputError
from riga.geometry.normals import orient_normals
from riga.geometry.se3 import (axis_angle_to_matrix, make_transform, moments_rms_apart, point_moments,
                               rotate_vectors, transform_points, weighted_procrustes)
from riga.registration import sc2 as _sc2

# KD-tree queries here are many and small (a candidate's 1000 points): SciPy's worker threads
# cost more to start than they save (0.12 s of 0.44 s a pair on 2 cores), so they run on one
_WORKERS = 1



@dataclass
class HypothesisScore:
    """One candidate's scores. transformation: (4, 4) after the short ICP; fitness, rmse,
    normal_agreement, free_space as in the module docstring; score: the one that ranks."""

    index: int
    transformation: np.ndarray
    fitness: float
    rmse: float
    normal_agreement: float
    free_space: float
    score: float = 0.0


@dataclass
class VerifiedPose:
    """transformation: (4, 4), the winner after its short ICP (candidate 0 exactly as given
    when it wins); index: the winner's position in the candidates; scores: one per candidate,
    in their order; seconds: the verification's wall time."""

    transformation: np.ndarray
    index: int
    scores: list[HypothesisScore] = field(default_factory=list)
    seconds: float = 0.0


# ------------------------------------------------------------------ candidates


def flip_candidates(T: np.ndarray, points: np.ndarray, target: np.ndarray | None = None,
                    radius: float | None = None, search: int = 9, extent: float = 0.5,
                    angles_deg=(180.0,), min_points: int = 10, max_points: int = 400) -> list[np.ndarray]:
    """``T`` turned by 180° (each of ``angles_deg``) about each principal axis of the moved source.

    T: (4, 4) source -> target; points: (N, 3) source points; target: (M, 3) target points
    and ``radius``: when both are given, the axes are those of the moved source points with a
    target point within ``radius`` (the overlap; all points when fewer than ``min_points``),
    and each axis is placed where the flipped source fits the target best.

    A flip ``F`` turns about an axis through the centroid ``c`` of those points, ``F ∘ T``. A
    symmetric shape's axis runs through the whole shape's centre, not through the centroid of
    the partial overlap, and a wrongly placed axis moves the flip by twice the error: 0.1-0.4
    of an object's radius on the flipped ModelNet pairs, out of ICP's reach. So with a target
    the axis is moved across a ``search`` × ``search`` grid in the plane perpendicular to it
    (± ``extent`` of the overlap's half-extents along the other two axes), and the position
    where most of ``max_points`` evenly spaced source points land within ``radius`` of the
    target is kept (the first on a tie; ``search`` ≤ 1: the centroid).
    Returns 3 × len(angles_deg) (4, 4) poses: largest axis first, each axis's angles in order.
    A near-square room also turns by 90° (``angles_deg=(90, 180, 270)``).
    """
    T = _transform(T)
    src = _points(points, "points")
    P = transform_points(T, src)
    tree = None
    if target is not None and radius is not None:
        tree = cKDTree(_points(target, "target"))
        d, _ = tree.query(P, k=1, distance_upper_bound=float(radius), workers=_WORKERS)
        near = np.isfinite(d)
        if near.sum() >= min_points:
            P = P[near]
    c = P.mean(0)
    _, _, Vt = np.linalg.svd(P - c, full_matrices=False)
    half = np.abs((P - c) @ Vt.T).max(0)  # (3,) half-extents along the axes
    probe = transform_points(T, src[even_rows(len(src), max_points)])
    grid = np.linspace(-1.0, 1.0, int(search)) if search > 1 and tree is not None else np.zeros(1)
    out = []
    for k, R in ((k, axis_angle_to_matrix(Vt[k], np.radians(float(x)))) for k in range(3) for x in angles_deg):
        u, v = (j for j in range(3) if j != k)
        gu, gv = np.meshgrid(grid, grid, indexing="ij")
        centres = c + extent * (gu.reshape(-1, 1) * half[u] * Vt[u] + gv.reshape(-1, 1) * half[v] * Vt[v])
        best = 0
        if len(centres) > 1:  # the flipped probe points, x -> R x + (c' - R c'), for every centre c'
            moved = probe @ R.T
            shifts = centres - centres @ R.T  # (G, 3)
            d, _ = tree.query((moved[None] + shifts[:, None]).reshape(-1, 3), k=1,
                              distance_upper_bound=float(radius), workers=_WORKERS)
            best = int(np.isfinite(d).reshape(len(centres), -1).sum(1).argmax())
        cc = centres[best]
        out.append(make_transform(R, cc - R @ cc) @ T)
    return out


@dataclass
class Sc2Hypotheses:
    """SC²'s hypotheses, in its own order (most node pairs with an inlier when grouped, then
    most inliers, then the smaller truncated residual sum, then seed rank).

    transformations: (H, 4, 4), each refined as SC² refines its winner (Procrustes rounds on
    its inliers over all correspondences), so the first is ``sc2_consensus``'s pose;
    inliers: (H,) inliers of the unrefined hypothesis over the correspondences SC² used;
    seeds: (H,) the seed (index into the input) each hypothesis grew from.
    """

    transformations: np.ndarray
    inliers: np.ndarray
    seeds: np.ndarray


def sc2_hypotheses(src: np.ndarray, tgt: np.ndarray, confidence: np.ndarray | None = None, *,
                   inlier_threshold: float = 0.1, num_seeds: int = 100, k1: int = 30, k2: int = 20,
                   max_correspondences: int = _sc2.MAX_CORRESPONDENCES, refine_iterations: int = 5, seed: int = 0,
                   groups: np.ndarray | None = None, top: int = 5, distinct: float | None = None) -> Sc2Hypotheses:
    """The ``top`` best of :func:`riga.registration.sc2.sc2_consensus`'s seed hypotheses.

    Same arguments as ``sc2_consensus`` (the same steps, from its own functions); ``distinct``:
    a refined hypothesis whose RMS distance to an earlier kept one over the source
    correspondences is below this is skipped (default ``inlier_threshold``; 0 keeps all).
    The first is ``sc2_consensus``'s pose. src, tgt: (C, 3); confidence, groups: (C,).
    """
    src, tgt = _sc2.check_correspondences(src, tgt)
    if top < 1 or inlier_threshold <= 0 or num_seeds < 1 or k2 < 3 or k1 < k2 or max_correspondences < 3:
        raise InputError(f"sc2_hypotheses needs top >= 1, inlier_threshold > 0, num_seeds >= 1, k1 >= k2 >= 3 and "
                         f"max_correspondences >= 3; got {top}, {inlier_threshold}, {num_seeds}, {k1}, {k2}, "
                         f"{max_correspondences}")
    for name, x in (("confidence", confidence), ("groups", groups)):
        if x is not None and np.shape(x) != (len(src),):
            raise InputError(f"{name} must have shape ({len(src)},), got {np.shape(x)}")
    used = _sc2.subsample(confidence, len(src), int(max_correspondences), seed)
    s, q = src[used], tgt[used]
    g = None if groups is None else np.asarray(groups)[used]
    R, t, seeds = _sc2.seed_stage(s, q, g, inlier_threshold, num_seeds, k1, k2)  # the consensus's own, when it ran
    res = np.linalg.norm(np.einsum("sij,cj->sci", R, s) + t[:, None] - q[None], axis=-1)
    inl = res < inlier_threshold
    counts = inl.sum(1)
    keys = [np.arange(len(seeds)), np.where(inl, res, inlier_threshold).sum(1), -counts]
    if g is not None:
        _, gi = np.unique(g, return_inverse=True)
        hit = np.zeros((len(seeds), int(gi.max()) + 1), dtype=bool)
        rows, cols = np.nonzero(inl)
        hit[rows, gi[cols]] = True
        keys.append(-hit.sum(1))
    order = np.lexsort(tuple(keys))
    tol = float(inlier_threshold if distinct is None else distinct)
    S_all, T_all = torch.as_tensor(src), torch.as_tensor(tgt)
    spread = point_moments(src)  # the RMS distances of poses over src, in O(1) each
    kept, kept_i = [], []
    for i in order:
        raw = make_transform(R[i], t[i])
        if tol > 0 and any(moments_rms_apart(raw, K, spread) < tol for K in kept):
            continue  # refining it would only bring it nearer the pose it already matches
        Rb, tb = torch.as_tensor(np.array(R[i])), torch.as_tensor(np.array(t[i]))
        for _ in range(int(refine_iterations)):
            m = ((S_all @ Rb.T + tb) - T_all).norm(dim=-1) < inlier_threshold
            if int(m.sum()) < 3:
                break
            Rb, tb = weighted_procrustes(S_all[m], T_all[m])
        P = make_transform(Rb.numpy(), tb.numpy())
        if tol > 0 and any(moments_rms_apart(P, K, spread) < tol for K in kept):
            continue
        kept.append(P)
        kept_i.append(int(i))
        if len(kept) >= top:
            break
    kept_i = np.asarray(kept_i, dtype=np.int64)
    return Sc2Hypotheses(np.stack(kept), counts[kept_i], used[seeds[kept_i]])


# ------------------------------------------------------------------ scores


class _Icp:
    """Open3D point-to-plane ICP of one (N, 3) ``source`` point set onto (M, 3) ``target`` with
    its normals from many starting poses (the Open3D clouds built once), and each pose's
    fitness and inlier RMSE from ``tree``, a KD-tree of the target built once (Open3D's
    ``evaluate_registration`` builds one on every call: 18 of 200 ms a LiDAR pair; None: the
    ICP only)."""

    def __init__(self, source: np.ndarray, target: np.ndarray, target_normals: np.ndarray,
                 tree: cKDTree | None = None):
        import open3d as o3d

        self.reg = o3d.pipelines.registration
        self.points = np.asarray(source, dtype=np.float64)
        self.s = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(self.points))
        self.t = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(target, dtype=np.float64)))
        self.t.normals = o3d.utility.Vector3dVector(np.asarray(target_normals, dtype=np.float64))
        self.tree = tree

    def step(self, T: np.ndarray, radius: float, iterations: int) -> np.ndarray:
        # stops once an iteration changes the fitness and RMSE by under 0.01 %: the scores
        # compare candidates, a last sub-millimetre of convergence does not change them
        crit = self.reg.ICPConvergenceCriteria(relative_fitness=1e-4, relative_rmse=1e-4, max_iteration=int(iterations))
        r = self.reg.registration_icp(self.s, self.t, float(radius), T, self.reg.TransformationEstimationPointToPlane(),
                                      crit)
        return np.asarray(r.transformation, dtype=np.float64).copy()

    def evaluate(self, T: np.ndarray, threshold: float) -> tuple[float, float]:
        """(fitness, rmse): the share of source points with a target point within ``threshold``
        and the RMS of those distances (0 when none), as Open3D's ``evaluate_registration``."""
        d, _ = self.tree.query(transform_points(T, self.points), k=1, distance_upper_bound=float(threshold),
                               workers=_WORKERS)
        hit = d[np.isfinite(d)]
        return float(len(hit) / len(d)), float(np.sqrt(np.mean(hit * hit))) if len(hit) else 0.0


def _in_threads(fn, items: list) -> list:
    """``[fn(x) for x in items]``, in two threads where torch may use two (``RIGA_THREADS``):
    Open3D's ICP leaves Python's lock while it runs, and its calls are short, so two at a time
    fill the cores better than one call's own threads (0.09 s against 0.13 s for 40 calls).
    Each call is independent of the others, so the results are the same either way."""
    if torch.get_num_threads() < 2 or len(items) < 2:
        return [fn(x) for x in items]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        return list(pool.map(fn, items))


def normal_agreement(T: np.ndarray, source: np.ndarray, source_normals: np.ndarray, target: np.ndarray,
                     target_normals: np.ndarray, radius: float, angle_deg: float = 45.0,
                     tree: cKDTree | None = None) -> tuple[float, float]:
    """(fitness, agreement) of pose ``T``: the share of (N, 3) ``source`` points with a
    (M, 3) ``target`` point within ``radius``, and of those the share whose normals agree,
    ``(R n_s) · n_t > cos(angle)`` for the nearest target point (normals as given: orient
    both toward their sensors first). Agreement is 0 when nothing matches."""
    T = _transform(T)
    tree = cKDTree(target) if tree is None else tree
    d, j = tree.query(transform_points(T, source), k=1, distance_upper_bound=float(radius), workers=_WORKERS)
    hit = np.isfinite(d)
    if not hit.any():
        return 0.0, 0.0
    dots = np.einsum("ij,ij->i", rotate_vectors(T[:3, :3], source_normals[hit]), target_normals[j[hit]])
    return float(hit.mean()), float(np.mean(dots > np.cos(np.radians(angle_deg))))


def _cube_keys(directions: np.ndarray, pixel: float) -> np.ndarray:
    """(N, 3) non-zero directions -> (N,) int64 cube-map pixel keys, pixels ``pixel`` wide
    (in tangent units, about radians near each face's centre)."""
    a = np.abs(directions)
    face = a.argmax(1)
    rows = np.arange(len(directions))
    major = a[rows, face]
    sign = directions[rows, face] > 0
    u = directions[rows, (face + 1) % 3] / major
    v = directions[rows, (face + 2) % 3] / major
    n = int(np.ceil(2.0 / pixel))
    iu = np.clip(((u + 1.0) * 0.5 * n).astype(np.int64), 0, n - 1)
    iv = np.clip(((v + 1.0) * 0.5 * n).astype(np.int64), 0, n - 1)
    return ((face * 2 + sign) * n + iu) * n + iv


class RangeImage:
    """The nearest surface a sensor saw in each direction: a cube map of first-return ranges.

    points: (M, 3) what the sensor saw; sensor: (3,) where it was, same frame; pixel_spacings:
    pixel width in median angular spacings of the points (their nearest-neighbour distance
    over their range); nn_distance: (M,) each point's distance to its nearest other point when
    known (the normals' neighbour query finds it: ``PreparedCloud.spacing``), else found here.
    """

    def __init__(self, points: np.ndarray, sensor: np.ndarray, pixel_spacings: float = 2.0,
                 nn_distance: np.ndarray | None = None):
        P = _points(points, "points")
        self.sensor = np.asarray(sensor, dtype=np.float64).reshape(3)
        v = P - self.sensor
        r = np.linalg.norm(v, axis=1)
        ok = r > 0
        if nn_distance is not None and np.shape(nn_distance) != (len(P),):
            raise InputError(f"nn_distance must have shape ({len(P)},), got {np.shape(nn_distance)}")
        v, r, P = v[ok], r[ok], P[ok]
        if len(P) < 2:
            raise InputError("a range image needs at least 2 points away from the sensor")
        if nn_distance is None or not ok.all():  # a point at the sensor leaves: the nearest ones may change
            nn_distance = cKDTree(P).query(P, k=2, workers=_WORKERS)[0][:, 1]
        spacing = float(np.median(nn_distance / r))
        self.pixel = max(float(pixel_spacings) * spacing, 1e-9)
        keys = _cube_keys(v, self.pixel)
        order = np.lexsort((r, keys))
        keys, r = keys[order], r[order]
        first = np.concatenate([[True], keys[1:] != keys[:-1]])
        self.keys, self.ranges = keys[first], r[first]

    def in_front(self, points: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """For (N, 3) points: (seen (N,) bool: the pixel holds a return; in_front (N,) bool:
        nearer the sensor than that return by more than ``margin``)."""
        v = _points(points, "points") - self.sensor
        r = np.linalg.norm(v, axis=1)
        seen = np.zeros(len(v), dtype=bool)
        front = np.zeros(len(v), dtype=bool)
        ok = r > 0
        if not ok.any():
            return seen, front
        k = _cube_keys(v[ok], self.pixel)
        i = np.clip(np.searchsorted(self.keys, k), 0, len(self.keys) - 1)
        hit = self.keys[i] == k
        idx = np.flatnonzero(ok)
        seen[idx] = hit
        front[idx] = hit & (r[ok] < self.ranges[i] - margin)
        return seen, front


def free_space(T: np.ndarray, source: np.ndarray, target_view: RangeImage, target: np.ndarray,
               source_view: RangeImage, margin: float) -> float:
    """The share of points in space the other cloud's sensor saw through, both ways, under
    pose ``T``: (source points moved by T in front of the target's first returns + target
    points moved by T⁻¹ in front of the source's) over the points that land in a pixel with a
    return. source: (N, 3), target: (M, 3); the views are :class:`RangeImage` of each cloud."""
    T = _transform(T)
    Ti = np.linalg.inv(T)
    s1, f1 = target_view.in_front(transform_points(T, source), margin)
    s2, f2 = source_view.in_front(transform_points(Ti, target), margin)
    seen = int(s1.sum() + s2.sum())
    return float((f1.sum() + f2.sum()) / seen) if seen else 0.0


def rank_value(s: HypothesisScore, score: str, free_space_weight: float = 2.0) -> float:
    """The value ``score`` (a name in :data:`SCORES`) ranks a candidate by, higher better."""
    consistent = s.fitness * s.normal_agreement
    w = float(free_space_weight)
    return {"fitness": s.fitness, "normals": consistent, "visibility": s.fitness - w * s.free_space,
            "combined": consistent - w * s.free_space}[score]


def score_candidates(candidates, source_points: np.ndarray, source_normals: np.ndarray, source_sensor,
                     target_points: np.ndarray, target_normals: np.ndarray, target_sensor,
                     options: VerifyOptions, spacings=(None, None)) -> list[HypothesisScore]:
    """Every score of every candidate (module docstring), in the candidates' order.

    candidates: (4, 4) poses source -> target; source_points, source_normals: (N, 3);
    target_points, target_normals: (M, 3); sensors: (3,) in each cloud's own frame, or None
    when unknown (a scanner's cloud has its sensor at its origin: pass zeros). Normals of any
    sign: they are oriented toward their sensor here. Without both sensors there is no line of
    sight: the free-space share is 0 and the normals are compared as given. spacings: the
    (N,) and (M,) nearest-neighbour distances of the clouds where known (``PreparedCloud.spacing``),
    for their range images; the scores are the same without them.
    """
    o = options
    cands = [_transform(T) for T in candidates]
    if not cands:
        raise InputError("verification needs at least one candidate pose")
    sp, tp = _points(source_points, "source_points"), _points(target_points, "target_points")
    sn, tn = _normals(source_normals, sp, "source_normals"), _normals(target_normals, tp, "target_normals")
    ss, ts = _sensor(source_sensor, "source_sensor"), _sensor(target_sensor, "target_sensor")
    if ss is not None:
        sn = orient_normals(sp, sn, "sensor", ss)
    if ts is not None:
        tn = orient_normals(tp, tn, "sensor", ts)
    sight = ss is not None and ts is not None
    rs, rt = even_rows(len(sp), o.max_points), even_rows(len(tp), o.max_points)
    src_view = RangeImage(sp, ss, o.pixel_spacings, spacings[0]) if sight else None
    tgt_view = RangeImage(tp, ts, o.pixel_spacings, spacings[1]) if sight else None
    tree = cKDTree(tp)
    tau = float(o.threshold)
    icp = _Icp(sp[rs], tp, tn, tree)
    rc = even_rows(len(tp), o.coarse_target_points)
    coarse = icp if len(rc) == len(tp) else _Icp(sp[rs], tp[rc], tn[rc])  # every radius but the last
    probe = point_moments(sp[rs][even_rows(len(rs), 200)])
    poses, rep = list(cands), list(range(len(cands)))  # rep: the candidate whose ICP stands for each
    radii = [x * tau for x in o.icp_scales] if o.icp_iterations > 0 else []
    for last, radius in ((k == len(radii) - 1, r) for k, r in enumerate(radii)):
        kept: list[int] = []
        reps = sorted(set(rep))
        run = icp if last else coarse
        for i, T in zip(reps, _in_threads(lambda i: run.step(poses[i], radius, o.icp_iterations), reps)):
            poses[i] = T
            # candidates that ICP has brought together share the remaining passes and the scores
            same = next((k for k in kept if moments_rms_apart(poses[i], poses[k], probe) < 0.25 * tau), None)
            if same is None:
                kept.append(i)
            else:
                rep = [same if r == i else r for r in rep]
    scored: dict[int, HypothesisScore] = {}
    for i in sorted(set(rep)):
        Ti = poses[i]
        fit, rmse = icp.evaluate(Ti, tau)
        _, agree = normal_agreement(Ti, sp[rs], sn[rs], tp, tn, tau, o.normal_angle_deg, tree)
        fs = free_space(Ti, sp[rs], tgt_view, tp[rt], src_view, o.free_space_margin * tau) if sight else 0.0
        scored[i] = HypothesisScore(i, Ti, fit, rmse, agree, fs)
        scored[i].score = rank_value(scored[i], o.score, o.free_space_weight)
    return [replace(scored[r], index=i) for i, r in enumerate(rep)]


def verify_hypotheses(candidates, source_points: np.ndarray, source_normals: np.ndarray, source_sensor,
                      target_points: np.ndarray, target_normals: np.ndarray, target_sensor,
                      options: VerifyOptions | None = None, spacings=(None, None)) -> VerifiedPose:
    """The candidate the clouds support best (:func:`score_candidates`, ranked by
    ``options.score``; the first candidate, the estimator's pose, stays unless another beats
    it by more than ``options.keep_margin``). Arguments as :func:`score_candidates`."""
    t0 = time.perf_counter()
    o = options or VerifyOptions()
    scores = score_candidates(candidates, source_points, source_normals, source_sensor, target_points,
                              target_normals, target_sensor, o, spacings)
    best = min(range(len(scores)), key=lambda i: (-scores[i].score, scores[i].rmse, i))
    if best != 0 and scores[best].score <= scores[0].score + o.keep_margin:
        best = 0
    T = np.asarray(candidates[0], dtype=np.float64) if best == 0 else scores[best].transformation
    return VerifiedPose(T, best, scores, time.perf_counter() - t0)


class HypothesisVerifier:
    """:func:`verify_hypotheses` with its options, for a pipeline stage: candidates from the
    estimator's hypotheses plus the flips of the first (``options.flip_angles_deg``).

        verifier = HypothesisVerifier(VerifyOptions(threshold=0.03))
        verified = verifier([T_best, *other_hypotheses], src, src_normals, src_sensor,
                            tgt, tgt_normals, tgt_sensor)
    """

    def __init__(self, options: VerifyOptions | None = None):
        self.options = options or VerifyOptions()

    def candidates(self, hypotheses, source_points: np.ndarray, target_points: np.ndarray) -> list[np.ndarray]:
        """``hypotheses`` (best first), then the first's flips (placed at 2τ)."""
        hyps = [_transform(T) for T in hypotheses]
        if not hyps:
            raise InputError("verification needs at least one candidate pose")
        o = self.options
        if o.flip_angles_deg:
            hyps += flip_candidates(hyps[0], source_points, target_points, 2.0 * o.threshold, o.flip_search,
                                    angles_deg=o.flip_angles_deg)
        return hyps

    def __call__(self, hypotheses, source_points, source_normals, source_sensor, target_points, target_normals,
                 target_sensor, spacings=(None, None)) -> VerifiedPose:
        """:func:`verify_hypotheses` of :meth:`candidates`; ``seconds`` counts the flips too."""
        t0 = time.perf_counter()
        cands = self.candidates(hypotheses, source_points, target_points)
        v = verify_hypotheses(cands, source_points, source_normals, source_sensor, target_points,
                              target_normals, target_sensor, self.options, spacings)
        v.seconds = time.perf_counter() - t0
        return v


# ------------------------------------------------------------------ checks


def _transform(T) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise InputError(f"a candidate pose must be a finite (4, 4) matrix, got shape {T.shape}")
    return T


def _points(x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or len(x) == 0 or not np.isfinite(x).all():
        raise InputError(f"{name} must be a non-empty finite (N, 3) array, got shape {x.shape}")
    return x


def _normals(n, points: np.ndarray, name: str) -> np.ndarray:
    n = np.asarray(n, dtype=np.float64) if n is not None else None
    if n is None or n.shape != points.shape or not np.isfinite(n).all():
        raise InputError(f"{name} must be finite and of shape {points.shape}")
    return n


def _sensor(x, name: str) -> np.ndarray | None:
    if x is None:
        return None
    v = np.asarray(x, dtype=np.float64).reshape(-1)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise InputError(f"{name} must be 3 finite numbers or None, got {x!r}")
    return v


def even_rows(n: int, cap: int) -> np.ndarray:
    """Evenly spaced rows, at most ``cap`` of ``n`` (all when cap is 0): a moved copy of a
    cloud gets the same rows."""
    if cap <= 0 or n <= cap:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, cap).round().astype(np.int64))
