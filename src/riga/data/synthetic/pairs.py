"""Registration pairs from the virtual scanner: indoor fragment pairs, object view pairs, a data set.

Overlap of indoor pairs is the Predator definition: the fraction of *source* points that
have a target point within 3.75 cm after the ground-truth transform (``meta["overlap_target"]``
holds the same fraction for the target). Transforms follow ``x_target = R @ x_source + t``.
"""

from __future__ import annotations

import math
from typing import Iterator, Sequence

import numpy as np

from riga.data.pair import RegistrationPair
from riga.data.synthetic.cameras import (
    _free, _view_ok, camera_pose_from_angles, look_at_pose, random_camera_pose, random_trajectory,
)
from riga.data.synthetic.fragments import OVERLAP_RADIUS, VOXEL, make_fragment
from riga.data.synthetic.objects import make_object, normalize_mesh
from riga.data.synthetic.raycast import RayScene, as_scene, sample_surface
from riga.data.synthetic.rooms import ROOM_SHELL_TRIANGLES, make_room
from riga.data.synthetic.sensor import DepthNoise, Intrinsics, KINECT, scan
from riga.errors import DataGenerationError, InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.overlap import overlap_ratio
from riga.geometry.sampling import voxel_downsample
from riga.geometry.se3 import (
    axis_angle_to_matrix,
    euler_to_matrix,
    inverse_transform,
    make_transform,
    random_rotation,
    transform_points,
)


# ----------------------------------------------------------------------------- pairs


def _seed_rng(seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (tuple, list)):
        return np.random.default_rng(np.random.SeedSequence([int(s) for s in seed]))
    return np.random.default_rng(seed)


def _proxy(sc: RayScene, poses: np.ndarray, K: Intrinsics, voxel: float) -> np.ndarray:
    """Cheap noise-free low-resolution world-frame version of a fragment (3 views at 1/4 res)."""
    Kp = K.scaled(0.25)
    sel = sorted({0, len(poses) // 2, len(poses) - 1})
    nz = DepthNoise.none()
    pts = [scan(sc, poses[i], Kp, nz, 0, frame="world").points for i in sel]
    P = np.concatenate(pts)
    return P[voxel_downsample(P, voxel)]


def make_indoor_pair(
    seed=0,
    overlap_range: tuple[float, float] = (0.3, 1.0),
    n_views: int = 10,
    room=None,
    intrinsics: Sequence[float] = KINECT,
    noise: DepthNoise | None = None,
    voxel: float = VOXEL,
    max_points: int = 30000,
    overlap_radius: float = OVERLAP_RADIUS,
    n_candidates: int = 12,
    max_rounds: int = 12,
    with_normals: bool = False,
    room_kwargs: dict | None = None,
    resolution_scale: float = 0.5,
) -> RegistrationPair:
    """A 3DMatch-like pair of fused fragments from one synthetic room.

    Two camera trajectories of ``n_views`` frames are drawn in the room (``room``: a
    mesh or :class:`RayScene`, else :func:`make_room` from the seed); each becomes a
    fragment in its own first-camera frame (sensor at the origin). The second
    trajectory's start is drawn near the first one; among ``n_candidates`` such draws
    the one whose cheap proxy overlap is nearest a target drawn uniformly in
    ``overlap_range`` is rendered, and it is kept only when the measured overlap
    (Predator definition, see the module docstring) falls in ``overlap_range``.
    Use ``(0.1, 0.3)`` for 3DLoMatch-like pairs. Views are rendered at
    ``resolution_scale`` of the camera resolution (see :func:`make_fragment`).

    The source is the second fragment, the target the first; ``transform`` maps
    source into target. ``meta`` records the seed, the camera poses, both overlap
    fractions and the number of views.
    """
    rng = _seed_rng(seed)
    lo_ov, hi_ov = overlap_range
    if not 0 <= lo_ov < hi_ov <= 1:
        raise InputError(f"overlap_range must satisfy 0 <= lo < hi <= 1, got {overlap_range}")
    K = Intrinsics(*intrinsics)
    sc = as_scene(room) if room is not None else as_scene(make_room(rng, **(room_kwargs or {})), ROOM_SHELL_TRIANGLES)
    spread = 1.0 if lo_ov >= 0.3 else 1.8
    for _round in range(max_rounds):
        pose_a, angles_a = random_camera_pose(sc, rng, intrinsics=K)
        try:
            traj_a = random_trajectory(sc, rng, n_views, start=(pose_a, angles_a), intrinsics=K)
        except DataGenerationError:  # boxed-in start pose: draw another one in the next round
            continue
        proxy_a = _proxy(sc, traj_a, K, voxel)
        want = rng.uniform(lo_ov, hi_ov)
        cands = []
        for _c in range(n_candidates):
            pa = pose_a[:3, 3]
            r = abs(rng.normal(0, spread))
            hd = rng.uniform(-math.pi, math.pi)
            pb = pa + np.array([r * math.cos(hd), r * math.sin(hd), rng.normal(0, 0.15)])
            yaw = angles_a[0] + rng.normal(0, math.radians(35 * spread))
            pitch = float(np.clip(angles_a[1] + rng.normal(0, math.radians(10)), math.radians(-50), math.radians(10)))
            roll = math.radians(rng.normal(0, 3))
            if not _free(sc, pb, 0.4)[0]:
                continue
            pose_b = camera_pose_from_angles(pb, yaw, pitch, roll)
            if not _view_ok(sc, pose_b, K, 0.8, 1.0, 4.5):
                continue
            try:
                traj_b = random_trajectory(sc, rng, n_views, start=(pose_b, (yaw, pitch, roll)), intrinsics=K, max_tries=5)
            except DataGenerationError:
                continue
            proxy_b = _proxy(sc, traj_b, K, voxel)
            ov = overlap_ratio(proxy_b, proxy_a, None, overlap_radius)
            cands.append((abs(ov - want), ov, traj_b))
        cands.sort(key=lambda c: c[0])
        margin = 0.1 * (hi_ov - lo_ov) + 0.03
        tgt = None
        for _score, ov_proxy, traj_b in cands[:3]:
            if not (lo_ov - margin <= ov_proxy <= hi_ov + margin):
                continue
            if tgt is None:  # the target fragment is rendered once per round
                tgt = make_fragment(sc, traj_a, K, noise, rng, voxel, max_points, with_normals, resolution_scale)
            src = make_fragment(sc, traj_b, K, noise, rng, voxel, max_points, with_normals, resolution_scale)
            T = inverse_transform(traj_a[0]) @ traj_b[0]
            ov = overlap_ratio(src.points, tgt.points, T, overlap_radius)
            if lo_ov <= ov <= hi_ov and len(src) > 100 and len(tgt) > 100:
                ov_t = overlap_ratio(tgt.points, src.points, inverse_transform(T), overlap_radius)
                name = f"synthetic-indoor-{seed if not isinstance(seed, np.random.Generator) else 'rng'}"
                return RegistrationPair(
                    source=src, target=tgt, transform=T, overlap=ov, name=name,
                    meta={"kind": "indoor", "seed": seed if not isinstance(seed, np.random.Generator) else None,
                          "n_views": n_views, "overlap_source": ov, "overlap_target": ov_t,
                          "overlap_definition": f"fraction of source points with a target point within {overlap_radius} m",
                          "overlap_proxy": ov_proxy, "pose_source": traj_b[0], "pose_target": traj_a[0],
                          "benchmark": "3DLoMatch-like" if hi_ov <= 0.3 else "3DMatch-like"},
                )
    raise DataGenerationError(f"no pair with overlap in {overlap_range} after {max_rounds} rounds")


def _random_motion(rng, max_angle_deg: float, rotation: str, translation: float) -> np.ndarray:
    if rotation == "euler":  # the paper's ModelNet protocol: each axis in [0, max]
        R = euler_to_matrix(np.radians(rng.uniform(0, max_angle_deg, size=3)), "zyx")
    elif rotation == "axis":
        ax = rng.standard_normal(3)
        R = axis_angle_to_matrix(ax, math.radians(rng.uniform(0, max_angle_deg)))
    elif rotation == "haar":
        R = random_rotation(rng)
    else:
        raise InputError(f"rotation must be 'euler', 'axis' or 'haar', got {rotation!r}")
    return make_transform(R, rng.uniform(-translation, translation, size=3))


def make_object_pair(
    seed=0,
    mode: str = "crop",
    mesh=None,
    n_points: int = 1024,
    n_keep: int = 768,
    max_angle_deg: float = 45.0,
    rotation: str = "euler",
    translation: float = 0.5,
    noise_std: float = 0.01,
    noise_clip: float = 0.05,
    resample: bool = True,
    viewpoint_distance: float = 500.0,
    scan_distance: tuple[float, float] = (2.5, 3.5),
    scan_resolution: int = 160,
    max_view_angle_deg: float = 80.0,
    overlap_radius: float = 0.05,
    with_normals: bool = False,
) -> RegistrationPair:
    """An object pair (ModelNet40-like) from a random object or a user ``mesh``.

    Modes:
        "crop": ``n_points`` are sampled on the exterior surface (independently for
            source and target with ``resample``), and each view keeps the ``n_keep``
            points nearest a random far viewpoint (``viewpoint_distance`` from the
            centre; RPM-Net / PRNet style partiality). ``sensor`` is that viewpoint.
        "scan": each view is ray-cast by a pinhole camera ``scan_distance`` away looking
            at the object (``scan_resolution`` pixels wide, noise-free depth), and
            ``n_keep`` of its returns are drawn at random. ``sensor`` is the camera centre.
            The two viewing directions are at most ``max_view_angle_deg`` apart.

    Both clouds get Gaussian noise ``N(0, noise_std)`` clipped to ``±noise_clip``
    (the paper's protocol). The source stays in the object frame (inside the unit
    sphere up to the noise); the target is moved by a random motion (rotation up to
    ``max_angle_deg``: per-axis Euler angles in [0, max] for "euler", one axis for
    "axis", uniform for "haar"; translation in ±``translation``), which is
    ``transform``. The overlap is the fraction of noise-free source points with a
    noise-free target point within ``overlap_radius``. True outward normals are in
    ``extra["true_normals"]`` (and ``normals`` with ``with_normals``).
    """
    rng = _seed_rng(seed)
    if mode not in ("crop", "scan"):
        raise InputError(f"mode must be 'crop' or 'scan', got {mode!r}")
    if not 0 < n_keep <= n_points:
        raise InputError(f"need 0 < n_keep <= n_points, got {n_keep}, {n_points}")
    m = make_object(rng) if mesh is None else normalize_mesh(mesh)
    sc = as_scene(m)
    T = _random_motion(rng, max_angle_deg, rotation, translation)

    def view(near=None):
        d = rng.standard_normal(3)
        d /= np.linalg.norm(d)
        if near is not None and mode == "scan":  # a direction within max_view_angle_deg of ``near``
            a = near / np.linalg.norm(near)
            perp = d - a * (d @ a)
            perp /= max(np.linalg.norm(perp), 1e-12)
            cmin = math.cos(math.radians(max_view_angle_deg))
            c = rng.uniform(cmin, 1.0)
            d = c * a + math.sqrt(max(1 - c * c, 0.0)) * perp
        if mode == "crop":
            P, N = sample_surface(m, n_points, rng, scene=sc)
            vp = d * viewpoint_distance
            keep = np.sort(np.argsort(np.linalg.norm(P - vp, axis=1), kind="stable")[:n_keep])
            return P[keep], N[keep], vp
        eye = d * rng.uniform(*scan_distance)
        pose = look_at_pose(eye, rng.normal(0, 0.05, size=3))
        dist = np.linalg.norm(eye)
        w = int(scan_resolution)
        h = int(round(w * 0.75))
        half = math.asin(min(1.0 / dist, 0.999)) * 1.1
        f = (h / 2) / math.tan(half)
        K = Intrinsics(f, f, (w - 1) / 2, (h - 1) / 2, w, h)
        s = scan(sc, pose, K, DepthNoise.none(min_depth=0.0, max_depth=1e6), rng, frame="world")
        if len(s.points) < n_keep:
            raise DataGenerationError("object scan returned too few points")
        keep = np.sort(rng.choice(len(s.points), n_keep, replace=False))
        return s.points[keep], s.normals[keep], eye

    Ps, Ns, vs = view()
    if mode == "crop" and not resample:
        P_all, N_all = sample_surface(m, n_points, rng, scene=sc)
        Ps_idx = np.sort(np.argsort(np.linalg.norm(P_all - vs, axis=1), kind="stable")[:n_keep])
        Ps, Ns = P_all[Ps_idx], N_all[Ps_idx]
        d = rng.standard_normal(3)
        vt = d / np.linalg.norm(d) * viewpoint_distance
        keep = np.sort(np.argsort(np.linalg.norm(P_all - vt, axis=1), kind="stable")[:n_keep])
        Pt, Nt = P_all[keep], N_all[keep]
    else:
        Pt, Nt, vt = view(near=vs)
    ov = overlap_ratio(Ps, Pt, None, overlap_radius)

    def noisy(P):
        if noise_std <= 0:
            return P
        return P + np.clip(rng.normal(0, noise_std, size=P.shape), -noise_clip, noise_clip)

    Ps_n, Pt_n = noisy(Ps), noisy(Pt)
    R, t = T[:3, :3], T[:3, 3]
    src = PointCloud(Ps_n, normals=Ns if with_normals else None, sensor=vs, extra={"true_normals": Ns})
    Nt_w = Nt @ R.T
    tgt = PointCloud(transform_points(T, Pt_n), normals=Nt_w if with_normals else None, sensor=R @ vt + t,
                     extra={"true_normals": Nt_w})
    name = f"synthetic-object-{seed if not isinstance(seed, np.random.Generator) else 'rng'}"
    return RegistrationPair(src, tgt, T, overlap=ov, name=name,
                            meta={"kind": "object", "mode": mode, "max_angle_deg": max_angle_deg,
                                  "rotation": rotation, "noise_std": noise_std})


class SyntheticPairs:
    """A lazy, indexable set of synthetic pairs: ``pairs[i]`` is deterministic in (seed, i).

    Args:
        kind: "indoor" (:func:`make_indoor_pair`) or "object" (:func:`make_object_pair`).
        n: number of pairs.
        seed: base seed; pair i uses ``SeedSequence([seed, i])``.
        pairs_per_room: indoor only; consecutive indices share one room (built from
            ``(seed, room index)``) to save mesh building; the last room is cached.
        **kwargs: passed to the pair maker (overlap_range, n_views, mode, max_angle_deg...).
    """

    def __init__(self, kind: str = "indoor", n: int = 1000, seed: int = 0, pairs_per_room: int = 1, **kwargs) -> None:
        if kind not in ("indoor", "object"):
            raise InputError(f"kind must be 'indoor' or 'object', got {kind!r}")
        if n < 0 or pairs_per_room < 1:
            raise InputError("n must be >= 0 and pairs_per_room >= 1")
        self.kind, self.n, self.seed, self.pairs_per_room, self.kwargs = kind, int(n), int(seed), int(pairs_per_room), kwargs
        self._room_cache: tuple[int, RayScene] | None = None

    def __len__(self) -> int:
        return self.n

    def _room(self, i: int) -> RayScene | None:
        if self.pairs_per_room <= 1:
            return None
        r = i // self.pairs_per_room
        if self._room_cache is None or self._room_cache[0] != r:
            rng = np.random.default_rng(np.random.SeedSequence([self.seed, 1_000_003, r]))
            room = make_room(rng, **(self.kwargs.get("room_kwargs") or {}))
            self._room_cache = (r, as_scene(room, ROOM_SHELL_TRIANGLES))
        return self._room_cache[1]

    def __getitem__(self, i: int) -> RegistrationPair:
        if not isinstance(i, (int, np.integer)):
            raise TypeError("SyntheticPairs indices must be integers")
        i = int(i)
        if i < 0:
            i += self.n
        if not 0 <= i < self.n:
            raise IndexError(i)
        seed = (self.seed, i)
        if self.kind == "object":
            pair = make_object_pair(seed, **self.kwargs)
        else:
            pair = make_indoor_pair(seed, room=self._room(i), **self.kwargs)
        pair.name = f"synthetic-{self.kind}-{self.seed}-{i}"
        pair.meta["index"] = i
        return pair

    def __iter__(self) -> Iterator[RegistrationPair]:
        for i in range(self.n):
            yield self[i]
