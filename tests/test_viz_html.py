"""riga.viz.html / map_html: one self-contained offline HTML page per registration or map,
opened in headless Chromium where it is installed (CI installs it: scripts/setup.sh)."""

from __future__ import annotations

import argparse
import json
import os
import re
import warnings

import numpy as np
import pytest

from riga.errors import InputError
from riga.viz.render import INLIER_COLOR, OUTLIER_COLOR, SOURCE_COLOR, TARGET_COLOR

CAP = 6000        # view points per cloud in these tests (the built-in pair has 30,000)
TSNE_SMALL = 150  # t-SNE subset (the default is 3000)


def _hex(c) -> str:
    return "#" + "".join(f"{int(round(255 * v)):02x}" for v in c)


@pytest.fixture(scope="module")
def demo():
    """The built-in indoor pair (riga demo's virtual scans, moved by a large rotation), registered."""
    from riga.demo import demo_pair
    from riga.model.weights import shipped_weights
    from riga.pipeline import register

    weights = shipped_weights("indoor")
    pair, _ = demo_pair("indoor", 0, trained=weights is not None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = register(pair.source, pair.target, preset="indoor", weights=weights, voxel_size=0.0, keep_descriptors=True)
    return pair, r


@pytest.fixture(scope="module")
def demo_page(demo, tmp_path_factory):
    from riga.viz.html import registration_figure, save_html

    pair, r = demo
    fig = registration_figure(r, gt_transform=pair.transform, max_points=CAP, tsne_points=TSNE_SMALL, show_lines=True)
    path = save_html(fig, tmp_path_factory.mktemp("html") / "pair.html")
    return fig, path


def _trace(fig, mode_button: str, name: str):
    """The trace called ``name`` that the button ``mode_button`` shows."""
    b = next(b for b in fig.layout.updatemenus[0].buttons if b.label == mode_button)
    vis = b.args[0]["visible"]
    found = [t for t, v in zip(fig.data, vis) if v and t.name == name]
    assert len(found) == 1, (mode_button, name, len(found))
    return found[0]


def _xyz(trace) -> np.ndarray:
    return np.stack([np.asarray(trace.x, dtype=np.float64), np.asarray(trace.y, dtype=np.float64),
                     np.asarray(trace.z, dtype=np.float64)], 1)


def _segments(trace) -> np.ndarray:
    """(K, 2, 3) segments of a NaN-separated line trace."""
    p = _xyz(trace)
    assert len(p) % 3 == 0 and np.isnan(p[2::3]).all()
    return np.stack([p[0::3], p[1::3]], 1)


@pytest.mark.slow
def test_page_is_self_contained_and_small(demo_page):
    import plotly

    fig, path = demo_page
    text = path.read_text(encoding="utf-8")
    size = path.stat().st_size
    # plotly.js is inlined: the page is bigger than the library and loads nothing
    assert len(plotly.offline.get_plotlyjs()) < size < 10e6
    assert "plotly.js v" in text[:20000]
    tags = re.findall(r"<(?:script|link|img|iframe)\b[^>]*>", text, re.I)
    assert tags and not [t for t in tags if re.search(r"\b(?:src|href)\s*=", t, re.I)], tags
    assert not re.search(r"@import\s+(?:url\()?['\"]?https?:", text)
    assert not [n for n in os.listdir(path.parent) if n.endswith(".tmp")]  # the atomic write left nothing


@pytest.mark.slow
def test_header_modes_and_subsampling(demo, demo_page):
    pair, r = demo
    fig, _ = demo_page
    from riga.viz.html import header_text

    head = header_text(fig)
    for word in (r.estimator, f"{r.num_inliers}/{r.num_correspondences} inliers", f"fitness {r.fitness:.2f}",
                 "success" if r.success else "NOT successful", "RRE", "RTE", "voxel-subsampled"):
        assert word in head, (word, head)
    assert [b.label for b in fig.layout.updatemenus[0].buttons] == [
        "before", "after", "t-SNE", "before + lines", "after + lines", "t-SNE + lines"]
    meta = fig.layout.meta["riga"]
    # one voxel size for both, near the smallest that keeps each under the cap
    assert all(0.5 * CAP < n <= CAP for n in meta["view_points"]), meta
    from riga.geometry.sampling import voxel_downsample

    assert max(len(voxel_downsample(c.points, 0.9 * meta["voxel"])) for c in (r.source, r.target)) > CAP


@pytest.mark.slow
def test_traces_follow_the_poses(demo, demo_page):
    pair, r = demo
    fig, _ = demo_page
    T = r.transformation
    before = _xyz(_trace(fig, "before", "source"))
    after = _xyz(_trace(fig, "after", "source"))
    assert np.allclose(before @ T[:3, :3].T + T[:3, 3], after, atol=1e-4)
    # the view points are rows of the input cloud
    src = r.source.points
    d = np.abs(src[:, None, :2] - before[None, :50, :2]).sum(-1).min(0)
    assert d.max() < 1e-5
    assert _trace(fig, "after", "source").marker.color == _hex(SOURCE_COLOR)
    assert _trace(fig, "after", "target").marker.color == _hex(TARGET_COLOR)
    # t-SNE: many colours, source beside the target (no overlap along the shift)
    cs = _trace(fig, "t-SNE", "source").marker.color
    assert len(cs) == len(_trace(fig, "t-SNE", "source").x) and len(set(cs)) > 50
    # lines: inliers green / outliers red, judged by the ground truth, <= MAX_LINES drawn
    from riga.viz.render import MAX_LINES

    inl, out = _trace(fig, "after + lines", "inliers"), _trace(fig, "after + lines", "outliers")
    assert inl.line.color == _hex(INLIER_COLOR) and out.line.color == _hex(OUTLIER_COLOR)
    si, so = _segments(inl), _segments(out)
    assert len(si) + len(so) == min(MAX_LINES, r.num_correspondences)
    G = pair.transform
    # an inlier's source end, moved back by the estimate then by the truth, is within the threshold
    a = (si[:, 0] - T[:3, 3]) @ T[:3, :3]  # source frame
    err = np.linalg.norm(a @ G[:3, :3].T + G[:3, 3] - si[:, 1], axis=1)
    assert len(si) > 0 and err.max() < 0.1 + 1e-4
    # the same lines in the "before" pose start at the input source points
    bi = _segments(_trace(fig, "before + lines", "inliers"))
    assert np.allclose(bi[:, 0], a, atol=1e-4) and np.allclose(bi[:, 1], si[:, 1], atol=1e-6)


def test_view_voxel_size():
    from riga.geometry.sampling import voxel_downsample
    from riga.viz.html import view_voxel_size

    rng = np.random.default_rng(0)
    plane = np.c_[rng.uniform(0, 4, (50_000, 2)), rng.normal(0, 0.002, 50_000)]
    assert view_voxel_size([plane[:100]], 1000) == 0.0
    v = view_voxel_size([plane, plane[:20_000]], 5000)
    assert 4000 < len(voxel_downsample(plane, v)) <= 5000 < len(voxel_downsample(plane, 0.95 * v))
    w = view_voxel_size([plane, plane], 5000, total=True)
    assert 2 * len(voxel_downsample(plane, w)) <= 5000 and w > v
    with pytest.raises(InputError):
        view_voxel_size([plane], 0)


def _parse(argv):
    from riga.viz.command import add_visualize_arguments

    return add_visualize_arguments(argparse.ArgumentParser(prog="riga visualize")).parse_args(argv)


@pytest.mark.slow
def test_cli_html(demo, tmp_path, capsys):
    from riga import cli
    from riga.geometry.io import save_cloud
    from riga.viz.command import run_visualize

    pair, r = demo
    src = save_cloud(tmp_path / "s.npy", pair.source.select(np.arange(3000)))
    tgt = save_cloud(tmp_path / "t.npy", pair.source.select(np.arange(3000)).transformed(pair.transform))
    tf = tmp_path / "T.txt"
    np.savetxt(tf, pair.transform)
    rc = run_visualize(_parse([str(src), str(tgt), "--transform", str(tf), "--html", str(tmp_path / "v.html"),
                               "--gt", str(tf)]))
    assert rc == 0 and capsys.readouterr().out.split() == [str(tmp_path / "v.html")]
    text = (tmp_path / "v.html").read_text()
    assert "RRE 0.00 deg" in text and "all points shown" in text
    # --register: PNGs and the page from one t-SNE
    rc = run_visualize(_parse([str(src), str(tgt), "--register", "--weights", "none", "--voxel-size", "0",
                               "--target-sensor", *map(str, pair.transform[:3, 3]), "--html",
                               str(tmp_path / "r.html"), "--out", str(tmp_path / "png"), "--tsne-points",
                               str(TSNE_SMALL), "--size", "400x200", "--view-points", "2000"]))
    printed = capsys.readouterr().out.split()
    assert rc == 0 and str(tmp_path / "r.html") in printed and str(tmp_path / "png" / "tsne.png") in printed
    assert "voxel-subsampled at" in (tmp_path / "r.html").read_text()  # 3000 points, 2000 shown
    # bad output paths: exit 2, one line, nothing written
    for extra in (["--html", str(tmp_path / "v.png")], ["--html", str(tmp_path / "no" / "v.html")], []):
        rc = cli.main(["visualize", str(src), str(tgt), "--transform", str(tf), *extra])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and err.startswith("riga: error:") and "\n" not in err, err
    assert not (tmp_path / "no").exists()


@pytest.mark.slow
def test_notebook_inline_figure(demo_page):
    import plotly.io as pio

    fig, _ = demo_page
    old = pio.renderers.default
    try:
        pio.renderers.default = "notebook"  # what Jupyter picks; offline: plotly.js goes into the notebook
        bundle = fig._repr_mimebundle_({}, {})
    finally:
        pio.renderers.default = old
    html = bundle["text/html"]
    assert "Plotly.newPlot" in html and "scatter3d" in html


def _map_inputs():
    rng = np.random.default_rng(2)
    clouds, poses = [], []
    for k in range(5):
        c = np.c_[rng.uniform(-1, 1, (4000, 2)), rng.normal(0, 0.01, 4000)]
        clouds.append(c)
        T = np.eye(4)
        a = 0.4 * k
        T[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
        T[:3, 3] = [2.0 * np.cos(a), 2.0 * np.sin(a), 0.1 * k]
        poses.append(T)
    edges = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 0), (1, 3, "pruned"), (0, 2, True)]
    return clouds, np.stack(poses), edges


def test_map_html(tmp_path):
    from riga.viz.html import header_text
    from riga.viz.map_html import EDGE_COLORS, map_figure, save_map_html

    clouds, poses, edges = _map_inputs()
    fig = map_figure(clouds, poses, edges, max_points=8000)
    scans = [t for t in fig.data if re.fullmatch(r"scan \d+", t.name)]
    assert len(scans) == 5 and len({t.marker.color for t in scans}) == 5
    # each scan is drawn in the map frame: its view points are its own points moved by its pose
    for k, t in enumerate(scans):
        p = _xyz(t)
        back = (p - poses[k][:3, 3]) @ poses[k][:3, :3]
        assert np.abs(back[:, 2]).max() < 0.06 and np.abs(back[:, :2]).max() <= 1.0 + 1e-4
    assert sum(len(t.x) for t in scans) <= 8000
    by_name = {t.name: t for t in fig.data}
    odo, loop, pruned = by_name["odometry edges (4)"], by_name["loop closures (2)"], by_name["pruned edges (1)"]
    assert (odo.line.color, loop.line.color, pruned.line.color) == (
        EDGE_COLORS["odometry"], EDGE_COLORS["loop"], EDGE_COLORS["pruned"]) and loop.line.color != odo.line.color
    seg = _segments(loop)
    want = {tuple(np.round(np.r_[poses[i][:3, 3], poses[j][:3, 3]], 4)) for i, j in ((4, 0), (0, 2))}
    assert {tuple(np.round(s.reshape(-1), 4)) for s in seg} == want
    assert "5 scans, 7 pose-graph edges (4 odometry, 2 loop closures, 1 pruned)" in header_text(fig)
    path = save_map_html(clouds, poses, edges, tmp_path / "map.html")
    assert 4e6 < path.stat().st_size < 10e6
    for bad in (dict(poses=poses[:4]), dict(edges=[(0, 5)]), dict(edges=[(0, 1, "wrong")]), dict(edges=[(1, 1)])):
        kw = dict(clouds=clouds, poses=poses, edges=edges, path=tmp_path / "bad.html") | bad
        with pytest.raises(InputError):
            save_map_html(**kw)
    assert not (tmp_path / "bad.html").exists()


# ---- headless Chromium ------------------------------------------------------------------
@pytest.fixture(scope="module")
def chromium():
    from riga.viz.browser import find_chromium

    exe = find_chromium()
    if exe is None:
        if os.environ.get("CI", "") not in ("", "false", "0"):
            pytest.fail("CI must run the browser test: scripts/setup.sh installs Debian's chromium when CI is set")
        pytest.skip("headless Chromium not found: `apt-get install chromium` (or RIGA_CHROMIUM=1 bash "
                    "scripts/setup.sh, or set RIGA_CHROMIUM_BIN) to run the browser test")
    return exe


def _share(img: np.ndarray, color, tol: float = 60.0) -> float:
    """Fraction of pixels within ``tol`` (0-255 RGB distance) of ``color``, or of its shades."""
    c = np.asarray(color, dtype=np.float64) * 255
    px = img.reshape(-1, 3).astype(np.float64)
    s = np.clip(px @ c / (c @ c), 0.5, 1.05)
    return float(np.mean(np.linalg.norm(px - s[:, None] * c, axis=1) < tol))


@pytest.mark.slow
def test_chromium_screenshot_is_not_blank(chromium, demo_page, tmp_path):
    from PIL import Image

    from riga.viz.browser import screenshot

    _, path = demo_page
    png = screenshot(path, tmp_path / "pair.png", size=(1000, 700), timeout=120)
    img = np.asarray(Image.open(png).convert("RGB"))
    assert img.shape[:2] == (700, 1000)
    # the WebGL scene drew: both clouds' colours and the lines cover a real share of the pixels
    blue, yellow = _share(img, SOURCE_COLOR), _share(img, TARGET_COLOR)
    assert blue > 0.01 and yellow > 0.01, (blue, yellow)
    assert _share(img, OUTLIER_COLOR, 50) + _share(img, INLIER_COLOR, 50) > 1e-4
    q = (img // 32).reshape(-1, 3)
    _, counts = np.unique(q, axis=0, return_counts=True)
    assert (counts > 0.002 * len(q)).sum() >= 4  # several distinct colours, each on a real share
    assert np.mean(img.sum(-1) < 720) > 0.08     # not a white page


@pytest.mark.slow
def test_chromium_buttons_switch_modes(chromium, demo_page):
    """Clicking each button in the page shows exactly the traces its arguments name."""
    from riga.viz.browser import click_button_js, probe

    fig, path = demo_page
    n = len(fig.layout.updatemenus[0].buttons)
    clicks = "".join(f"{click_button_js(i)} seen.push(gd._fullData.map(function (d) {{ return d.visible === true; }}));"
                     for i in range(n))
    script = ("var gd = document.querySelector('.js-plotly-plot'); var seen = [];" + clicks
              + "rigaReport(JSON.stringify({seen: seen, active: gd._fullLayout.updatemenus[0].active}));")
    got = json.loads(probe(path, script, timeout=120))
    want = [list(b.args[0]["visible"]) for b in fig.layout.updatemenus[0].buttons]
    assert got["seen"] == want and got["active"] == n - 1
