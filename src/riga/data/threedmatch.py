"""3DMatch / 3DLoMatch pairs (Predator layout) and the shipped ground-truth pairs.

Layout: ``root/indoor/{train,test}/<scene>/cloud_bin_N.pth`` (legacy torch pickles of
float64 (N, 3) arrays) and a metadata pickle, in either of the two public layouts:

- GeoTransformer: a list of dicts ``pcd0, pcd1, rotation (3, 3), translation (3,),
  overlap, scene_name, frag_id0, frag_id1`` with ``rotation @ pcd1 + translation ≈ pcd0``
  -> source = ``pcd1`` (fragment j), target = ``pcd0`` (fragment i);
- Predator: a dict of lists ``src, tgt, rot (3, 3), trans (3, 1), overlap`` with
  ``tgt = rot·src + trans`` -> source = ``src``, target = ``tgt``.

Either way :class:`ThreeDMatchPairs` yields ``transform`` mapping source into target.
Fragments are stored sensor-centred, so each cloud's ``sensor`` is the origin of its
own frame (moved along whenever a cloud is moved).

Rotated variant (RIGA lineage, PROTOCOLS.md): a generator seeded with the pair index
draws Euler angles ``rand(3)·2π`` (SciPy ``'zyx'``), then a coin ``rand() > 0.5``
rotates the source, else the target; transform and sensor follow.
"""

from __future__ import annotations

import json
import os
import pickle
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from riga.data import augment
from riga.data.pair import RegistrationPair
from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.sampling import voxel_downsample
from riga.geometry.se3 import inverse_transform, make_transform, orthonormalize, random_rotation

BENCHMARKS = ("3DMatch", "3DLoMatch")
VOXEL_SIZE = 0.025


@dataclass(frozen=True)
class PairRecord:
    """One metadata entry, normalised: ``x_target = rotation @ x_source + translation``."""

    source: str
    target: str
    rotation: np.ndarray
    translation: np.ndarray
    overlap: float | None
    scene: str
    source_id: int | None
    target_id: int | None


def _frag_id(path: str) -> int | None:
    m = re.search(r"cloud_bin_(\d+)", str(path))
    return int(m.group(1)) if m else None


def _scene_of(path: str) -> str:
    parts = Path(str(path)).parts
    return parts[-2] if len(parts) >= 2 else ""


def _rot_trans(rot: Any, trans: Any, where: str) -> tuple[np.ndarray, np.ndarray]:
    R = np.asarray(rot, dtype=np.float64)
    t = np.asarray(trans, dtype=np.float64).reshape(-1)
    if R.shape != (3, 3) or t.shape != (3,):
        raise InputError(f"{where}: rotation must be (3, 3) and translation 3 numbers, got {R.shape} and {t.shape}")
    return R, t


def parse_metadata(meta: Any, where: str = "metadata") -> list[PairRecord]:
    """Normalise a loaded metadata object (GeoTransformer list or Predator dict) to records."""
    records: list[PairRecord] = []
    if isinstance(meta, dict):
        need = ("src", "tgt", "rot", "trans")
        missing = [k for k in need if k not in meta]
        if missing:
            raise InputError(f"{where}: Predator-layout metadata lacks keys {missing} (has {sorted(meta)})")
        n = len(meta["src"])
        overlap = meta.get("overlap")
        for k in need:
            if len(meta[k]) != n:
                raise InputError(f"{where}: key {k!r} has {len(meta[k])} entries, 'src' has {n}")
        for i in range(n):
            R, t = _rot_trans(meta["rot"][i], meta["trans"][i], f"{where}[{i}]")
            src, tgt = str(meta["src"][i]), str(meta["tgt"][i])
            records.append(
                PairRecord(
                    source=src, target=tgt, rotation=R, translation=t,
                    overlap=None if overlap is None else float(np.asarray(overlap[i]).reshape(-1)[0]),
                    scene=_scene_of(src), source_id=_frag_id(src), target_id=_frag_id(tgt),
                )
            )
        return records
    if isinstance(meta, (list, tuple)):
        need = ("pcd0", "pcd1", "rotation", "translation")
        for i, d in enumerate(meta):
            if not isinstance(d, dict):
                raise InputError(f"{where}[{i}]: expected a dict, got {type(d).__name__}")
            missing = [k for k in need if k not in d]
            if missing:
                raise InputError(f"{where}[{i}]: GeoTransformer-layout entry lacks keys {missing} (has {sorted(d)})")
            R, t = _rot_trans(d["rotation"], d["translation"], f"{where}[{i}]")
            src, tgt = str(d["pcd1"]), str(d["pcd0"])
            records.append(
                PairRecord(
                    source=src, target=tgt, rotation=R, translation=t,
                    overlap=None if d.get("overlap") is None else float(d["overlap"]),
                    scene=str(d.get("scene_name", _scene_of(src))),
                    source_id=int(d["frag_id1"]) if "frag_id1" in d else _frag_id(src),
                    target_id=int(d["frag_id0"]) if "frag_id0" in d else _frag_id(tgt),
                )
            )
        return records
    raise InputError(f"{where}: expected a list of dicts or a dict of lists, got {type(meta).__name__}")


def load_metadata(path: str | os.PathLike) -> list[PairRecord]:
    """Read a 3DMatch metadata pickle (trusted data) into normalised records."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"3DMatch metadata file not found: {p}")
    try:
        with open(p, "rb") as f:
            meta = pickle.load(f)
    except Exception as exc:  # corrupt pickle
        raise InputError(f"{p}: cannot read metadata pickle ({exc})") from exc
    return parse_metadata(meta, str(p))


def load_points(path: str | os.PathLike) -> np.ndarray:
    """(N, 3) float64 points of a fragment/scan file (.pth, .npy, .ply, .pcd, .bin, ...)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"point cloud file not found: {p}")
    from riga.geometry.io import load_cloud

    return np.asarray(load_cloud(p).points, dtype=np.float64)


def rotate_one_cloud(
    source: PointCloud, target: PointCloud, transform: np.ndarray, rng
) -> tuple[PointCloud, PointCloud, np.ndarray, dict]:
    """The rotated-3DMatch step: Euler ``'zyx'`` angles ``rng.random(3)·2π``; if
    ``rng.random() > 0.5`` rotate the source (``T ← T·Q⁻¹``), else the target (``T ← Q·T``).

    Returns:
        (source, target, transform, info) with ``info = {"euler_zyx", "rotated", "rotation"}``.
    """
    Q, angles = augment.random_euler_rotation_zyx(rng, 2 * np.pi)
    QT = make_transform(Q, np.zeros(3))
    T = np.asarray(transform, dtype=np.float64)
    if float(rng.random(1)[0]) > 0.5:
        source = source.transformed(QT)
        T = T @ inverse_transform(QT)
        which = "source"
    else:
        target = target.transformed(QT)
        T = QT @ T
        which = "target"
    return source, target, T, {"euler_zyx": angles, "rotated": which, "rotation": Q}


def _find_metadata(root: Path, benchmark: str) -> Path:
    for cand in (
        root / "configs" / "indoor" / f"{benchmark}.pkl",
        root / "metadata" / f"{benchmark}.pkl",
        root / "indoor" / f"{benchmark}.pkl",
        root / f"{benchmark}.pkl",
    ):
        if cand.is_file():
            return cand
    raise InputError(
        f"no {benchmark}.pkl under {root} (looked in configs/indoor/, metadata/, indoor/ and the root); "
        "pass metadata=<path>"
    )


class ThreeDMatchPairs:
    """3DMatch / 3DLoMatch pairs from a Predator-layout folder.

    Args:
        root: folder holding ``indoor/{train,test}/<scene>/cloud_bin_N.pth`` (paths in
            the metadata are resolved against ``root/indoor`` and then ``root``).
        benchmark: ``"3DMatch"`` or ``"3DLoMatch"`` (selects the default metadata).
        metadata: metadata pickle; default ``root/configs/indoor/<benchmark>.pkl`` or
            ``root/metadata/<benchmark>.pkl``.
        rotated: apply the rotated-benchmark step (:func:`rotate_one_cloud`).
        max_points: clouds above this size keep ``permutation(N)[:max_points]``.
        seed: seed of that subsampling (a generator of ``(seed, index, 0|1)``).
        rotation_rng: ``"legacy"`` (``RandomState(index)``, i.e. the peers'
            ``np.random.seed(index)``) or ``"generator"`` (``default_rng(index)``).
        skip_missing: drop pairs whose fragment files are absent instead of failing
            (the pair ``index`` kept in ``meta`` is still the metadata's own index,
            which is what seeds the rotation).
        orthonormalize: project metadata rotations onto SO(3) (they are orthonormal
            only to ~1e-4); off by default to match the peers.
        normals_k: if given, estimate normals with ``k`` neighbours and orient them
            toward the sensor (origin); else ``normals=None``.
    """

    def __init__(
        self,
        root: str | os.PathLike,
        benchmark: str = "3DMatch",
        metadata: str | os.PathLike | None = None,
        rotated: bool = False,
        max_points: int | None = 30000,
        seed: int = 0,
        rotation_rng: str = "legacy",
        skip_missing: bool = False,
        orthonormalize: bool = False,
        normals_k: int | None = None,
    ) -> None:
        if benchmark not in BENCHMARKS:
            raise InputError(f"benchmark must be one of {BENCHMARKS}, got {benchmark!r}")
        if rotation_rng not in ("legacy", "generator"):
            raise InputError(f"rotation_rng must be 'legacy' or 'generator', got {rotation_rng!r}")
        self.root = Path(root)
        if not self.root.is_dir():
            raise InputError(f"3DMatch folder not found: {self.root}")
        self.benchmark = benchmark
        self.metadata_path = Path(metadata) if metadata is not None else _find_metadata(self.root, benchmark)
        self.rotated = bool(rotated)
        self.max_points = max_points
        self.seed = int(seed)
        self.rotation_rng = rotation_rng
        self.orthonormalize = bool(orthonormalize)
        self.normals_k = normals_k
        records = load_metadata(self.metadata_path)
        entries = []
        for i, rec in enumerate(records):
            src, tgt = self._resolve(rec.source), self._resolve(rec.target)
            if not (src.is_file() and tgt.is_file()):
                if skip_missing:
                    continue
                raise InputError(
                    f"{self.metadata_path} pair {i}: fragment file not found: "
                    f"{src if not src.is_file() else tgt}"
                )
            entries.append((i, rec, src, tgt))
        self.entries = entries

    def _resolve(self, rel: str) -> Path:
        cands = [self.root / "indoor" / rel, self.root / rel]
        for c in cands:
            if c.is_file():
                return c
        return cands[0]

    def __len__(self) -> int:
        return len(self.entries)

    def _cloud(self, path: Path, index: int, which: int) -> PointCloud:
        pts = load_points(path)
        if self.max_points is not None and len(pts) > self.max_points:
            rng = np.random.default_rng([self.seed, index, which])
            pts = pts[augment.random_subsample(len(pts), self.max_points, rng)]
        normals = None
        if self.normals_k:
            from riga.geometry.normals import estimate_normals, orient_normals

            normals = orient_normals(pts, estimate_normals(pts, k=self.normals_k), "sensor", np.zeros(3))
        return PointCloud(pts, normals=normals, sensor=np.zeros(3))

    def __getitem__(self, item: int) -> RegistrationPair:
        item = int(item)
        if not -len(self) <= item < len(self):
            raise IndexError(f"index {item} out of range for {len(self)} pairs")
        index, rec, src_path, tgt_path = self.entries[item]
        R = orthonormalize(rec.rotation) if self.orthonormalize else rec.rotation
        T = make_transform(R, rec.translation)
        source = self._cloud(src_path, index, 0)
        target = self._cloud(tgt_path, index, 1)
        meta = dict(
            dataset="3DMatch", benchmark=self.benchmark, index=index, scene=rec.scene,
            source_id=rec.source_id, target_id=rec.target_id,
            source_path=str(src_path), target_path=str(tgt_path), rotated=self.rotated,
        )
        if self.rotated:
            rng = np.random.RandomState(index) if self.rotation_rng == "legacy" else np.random.default_rng(index)
            source, target, T, info = rotate_one_cloud(source, target, T, rng)
            meta.update(info)
        return RegistrationPair(
            source=source,
            target=target,
            transform=T,
            overlap=rec.overlap,
            name=f"{self.benchmark}/{rec.scene}/{rec.target_id}_{rec.source_id}" + ("/rotated" if self.rotated else ""),
            meta=meta,
        )


# --------------------------------------------------------------------------- pairs.json


def _find_pairs_json(data_root: Path) -> tuple[Path, Path]:
    """(pairs.json, the folder its paths are relative to)."""
    if data_root.is_file():
        return data_root, data_root.parent.parent
    for js, base in ((data_root / "3dmatch" / "pairs.json", data_root), (data_root / "pairs.json", data_root.parent)):
        if js.is_file():
            return js, base
    raise InputError(f"no 3dmatch/pairs.json under {data_root}")


def pairs_from_json(
    data_root: str | os.PathLike,
    motions: int = 0,
    seed: int = 0,
    max_translation: float = 1.0,
    include_original: bool | None = None,
    voxel: float = VOXEL_SIZE,
    orthonormalize: bool = True,
) -> list[RegistrationPair]:
    """The 16 ground-truth pairs of ``3dmatch/pairs.json`` as RegistrationPairs.

    Raw-dense fragments (``kind`` starting with ``raw``) are voxelised by the
    Predator rule (first point per occupied voxel of ``floor(p / 0.025)``). Every
    cloud has ``sensor`` at its frame origin.

    Args:
        data_root: the real-data folder (holding ``3dmatch/pairs.json``; paths in it
            are relative to this folder), or the ``3dmatch`` folder, or the json file.
        motions: k > 0 gives k moved copies of each pair: each cloud moved by an
            independent random rotation (uniform on SO(3)) and translation
            U(−max_translation, max_translation)³, drawn from ``(seed, pair, copy)``;
            ``transform`` becomes ``B·T·A⁻¹`` and sensors move along.
        include_original: also yield the unmoved pairs (default: only when ``motions == 0``).
        voxel: voxel size for raw fragments.
        orthonormalize: project the stored rotations onto SO(3) (stored to ~1e-4).
    Returns:
        list of RegistrationPair; ``meta`` has scene, i, j, benchmark, kind, copy and
        the motions ``A`` (source) and ``B`` (target) when moved.
    """
    js, base = _find_pairs_json(Path(data_root))
    try:
        doc = json.loads(js.read_text())
        entries = doc["pairs"] if isinstance(doc, dict) else doc
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{js}: not a pairs file ({exc})") from exc
    if motions < 0:
        raise InputError(f"motions must be >= 0, got {motions!r}")
    if include_original is None:
        include_original = motions == 0
    cache: dict[tuple[str, bool], np.ndarray] = {}

    def cloud(rel: str, raw: bool) -> PointCloud:
        key = (rel, raw)
        if key not in cache:
            pts = load_points(base / rel)
            if raw:
                pts = pts[voxel_downsample(pts, voxel)]
            cache[key] = pts
        return PointCloud(cache[key], sensor=np.zeros(3))

    out: list[RegistrationPair] = []
    for k, e in enumerate(entries):
        try:
            T = np.asarray(e["T_source_to_target"], dtype=np.float64)
            src_rel, tgt_rel = e["source"], e["target"]
        except (KeyError, TypeError) as exc:
            raise InputError(f"{js}: pair {k} lacks source/target/T_source_to_target ({exc})") from exc
        if T.shape != (4, 4):
            raise InputError(f"{js}: pair {k} T_source_to_target has shape {T.shape}, expected (4, 4)")
        if orthonormalize:
            T = make_transform(orthonormalize_rotation(T[:3, :3]), T[:3, 3])
        raw = str(e.get("kind", "")).startswith("raw")
        source, target = cloud(src_rel, raw), cloud(tgt_rel, raw)
        meta = {key: e.get(key) for key in ("scene", "benchmark", "kind", "i", "j")}
        meta.update(dataset="3DMatch-json", pair=k, source_path=src_rel, target_path=tgt_rel)
        name = f"{e.get('benchmark', '')}/{e.get('scene', '')}/{e.get('i')}_{e.get('j')}/{e.get('kind', '')}"
        ov = e.get("overlap")
        ov = None if ov is None else float(ov)
        if include_original:
            out.append(RegistrationPair(source, target, T, ov, name, dict(meta, copy=None)))
        for c in range(motions):
            rng = np.random.default_rng([seed, k, c])
            A = make_transform(random_rotation(rng), augment.random_translation(rng, max_translation))
            B = make_transform(random_rotation(rng), augment.random_translation(rng, max_translation))
            out.append(
                RegistrationPair(
                    source.transformed(A), target.transformed(B), B @ T @ inverse_transform(A),
                    ov, f"{name}/moved{c}", dict(meta, copy=c, A=A, B=B),
                )
            )
    return out


def orthonormalize_rotation(R: np.ndarray) -> np.ndarray:
    """Nearest rotation to ``R`` (alias of :func:`riga.geometry.se3.orthonormalize`)."""
    return orthonormalize(R)
