"""Pairs of real RGB-D frames with known camera poses (``data.kind: real-posed``).

``train-real/slambook-kinect-5-posed/`` holds 5 Kinect depth frames of one living room and
their camera-to-world poses (``pose.txt``: ``tx ty tz qx qy qz qw`` per frame). Unlike
:mod:`riga.data.real_crops`, the two clouds of a pair are seen from *different* viewpoints
(up to 2 m and 25° apart), with their own occlusions, sampling and noise: the closest thing
to a 3DMatch pair that may be used for tuning. Pair i is frame pair ``i mod 10`` (every
unordered pair of the 5 frames) with the source moved by a random rigid motion drawn by
``default_rng([seed, i, 0x5EC])``, so a validation seed gives new motions of the same frames.
The frames are one room: this measures behaviour on real viewpoints, not on unseen scenes.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from riga.errors import InputError

# the slambook frames' pinhole intrinsics and depth scale (train-real/README.md)
SLAMBOOK_INTRINSICS = (518.0, 519.0, 325.5, 253.5)
SLAMBOOK_DEPTH_SCALE = 1000.0


def read_pgm(path: str | Path) -> np.ndarray:
    """A binary (P5) PGM image as (H, W) uint16 (8-bit images widen). Refuses anything that
    is not exactly one well-formed P5 image: a wrong magic, a bad header, or a size that does
    not match width × height × bytes per pixel."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"PGM file {p} does not exist")
    data = p.read_bytes()
    fields, pos = [], 0
    while len(fields) < 4:
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            while pos < len(data) and data[pos:pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < len(data) and not data[pos:pos + 1].isspace():
            pos += 1
        if start == pos:
            raise InputError(f"{p}: truncated PGM header")
        fields.append(data[start:pos])
    if fields[0] != b"P5":
        raise InputError(f"{p} is not a binary PGM (magic {fields[0][:8]!r}, expected b'P5')")
    try:
        w, h, maxval = (int(f) for f in fields[1:])
    except ValueError:
        raise InputError(f"{p}: PGM header has a non-integer size or maxval") from None
    if w < 1 or h < 1 or not 1 <= maxval <= 65535:
        raise InputError(f"{p}: PGM size {w}x{h} or maxval {maxval} out of range")
    pos += 1  # exactly one whitespace byte ends the header
    bpp = 2 if maxval > 255 else 1
    body = data[pos:]
    if len(body) != w * h * bpp:
        raise InputError(f"{p}: PGM body has {len(body)} bytes, expected {w * h * bpp} for {w}x{h}")
    img = np.frombuffer(body, dtype=">u2" if bpp == 2 else np.uint8).reshape(h, w)
    return img.astype(np.uint16)


def depth_points(depth: np.ndarray, intrinsics: tuple[float, float, float, float], depth_scale: float,
                 max_depth: float = 5.0) -> np.ndarray:
    """(N, 3) float64 camera-frame points of the valid pixels of an (H, W) depth image
    (0 = no measurement; beyond ``max_depth`` metres dropped). intrinsics: (fx, fy, cx, cy)."""
    fx, fy, cx, cy = (float(v) for v in intrinsics)
    z = np.asarray(depth, dtype=np.float64) / float(depth_scale)
    v, u = np.nonzero((z > 0) & (z <= max_depth))
    zz = z[v, u]
    return np.stack([(u - cx) * zz / fx, (v - cy) * zz / fy, zz], axis=1)


def read_poses(path: str | Path) -> list[np.ndarray]:
    """Camera-to-world (4, 4) poses from lines ``tx ty tz qx qy qz qw``."""
    from scipy.spatial.transform import Rotation

    rows = []
    for k, line in enumerate(Path(path).read_text().splitlines()):
        if not line.strip():
            continue
        try:
            vals = [float(x) for x in line.split()]
        except ValueError:
            raise InputError(f"{path}:{k + 1}: not numbers: {line[:60]!r}") from None
        if len(vals) != 7 or not np.all(np.isfinite(vals)) or abs(np.linalg.norm(vals[3:]) - 1) > 1e-3:
            raise InputError(f"{path}:{k + 1}: expected tx ty tz qx qy qz qw with a unit quaternion")
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(vals[3:]).as_matrix()
        T[:3, 3] = vals[:3]
        rows.append(T)
    return rows


@dataclass
class PosedFramePairs:
    """Registration pairs of the posed slambook frames (module docstring).

    root: the ``slambook-kinect-5-posed`` folder (default: under the data root's train-real);
    n: pairs (frame pair ``i mod 10``); translation: largest random translation (metres);
    preload_voxel: each frame is thinned to this voxel once (metres; 0 keeps every pixel).
    """

    root: str | Path | None = None
    n: int = 30
    seed: int = 0
    translation: float = 1.0
    preload_voxel: float = 0.01
    max_depth: float = 5.0
    deterministic: bool = True
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        from riga.paths import data_root

        self.root = Path(self.root) if self.root is not None else data_root() / "train-real" / "slambook-kinect-5-posed"
        pose_file = self.root / "pose.txt"
        if not pose_file.is_file():
            raise InputError(f"real-posed: {pose_file} not found")
        self.poses = read_poses(pose_file)
        missing = [k for k in range(1, len(self.poses) + 1) if not (self.root / "depth" / f"{k}.pgm").is_file()]
        if missing or len(self.poses) < 2:
            raise InputError(f"real-posed: need depth/k.pgm for every pose line; missing {missing[:3]}")
        self.frame_pairs = list(itertools.combinations(range(len(self.poses)), 2))

    def __len__(self) -> int:
        return int(self.n)

    def frame(self, k: int) -> np.ndarray:
        """(N, 3) camera-frame points of frame k (0-based), thinned to ``preload_voxel``."""
        if k not in self._cache:
            from riga.geometry.sampling import voxel_downsample

            pts = depth_points(read_pgm(self.root / "depth" / f"{k + 1}.pgm"), SLAMBOOK_INTRINSICS,
                               SLAMBOOK_DEPTH_SCALE, self.max_depth)
            self._cache[k] = pts[voxel_downsample(pts, self.preload_voxel)] if self.preload_voxel > 0 else pts
        return self._cache[k]

    def __getitem__(self, i: int):
        from riga.data.pair import RegistrationPair
        from riga.geometry.cloud import PointCloud
        from riga.geometry.se3 import make_transform, random_rotation, transform_points

        if not 0 <= int(i) < len(self):
            raise IndexError(i)
        a, b = self.frame_pairs[int(i) % len(self.frame_pairs)]
        rng = np.random.default_rng([int(self.seed), int(i), 0x5EC])
        M = make_transform(random_rotation(rng), rng.uniform(-self.translation, self.translation, 3))
        T = np.linalg.inv(self.poses[b]) @ self.poses[a] @ np.linalg.inv(M)  # moved source -> target camera
        src = PointCloud(transform_points(M, self.frame(a)), sensor=M[:3, 3].copy())
        tgt = PointCloud(self.frame(b).copy(), sensor=np.zeros(3))
        return RegistrationPair(src, tgt, T, name=f"real-posed-{i}:frames {a + 1}-{b + 1}",
                                meta={"frames": (a + 1, b + 1)})


__all__ = ["PosedFramePairs", "read_pgm", "depth_points", "read_poses", "SLAMBOOK_INTRINSICS",
           "SLAMBOOK_DEPTH_SCALE"]
