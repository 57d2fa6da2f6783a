"""ModelNet40 registration pairs (PRNet / RIGA / GMCNet partial protocol).

Data: the ``modelnet40_ply_hdf5_2048`` shards ``ply_data_{train,test}*.h5`` with keys
``data`` (N, 2048, 3) float32, ``normal`` (N, 2048, 3) and ``label`` (N, 1), plus
``shape_names.txt`` (labels are line numbers, alphabetical).

The pair recipe (:func:`make_modelnet_pair`) follows PRNet's ``data.py`` draw for draw:
the first 1,024 points; Euler angles x, y, z each U[0, θmax), ``R = Rx·Ry·Rz``;
translation U(−0.5, 0.5)³; ``target = R·source + t``; both clouds permuted; optional
noise clip(N(0, 0.01), ±0.05) on each cloud (PRNet: before the crop; GMCNet: after);
then the 768 points of each cloud nearest to one far viewpoint ``rand(3) + 500·s``
(s = ±1), the *same coordinates* used in each cloud's own frame (PRNet's
``random_p2 = random_p1``), which is what makes the two views only partially overlap.
Normals are re-estimated with Open3D (hybrid radius 0.1, max_nn 30) and oriented
toward the viewpoint; ``PointCloud.sensor`` holds that viewpoint in the cloud's frame.

Test pairs are seeded by their index (``np.random.seed(item)`` in PRNet: with
``rng="legacy"``, the default, a ``RandomState(index)`` reproduces PRNet's pairs
exactly); train pairs are drawn from ``(seed, epoch, index)`` so they change per epoch.
"""

from __future__ import annotations

import glob
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from riga.data import augment
from riga.data.pair import RegistrationPair
from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.sampling import sample_triangles
from riga.geometry.se3 import make_transform

_CATEGORIES = ("all", "unseen")
_ROTATIONS = ("euler", "full")
_NOISE_STAGES = ("before_crop", "after_crop")
_CROPS = ("viewpoint", "plane", "none")
_NORMALS = ("estimate", "dataset", "none")
_RNGS = ("legacy", "generator")


@dataclass(frozen=True)
class ModelNetProtocol:
    """How a ModelNet40 pair is made. Defaults: PRNet/RIGA partial, [0, 45°], no noise.

    Attributes:
        categories: ``"all"`` or ``"unseen"`` (train on labels 0–19, test on 20–39).
        max_angle_deg: per-axis Euler bound θmax in degrees (45 or 180).
        rotation: ``"euler"`` (PRNet angles, R = Rx·Ry·Rz) or ``"full"`` (uniform on SO(3)).
        max_translation: translation coordinates from U(−a, a).
        noise: add clipped Gaussian noise to both clouds.
        noise_sigma, noise_clip: N(0, σ) clipped to ±c (0.01, 0.05).
        noise_stage: ``"before_crop"`` (PRNet) or ``"after_crop"`` (GMCNet).
        num_points: points taken from the front of each 2,048-point shape (1,024).
        crop: ``"viewpoint"`` (PRNet partial), ``"plane"`` (RPMNet, per cloud) or ``"none"``.
        num_keep: points kept by the viewpoint crop (768).
        plane_keep_ratio: fraction kept by the plane crop (0.7 -> 717 of 1,024).
        viewpoint_distance: the viewpoint is ``rand(3) + distance·s`` (500).
        permute: shuffle each cloud before cropping (PRNet does).
        normals: ``"estimate"`` (Open3D, then oriented), ``"dataset"`` (the shard's
            normals, moved with the cloud) or ``"none"``.
        normal_radius, normal_max_nn: Open3D hybrid search (0.1, 30).
        rng: ``"legacy"`` (``np.random.RandomState``, PRNet's stream) or ``"generator"``.
        seed: base seed of the training stream (test pairs depend on the index only).
    """

    categories: str = "all"
    max_angle_deg: float = 45.0
    rotation: str = "euler"
    max_translation: float = 0.5
    noise: bool = False
    noise_sigma: float = 0.01
    noise_clip: float = 0.05
    noise_stage: str = "before_crop"
    num_points: int = 1024
    crop: str = "viewpoint"
    num_keep: int = 768
    plane_keep_ratio: float = 0.7
    viewpoint_distance: float = 500.0
    permute: bool = True
    normals: str = "estimate"
    normal_radius: float = 0.1
    normal_max_nn: int = 30
    rng: str = "legacy"
    seed: int = 0

    def __post_init__(self) -> None:
        for name, allowed in (
            ("categories", _CATEGORIES),
            ("rotation", _ROTATIONS),
            ("noise_stage", _NOISE_STAGES),
            ("crop", _CROPS),
            ("normals", _NORMALS),
            ("rng", _RNGS),
        ):
            if getattr(self, name) not in allowed:
                raise InputError(f"ModelNetProtocol.{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if not 0 <= self.max_angle_deg <= 360:
            raise InputError(f"max_angle_deg must be in [0, 360], got {self.max_angle_deg!r}")
        if self.max_translation < 0 or self.noise_sigma < 0 or self.noise_clip < 0:
            raise InputError("max_translation, noise_sigma and noise_clip must be non-negative")
        if self.num_points <= 0:
            raise InputError(f"num_points must be positive, got {self.num_points!r}")
        if self.crop == "viewpoint" and not 0 < self.num_keep <= self.num_points:
            raise InputError(f"num_keep must be in (0, num_points={self.num_points}], got {self.num_keep!r}")
        if not 0 < self.plane_keep_ratio <= 1:
            raise InputError(f"plane_keep_ratio must be in (0, 1], got {self.plane_keep_ratio!r}")

    @property
    def max_angle(self) -> float:
        """θmax in radians."""
        return float(np.deg2rad(self.max_angle_deg))

    def as_dict(self) -> dict:
        return asdict(self)


def _make_rng(kind: str, seed_words: Sequence[int]):
    words = [int(w) % (2**32) for w in seed_words]
    if kind == "legacy":
        return np.random.RandomState(words[0] if len(words) == 1 else words)
    return np.random.default_rng(words)


def pair_rng(protocol: ModelNetProtocol, index: int, train: bool, epoch: int = 0):
    """The generator for pair ``index``: seeded by the index alone for test pairs
    (PRNet's ``np.random.seed(item)``), by ``(seed, epoch, index)`` for train pairs."""
    if train:
        return _make_rng(protocol.rng, [protocol.seed, epoch, index])
    return _make_rng(protocol.rng, [index])


def _normals_for(points: np.ndarray, protocol: ModelNetProtocol, sensor: np.ndarray | None) -> np.ndarray:
    from riga.geometry.normals import estimate_normals, orient_normals

    n = estimate_normals(points, k=protocol.normal_max_nn, radius=protocol.normal_radius)
    if sensor is not None:
        return orient_normals(points, n, "sensor", sensor)
    return orient_normals(points, n, "centroid")


def make_modelnet_pair(
    points: np.ndarray,
    rng,
    protocol: ModelNetProtocol,
    normals: np.ndarray | None = None,
    name: str = "",
    meta: dict | None = None,
) -> RegistrationPair:
    """Build one pair from a shape's points by ``protocol`` (see module docstring).

    Args:
        points: (M, 3) shape points, M ≥ ``protocol.num_points``; the first
            ``num_points`` are used.
        rng: a ``np.random.Generator`` or ``np.random.RandomState``.
        normals: (M, 3) dataset normals, needed only for ``normals="dataset"``.
    Returns:
        RegistrationPair with ``transform`` mapping source into target; ``meta`` holds
        ``rotation``, ``translation``, ``euler_xyz`` (radians, for Euler rotations),
        ``viewpoint`` (viewpoint crop), ``source_index``/``target_index`` (rows of the
        first ``num_points`` input points that each cloud kept, so
        ``T·points[i] == points[i]``-in-target for noise-free pairs).
    """
    pts_all = np.asarray(points, dtype=np.float64)
    if pts_all.ndim != 2 or pts_all.shape[1] != 3:
        raise InputError(f"shape points must have shape (M, 3), got {pts_all.shape}")
    n = protocol.num_points
    if len(pts_all) < n:
        raise InputError(f"shape has {len(pts_all)} points, protocol needs num_points={n}")
    base = pts_all[:n]
    base_normals = None
    if protocol.normals == "dataset":
        if normals is None:
            raise InputError('normals="dataset" needs the shape normals')
        base_normals = np.asarray(normals, dtype=np.float64)[:n]

    # 1. motion (PRNet order: angles x, y, z, then translation x, y, z)
    euler = None
    if protocol.rotation == "euler":
        R, euler = augment.random_euler_rotation(rng, protocol.max_angle)
    else:
        R = augment.full_random_rotation(rng)
    t = augment.random_translation(rng, protocol.max_translation)
    src = base.copy()
    tgt = base @ R.T + t
    src_idx = np.arange(n, dtype=np.int64)
    tgt_idx = np.arange(n, dtype=np.int64)

    # 2. shuffles
    if protocol.permute:
        p1 = np.asarray(rng.permutation(n), dtype=np.int64)
        p2 = np.asarray(rng.permutation(n), dtype=np.int64)
        src, src_idx = src[p1], src_idx[p1]
        tgt, tgt_idx = tgt[p2], tgt_idx[p2]

    def add_noise(a: np.ndarray) -> np.ndarray:
        return augment.gaussian_noise(a, rng, protocol.noise_sigma, protocol.noise_clip)

    if protocol.noise and protocol.noise_stage == "before_crop":
        src, tgt = add_noise(src), add_noise(tgt)

    # 3. crops
    viewpoint = None
    if protocol.crop == "viewpoint":
        viewpoint = augment.random_far_viewpoint(rng, protocol.viewpoint_distance)
        k1 = augment.viewpoint_crop(src, viewpoint, protocol.num_keep)
        k2 = augment.viewpoint_crop(tgt, viewpoint, protocol.num_keep)
    elif protocol.crop == "plane":
        k1, _ = augment.plane_crop(src, rng, protocol.plane_keep_ratio)
        k2, _ = augment.plane_crop(tgt, rng, protocol.plane_keep_ratio)
    else:
        k1 = np.arange(len(src))
        k2 = np.arange(len(tgt))
    src, src_idx = src[k1], src_idx[k1]
    tgt, tgt_idx = tgt[k2], tgt_idx[k2]

    if protocol.noise and protocol.noise_stage == "after_crop":
        src, tgt = add_noise(src), add_noise(tgt)

    # 4. normals
    if protocol.normals == "estimate":
        n_src = _normals_for(src, protocol, viewpoint)
        n_tgt = _normals_for(tgt, protocol, viewpoint)
    elif protocol.normals == "dataset":
        n_src = base_normals[src_idx]
        n_tgt = base_normals[tgt_idx] @ R.T
    else:
        n_src = n_tgt = None

    T = make_transform(R, t)
    info = dict(meta or {})
    info.update(
        rotation=R,
        translation=t,
        euler_xyz=euler,
        viewpoint=viewpoint,
        source_index=src_idx,
        target_index=tgt_idx,
        protocol=protocol.as_dict(),
    )
    return RegistrationPair(
        source=PointCloud(src, normals=n_src, sensor=viewpoint),
        target=PointCloud(tgt, normals=n_tgt, sensor=viewpoint),
        transform=T,
        overlap=None,
        name=name,
        meta=info,
    )


# --------------------------------------------------------------------------- HDF5 data set


def _find_shards(root: Path, split: str) -> list[Path]:
    for folder in (root, root / "modelnet40_ply_hdf5_2048"):
        found = sorted(Path(p) for p in glob.glob(str(folder / f"ply_data_{split}*.h5")))
        if found:
            return found
    raise InputError(
        f"no ModelNet40 shards ply_data_{split}*.h5 under {root} (or {root / 'modelnet40_ply_hdf5_2048'})"
    )


def read_shape_names(path: Path) -> list[str]:
    """Category names, one per line; the label is the line number."""
    if not path.is_file():
        raise InputError(f"ModelNet40 shape_names.txt not found at {path}")
    return [ln.strip() for ln in path.read_text().splitlines() if ln.strip()]


class ModelNet40Pairs:
    """ModelNet40 registration pairs from the HDF5 shards.

    ``len(ds)`` shapes; ``ds[i]`` -> :class:`RegistrationPair` made by
    :func:`make_modelnet_pair`. Test pairs depend on ``i`` only; train pairs on
    ``(protocol.seed, epoch, i)`` — call :meth:`set_epoch` each epoch.
    """

    def __init__(
        self,
        root: str | os.PathLike,
        split: str = "train",
        protocol: ModelNetProtocol | None = None,
        epoch: int = 0,
    ) -> None:
        import h5py

        if split not in ("train", "test"):
            raise InputError(f"split must be 'train' or 'test', got {split!r}")
        self.root = Path(root)
        if not self.root.is_dir():
            raise InputError(f"ModelNet40 folder not found: {self.root}")
        self.split = split
        self.protocol = protocol or ModelNetProtocol()
        self.epoch = int(epoch)
        shards = _find_shards(self.root, split)
        names_path = shards[0].parent / "shape_names.txt"
        self.shape_names = read_shape_names(names_path) if names_path.is_file() else None

        n = self.protocol.num_points
        data, normals, labels = [], [], []
        for shard in shards:
            with h5py.File(shard, "r") as f:
                for key in ("data", "label"):
                    if key not in f:
                        raise InputError(f"{shard}: missing key {key!r} (has {sorted(f.keys())})")
                d = np.asarray(f["data"][:, :n], dtype=np.float32)
                if d.ndim != 3 or d.shape[2] != 3:
                    raise InputError(f"{shard}: 'data' must be (N, P, 3), got {f['data'].shape}")
                if d.shape[1] < n:
                    raise InputError(f"{shard}: shapes have {d.shape[1]} points, protocol needs {n}")
                lab = np.asarray(f["label"][:]).reshape(-1).astype(np.int64)
                if len(lab) != len(d):
                    raise InputError(f"{shard}: {len(lab)} labels for {len(d)} shapes")
                if self.protocol.normals == "dataset":
                    if "normal" not in f:
                        raise InputError(f"{shard}: missing key 'normal' needed by normals='dataset'")
                    normals.append(np.asarray(f["normal"][:, :n], dtype=np.float32))
                data.append(d)
                labels.append(lab)
        self.data = np.concatenate(data, 0)
        self.labels = np.concatenate(labels, 0)
        self.normals = np.concatenate(normals, 0) if normals else None
        if self.protocol.categories == "unseen":
            keep = self.labels < 20 if split == "train" else self.labels >= 20
            self.data, self.labels = self.data[keep], self.labels[keep]
            if self.normals is not None:
                self.normals = self.normals[keep]

    def set_epoch(self, epoch: int) -> None:
        """Select the training epoch (train pairs change with it; test pairs never do)."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return int(len(self.data))

    def category(self, index: int) -> str:
        label = int(self.labels[index])
        if self.shape_names and 0 <= label < len(self.shape_names):
            return self.shape_names[label]
        return str(label)

    def __getitem__(self, index: int) -> RegistrationPair:
        index = int(index)
        if not -len(self) <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} pairs")
        index %= len(self)
        train = self.split == "train"
        rng = pair_rng(self.protocol, index, train, self.epoch)
        label = int(self.labels[index])
        return make_modelnet_pair(
            self.data[index],
            rng,
            self.protocol,
            normals=None if self.normals is None else self.normals[index],
            name=f"modelnet40/{self.split}/{index:05d}/{self.category(index)}",
            meta=dict(
                dataset="ModelNet40", split=self.split, index=index, label=label,
                category=self.category(index), epoch=self.epoch if train else None,
            ),
        )


# --------------------------------------------------------------------------- arbitrary meshes


def _read_mesh_or_cloud(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(vertices or points (V, 3), triangles (F, 3) or None for a point cloud)."""
    if not path.is_file():
        raise InputError(f"mesh file not found: {path}")
    from riga.geometry.io import load_cloud, read_mesh

    suffix = path.suffix.lower()
    if suffix in (".off", ".obj", ".ply", ".stl"):
        try:
            v, f = read_mesh(path)
            if len(v) and len(f):
                return v, f
        except InputError:
            if suffix != ".ply":  # a .ply may be a plain point cloud
                raise
    pts = load_cloud(path).points
    if len(pts) == 0:
        raise InputError(f"{path}: no points or triangles could be read")
    return pts, None


def normalize_unit_sphere(points: np.ndarray) -> np.ndarray:
    """Centre (N, 3) points on their bounding-box centre and scale the farthest to radius 1."""
    pts = np.asarray(points, dtype=np.float64)
    c = 0.5 * (pts.min(0) + pts.max(0))
    r = np.linalg.norm(pts - c, axis=1).max()
    if not r > 0:
        raise InputError("cannot normalise a cloud whose points all coincide")
    return (pts - c) / r


class ModelNetMeshPairs:
    """The ModelNet protocol applied to arbitrary meshes or clouds (real objects).

    Each file is normalised to the unit sphere and ``points_per_mesh`` points are
    sampled uniformly on its surface (or drawn from its points if it has no faces)
    with a generator seeded by ``(seed, file index)``; ``ds[i]`` is then made by
    :func:`make_modelnet_pair` exactly as a test pair (seeded by ``i``).
    """

    def __init__(
        self,
        mesh_paths: Sequence[str | os.PathLike],
        protocol: ModelNetProtocol | None = None,
        points_per_mesh: int = 1024,
        seed: int = 0,
    ) -> None:
        self.paths = [Path(p) for p in mesh_paths]
        if not self.paths:
            raise InputError("ModelNetMeshPairs needs at least one mesh path")
        for p in self.paths:
            if not p.is_file():
                raise InputError(f"mesh file not found: {p}")
        self.protocol = protocol or ModelNetProtocol()
        if points_per_mesh < self.protocol.num_points:
            raise InputError(
                f"points_per_mesh={points_per_mesh} is below protocol.num_points={self.protocol.num_points}"
            )
        self.points_per_mesh = int(points_per_mesh)
        self.seed = int(seed)
        self._cache: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.paths)

    def points(self, index: int) -> np.ndarray:
        """The (points_per_mesh, 3) normalised sample of file ``index``."""
        if index not in self._cache:
            rng = np.random.default_rng([self.seed, index])
            verts, faces = _read_mesh_or_cloud(self.paths[index])
            if faces is not None:
                pts = sample_triangles(normalize_unit_sphere(verts), faces, self.points_per_mesh, rng).points
            else:
                pts = normalize_unit_sphere(verts)
                replace = len(pts) < self.points_per_mesh
                pts = pts[rng.choice(len(pts), size=self.points_per_mesh, replace=replace)]
            self._cache[index] = pts
        return self._cache[index]

    def __getitem__(self, index: int) -> RegistrationPair:
        index = int(index)
        if not -len(self) <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} meshes")
        index %= len(self)
        rng = pair_rng(self.protocol, index, train=False)
        path = self.paths[index]
        return make_modelnet_pair(
            self.points(index),
            rng,
            self.protocol,
            name=f"mesh/{index:03d}/{path.stem}",
            meta=dict(dataset="meshes", index=index, path=str(path)),
        )
