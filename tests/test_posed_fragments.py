"""Real training pairs from a posed depth sequence (riga.data.posed_sequence, riga.data.posed_fragments):
strict readers, fusion in the first camera's frame, pairs by overlap from the poses, the held-out walk."""

from __future__ import annotations

import numpy as np
import pytest

from riga.data.posed_fragments import PosedFragmentPairs, fragment_overlap, fuse_frames
from riga.data.posed_sequence import (
    PosedDepthSequence,
    back_project,
    check_rigid,
    read_depth_png,
    read_intrinsics,
    read_pose_matrices,
)
from riga.errors import InputError
from riga.geometry.se3 import make_transform, random_rotation, transform_points

K = (100.0, 100.0, 31.5, 23.5)


def _wall_depth(shape=(48, 64)) -> np.ndarray:
    """Millimetre depth of the wall z = 2.005 m seen by a camera looking along +z from z = 0 (not on
    a TSDF voxel boundary, where a surface has no zero crossing to extract)."""
    return np.full(shape, 2005, np.uint16)


def _write_sequence(root, n=6, shift=0.05):
    from PIL import Image

    (root / "depth").mkdir(parents=True)
    poses = []
    for k in range(n):
        P = make_transform(np.eye(3), np.array([shift * k, 0.0, 0.0]))
        Image.fromarray(_wall_depth()).save(root / "depth" / f"{k:05d}.png")
        poses.append(P)
    (root / "poses.txt").write_text("\n".join(" ".join(f"{x:.9f}" for x in P.ravel()) for P in poses) + "\n")
    (root / "K.txt").write_text(f"{K[0]} 0 {K[2]}\n0 {K[1]} {K[3]}\n0 0 1\n")
    return poses


def test_the_readers_return_the_files_values(tmp_path):
    poses = _write_sequence(tmp_path)
    seq = PosedDepthSequence.open(tmp_path)
    assert len(seq) == 6 and np.allclose(seq.poses, poses)
    assert seq.intrinsics == K
    d = seq.depth(0)
    assert d.dtype == np.uint16 and d.shape == (48, 64) and d[24, 32] == 2005
    pts = seq.points(0)
    assert pts.shape[0] == 48 * 64 and np.allclose(pts[:, 2], 2.005, atol=1e-6)


@pytest.mark.parametrize("text, message", [
    ("1 2 3\n", "expected 16 numbers"),
    ("a " * 16 + "\n", "not numbers"),
    (" ".join(["2", "0", "0", "0", "0", "2", "0", "0", "0", "0", "2", "0", "0", "0", "0", "1"]) + "\n", "not a rigid"),
    (" ".join(["1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "-1", "0", "0", "0", "0", "1"]) + "\n", "not a rigid"),
    (" ".join(["1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "1", "0", "0", "0", "1", "1"]) + "\n", "not a rigid"),
    ("nan " * 16 + "\n", "finite"),
    ("\n\n", "no poses"),
])
def test_pose_files_that_lie_are_refused(tmp_path, text, message):
    p = tmp_path / "poses.txt"
    p.write_text(text)
    with pytest.raises(InputError, match=message):
        read_pose_matrices(p)


def test_a_sequence_with_other_counts_bad_images_or_intrinsics_is_refused(tmp_path):
    from PIL import Image

    _write_sequence(tmp_path, n=3)
    (tmp_path / "poses.txt").write_text((tmp_path / "poses.txt").read_text().splitlines()[0] + "\n")
    with pytest.raises(InputError, match="1 poses in poses.txt for 3 depth images"):
        PosedDepthSequence.open(tmp_path)
    bad = tmp_path / "depth" / "00001.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 40)  # a PNG header and no image
    with pytest.raises(InputError, match="cannot decode"):
        read_depth_png(bad)
    Image.fromarray(np.zeros((4, 4, 3), np.uint8)).save(bad)
    with pytest.raises(InputError, match="16-bit single-channel"):
        read_depth_png(bad)
    Image.fromarray(np.zeros((10, 10), np.uint16)).save(bad)
    with pytest.raises(InputError, match=r"shape \(10, 10\), expected \(48, 64\)"):
        read_depth_png(bad, (48, 64))
    (tmp_path / "K.txt").write_text("1 0 0\n0 1 0\n")
    with pytest.raises(InputError, match="3x3"):
        read_intrinsics(tmp_path / "K.txt")
    with pytest.raises(InputError, match="not a rigid"):
        check_rigid(np.diag([1.0, 1.0, 1.0, 2.0]), "x")


def test_back_projection_follows_the_pinhole_model():
    d = np.zeros((48, 64), np.uint16)
    d[10, 20] = 1500
    p = back_project(d, K, 1000.0, 4.0)
    assert np.allclose(p, [[(20 - K[2]) * 1.5 / K[0], (10 - K[3]) * 1.5 / K[1], 1.5]])
    d[10, 20] = 4500  # beyond max_depth
    assert len(back_project(d, K, 1000.0, 4.0)) == 0


def test_fused_fragments_sit_in_their_first_cameras_frame(tmp_path):
    """Frames of a camera sliding along x, fused: the wall z = 2 of the world lies at z = 2 in the
    first camera's frame, and it spans what the frames saw together (wider than one frame)."""
    _write_sequence(tmp_path, n=6, shift=0.1)
    seq = PosedDepthSequence.open(tmp_path)
    one = fuse_frames(seq, [0], 0.025)
    fused = fuse_frames(seq, list(range(6)), 0.025)
    assert np.abs(fused[:, 2] - 2.005).max() < 0.03
    assert fused[:, 0].max() - one[:, 0].max() > 0.1  # later frames saw further along x (surfaces seen 3+ times)
    later = fuse_frames(seq, [3], 0.025)
    rel = np.linalg.inv(seq.poses[0]) @ seq.poses[3]  # frame 3 -> frame 0
    assert fragment_overlap(later, one, rel, 0.0375) > 0.4


def test_hololens_fragment_pairs_overlap_as_labelled_and_the_walk_is_split(data_root):
    """The real walk: pairs carry ground truth that aligns their clouds to the overlap they are
    labelled with, training and validation fragments share no frame, and the validation pairs come
    from the last fifth of the walk."""
    root = data_root / "train-real" / "hololens-office-373-posed"
    if not root.is_dir():
        pytest.skip("no HoloLens sequence in the data root")
    val = PosedFragmentPairs(split="val", stride=10, overlap_range=(0.1, 1.0), n=4, seed=0)
    train = PosedFragmentPairs(split="train", frames=120, overlap_range=(0.1, 0.3), n=4, seed=0)
    assert min(min(r) for r in val.runs) >= int(round(373 * 0.8)) > max(max(r) for r in train.runs)
    for ds, lo, hi in ((val, 0.1, 1.0), (train, 0.1, 0.3)):
        for i in range(len(ds)):
            p = ds[i]
            assert lo <= p.overlap <= hi
            assert fragment_overlap(p.source.points, p.target.points, p.transform, 0.0375) == pytest.approx(p.overlap)
            moved_sensor = transform_points(p.transform, p.source.sensor[None])[0]  # the source's camera in the target
            assert np.linalg.norm(moved_sensor) < 10.0


def test_pairs_are_seeded_and_moved(tmp_path):
    _write_sequence(tmp_path, n=30, shift=0.03)
    a = PosedFragmentPairs(root=tmp_path, frames_per_fragment=5, stride=5, val_fraction=0.2, n=3, seed=4,
                           overlap_range=(0.1, 1.0))
    b = PosedFragmentPairs(root=tmp_path, frames_per_fragment=5, stride=5, val_fraction=0.2, n=3, seed=4,
                           overlap_range=(0.1, 1.0))
    p, q = a[0], b[0]  # the fusion's point order is fixed (Open3D's hash map has none)
    assert np.array_equal(p.source.points, q.source.points) and np.array_equal(p.transform, q.transform)
    R = p.transform[:3, :3]
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-9) and abs(np.linalg.det(R) - 1) < 1e-9
    with pytest.raises(InputError, match="split must be"):
        PosedFragmentPairs(root=tmp_path, split="test")
    with pytest.raises(InputError, match="overlap_range"):
        PosedFragmentPairs(root=tmp_path, overlap_range=(0.5, 0.2))

