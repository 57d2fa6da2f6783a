"""Real posed RGB-D frames as registration pairs (lab.posed_frames, data kind real-posed).

The strict PGM reader is tested on files written here; the pairs on the shared slambook frames
(skipped without ../shared/data). Tolerance: under the authors' poses, frames 4 and 5 (the
closest pair) have more than half of the moved source within 5 cm of the target (observed
0.79); a random motion of the source does not change that (it is undone by the ground truth).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from riga.errors import InputError
from riga.geometry.se3 import transform_points
from riga.paths import data_root

SLAMBOOK = data_root() / "train-real" / "slambook-kinect-5-posed"


def _write_pgm(path, img: np.ndarray, maxval: int = 65535, comment: bool = False, extra: bytes = b""):
    h, w = img.shape
    head = b"P5\n" + (b"# made by a test\n" if comment else b"") + f"{w} {h}\n{maxval}\n".encode()
    body = img.astype(">u2" if maxval > 255 else np.uint8).tobytes()
    path.write_bytes(head + body + extra)


def test_read_pgm_round_trips_16_and_8_bit(tmp_path):
    from lab.posed_frames import read_pgm

    img = np.arange(12, dtype=np.uint16).reshape(3, 4) * 5000
    _write_pgm(tmp_path / "a.pgm", img, comment=True)
    assert np.array_equal(read_pgm(tmp_path / "a.pgm"), img)
    small = (np.arange(6).reshape(2, 3) * 40).astype(np.uint16)
    _write_pgm(tmp_path / "b.pgm", small, maxval=255)
    assert np.array_equal(read_pgm(tmp_path / "b.pgm"), small)


def test_read_pgm_refuses_what_is_not_one_p5_image(tmp_path):
    from lab.posed_frames import read_pgm

    img = np.ones((3, 4), np.uint16)
    _write_pgm(tmp_path / "long.pgm", img, extra=b"\x00\x01")
    (tmp_path / "p2.pgm").write_bytes(b"P2\n4 3\n255\n" + b"1 " * 12)
    (tmp_path / "head.pgm").write_bytes(b"P5\n4")
    (tmp_path / "size.pgm").write_bytes(b"P5\n4 x\n255\n" + bytes(12))
    for name, msg in (("long", "expected 24"), ("p2", "not a binary PGM"), ("head", "truncated"),
                      ("size", "non-integer"), ("missing", "does not exist")):
        with pytest.raises(InputError, match=msg):
            read_pgm(tmp_path / f"{name}.pgm")


def test_depth_points_back_project_through_the_intrinsics():
    from lab.posed_frames import depth_points

    depth = np.zeros((4, 5), np.uint16)
    depth[1, 3] = 2000  # 2 m at pixel u=3, v=1
    depth[2, 0] = 9000  # beyond max_depth
    pts = depth_points(depth, (100.0, 200.0, 2.0, 1.0), 1000.0, max_depth=5.0)
    assert np.allclose(pts, [[(3 - 2) * 2 / 100, 0.0, 2.0]])


@pytest.mark.skipif(not (SLAMBOOK / "pose.txt").is_file(), reason="needs ../shared/data/train-real")
def test_posed_pairs_carry_their_ground_truth():
    from lab.posed_frames import PosedFramePairs

    pairs = PosedFramePairs(n=20, seed=3)
    assert len(pairs) == 20 and len(pairs.frame_pairs) == 10
    p, q = pairs[9], pairs[19]  # frames 4-5 under two different motions
    assert p.meta["frames"] == q.meta["frames"] == (4, 5)
    for pair in (p, q):
        d, _ = cKDTree(pair.target.points).query(transform_points(pair.transform, pair.source.points))
        assert (d < 0.05).mean() > 0.5
        # the sensor moved with the source: the ground truth maps it onto the target camera's view
        assert np.allclose(transform_points(pair.transform, pair.source.sensor[None])[0],
                           (np.linalg.inv(pairs.poses[4]) @ pairs.poses[3])[:3, 3])
    assert not np.allclose(p.source.points[:10], q.source.points[:10])
    with pytest.raises(IndexError):
        pairs[20]


def test_posed_pairs_refuse_a_folder_without_poses(tmp_path):
    from lab.posed_frames import PosedFramePairs

    with pytest.raises(InputError, match="pose.txt"):
        PosedFramePairs(root=tmp_path)
    (tmp_path / "pose.txt").write_text("0 0 0 0 0 0 1\n0 0 0 0 0 0 2\n")
    with pytest.raises(InputError, match="unit quaternion"):
        PosedFramePairs(root=tmp_path)
