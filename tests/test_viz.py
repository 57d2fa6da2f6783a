"""riga.viz: headless pictures of a pair, correspondences and t-SNE descriptor colours."""

from __future__ import annotations

import argparse
import json
import warnings

import numpy as np
import pytest

from riga.errors import InputError
from riga.geometry.io import load_cloud, save_cloud
from riga.geometry.se3 import random_rotation
from riga.viz.render import SOURCE_COLOR, TARGET_COLOR
from riga.viz.command import add_visualize_arguments, load_transform, run_visualize
from riga.viz.report import save_registration_figures
from riga.viz.tsne import tsne_colors

SCENE = "3dmatch/fragments/7-scenes-redkitchen"
SIZE = (640, 320)  # small images keep the file fast; the size logic is the same
TSNE_SMALL = 150   # t-SNE subset for tests (the CLI default is 3000)


def _imread(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    return img[..., :3].astype(np.float64)


def _color_pixels(img: np.ndarray, color) -> int:
    """Pixels whose colour is ``s * color`` for a shade s in [0.5, 1.05] (depth shading)."""
    c = np.asarray(color, dtype=np.float64)
    px = img.reshape(-1, 3)
    s = px @ c / (c @ c)
    resid = np.linalg.norm(px - s[:, None] * c, axis=1)
    return int(np.sum((resid < 0.06) & (s > 0.5) & (s < 1.05)))


def _parse(argv):
    return add_visualize_arguments(argparse.ArgumentParser(prog="riga visualize")).parse_args(argv)


@pytest.fixture(scope="module")
def real_pair(data_root):
    pair = json.loads((data_root / "3dmatch" / "pairs.json").read_text())["pairs"][0]
    return data_root / pair["source"], data_root / pair["target"], np.asarray(pair["T_source_to_target"])


@pytest.fixture(scope="module")
def moved_copy(data_root):
    """A subsampled real fragment (first 4000 points) and an exact rigidly moved copy."""
    c = load_cloud(data_root / SCENE / "cloud_bin_0.pth").select(np.arange(4000))
    T = np.eye(4)
    T[:3, :3] = random_rotation(np.random.default_rng(1))
    T[:3, 3] = [0.3, -0.2, 0.5]
    return c, c.transformed(T), T


@pytest.fixture(scope="module")
def copy_result(moved_copy):
    from riga.pipeline import register

    c, moved, T = moved_copy
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = register(c, moved, voxel_size=0, target_sensor=T[:3, 3], keep_descriptors=True, preset="indoor",
                     weights=None)
    assert np.allclose(r.transformation, T, atol=1e-6)
    return r


@pytest.mark.slow
def test_visualize_with_transform_file(real_pair, tmp_path, capsys):
    src, tgt, T = real_pair
    tfile = tmp_path / "T.txt"
    np.savetxt(tfile, T)
    out = tmp_path / "figs"
    rc = run_visualize(_parse([str(src), str(tgt), "--transform", str(tfile), "--out", str(out),
                               "--size", f"{SIZE[0]}x{SIZE[1]}"]))
    assert rc == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(out / "before_after.png")]
    img = _imread(out / "before_after.png")
    assert img.shape[:2] == (SIZE[1], SIZE[0])
    assert img.std() > 0.05
    # before (top row) and after (bottom row) differ
    h = img.shape[0]
    before, after = img[: h // 2], img[h // 2:]
    assert abs(before.mean() - after.mean()) > 1e-3 or abs(before.std() - after.std()) > 1e-3
    assert np.abs(before.mean(axis=(0, 1)) - after.mean(axis=(0, 1))).max() > 1e-3
    # both clouds' colours in the after picture
    assert _color_pixels(after, SOURCE_COLOR) > 200
    assert _color_pixels(after, TARGET_COLOR) > 200


def test_json_transform_and_bad_files(real_pair, tmp_path):
    _, _, T = real_pair
    j = tmp_path / "t.json"
    j.write_text(json.dumps({"transformation": T.tolist(), "fitness": 0.5}))
    assert np.allclose(load_transform(j), T)
    bad = {"missing.txt": None, "short.txt": "1 0 0\n0 1 0\n0 0 1\n", "words.txt": "a b c d\n",
           "nokey.json": json.dumps({"T": T.tolist()}), "notrot.txt": "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"}
    for name, text in bad.items():
        p = tmp_path / name
        if text is not None:
            p.write_text(text)
        with pytest.raises(InputError):
            load_transform(p)
    with pytest.raises(SystemExit):  # --transform and --register are exclusive, one required
        _parse(["a", "b", "--out", str(tmp_path)])


@pytest.mark.slow
def test_tsne_deterministic_and_copy_consistent(copy_result):
    sd, td = copy_result.source_descriptors, copy_result.target_descriptors
    assert np.array_equal(sd.point_rows, td.point_rows)
    a1, b1 = tsne_colors(sd.point_desc, td.point_desc, seed=0, max_points=TSNE_SMALL, max_iter=250)
    a2, b2 = tsne_colors(sd.point_desc, td.point_desc, seed=0, max_points=TSNE_SMALL, max_iter=250)
    assert np.array_equal(a1, a2) and np.array_equal(b1, b2)
    assert a1.shape == (len(sd.point_rows), 3) and 0 <= a1.min() and a1.max() <= 1
    assert a1.std(0).min() > 0.05  # a real spread of colours
    # the same rows of the source and its moved copy get the same colour
    assert np.abs(a1 - b1).max() <= 1e-6
    # identical descriptors, exactly
    c1, c2 = tsne_colors(sd.point_desc, sd.point_desc.copy(), seed=3, max_points=60, max_iter=250)
    assert np.array_equal(c1, c2)


@pytest.mark.slow
def test_save_registration_figures(copy_result, tmp_path):
    paths = save_registration_figures(copy_result, tmp_path, prefix="x_", size=SIZE, tsne_points=TSNE_SMALL)
    assert set(paths) == {"before_after", "correspondences", "tsne"}
    for p in paths.values():
        assert p.name.startswith("x_") and _imread(p).shape[:2] == (SIZE[1], SIZE[0])
    img = _imread(paths["correspondences"])
    green = (img[..., 1] > 0.5) & (img[..., 0] < 0.4) & (img[..., 2] < 0.4)
    assert green.sum() > 100  # the copy's correspondences are inliers


@pytest.mark.slow
def test_visualize_register(moved_copy, tmp_path, capsys):
    c, moved, T = moved_copy
    a, b = save_cloud(tmp_path / "a.npy", c), save_cloud(tmp_path / "b.npy", moved)
    out = tmp_path / "reg"
    rc = run_visualize(_parse([str(a), str(b), "--register", "--weights", "none", "--voxel-size", "0",
                               "--target-sensor", *map(str, T[:3, 3]), "--out", str(out),
                               "--size", "500x300", "--tsne-points", str(TSNE_SMALL)]))
    assert rc == 0
    printed = capsys.readouterr().out.split()
    names = ["before_after.png", "correspondences.png", "tsne.png"]
    assert sorted(printed) == sorted(str(out / n) for n in names)
    for n in names:
        img = _imread(out / n)
        assert img.shape[:2] == (300, 500) and img.std() > 0.05
