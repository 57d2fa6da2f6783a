"""Size and build time of the interactive HTML view of a real pair, and its screenshot.

    .venv/bin/python benchmarks/html_view.py [--out DIR] [--tsne-points 3000] [--png docs/img/x.png]

Pair: 7-scenes-redkitchen fragments 5 (source) -> 0 (target) from
$RIGA_DATA/3dmatch/pairs.json, registered with the shipped indoor weights and judged by
its ground truth. Prints the page size split into plotly.js and the data, and the time
of each step; with headless Chromium (``riga.viz.browser``) it renders the page in the
"after + lines" and "t-SNE" states and writes them side by side as one PNG.
The PNG baseline beside it: the same pair's three PNGs (``save_registration_figures``)
from the same t-SNE colours, timed in the same run.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path


def _pair(data_root: Path):
    import numpy as np

    pairs = json.loads((data_root / "3dmatch" / "pairs.json").read_text())["pairs"]
    p = next(q for q in pairs if q["source"].endswith("cloud_bin_5.pth") and q["target"].endswith("cloud_bin_0.pth"))
    return data_root / p["source"], data_root / p["target"], np.asarray(p["T_source_to_target"])


def _state(fig, label: str):
    """A copy of ``fig`` opened in the state of the button ``label``."""
    import copy

    f = copy.deepcopy(fig)
    menu = f.layout.updatemenus[0]
    i = [b.label for b in menu.buttons].index(label)
    for t, v in zip(f.data, menu.buttons[i].args[0]["visible"]):
        t.visible = v
    menu.active = i
    return f


def _crop_white(img):
    import numpy as np

    a = np.asarray(img.convert("RGB"))
    rows = np.flatnonzero((a < 245).any(axis=(1, 2)))
    return img.crop((0, 0, img.width, int(rows.max()) + 8)) if len(rows) else img


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="folder for the pages (default: a temporary one)")
    ap.add_argument("--tsne-points", type=int, default=3000)
    ap.add_argument("--png", default=None, help="write the two-state screenshot here")
    ap.add_argument("--size", default="900x700", help="each screenshot's window, WxH")
    args = ap.parse_args(argv)

    import plotly
    import torch

    from riga.paths import data_root
    from riga.pipeline import register
    from riga.viz.html import registration_figure, save_html
    from riga.viz.report import save_registration_figures
    from riga.viz.summary import result_tsne_colors

    torch.set_num_threads(min(2, torch.get_num_threads()))
    out = Path(args.out or tempfile.mkdtemp(prefix="riga-html-view-"))
    out.mkdir(parents=True, exist_ok=True)
    src, tgt, G = _pair(data_root())
    clock = {}
    t = time.perf_counter()
    r = register(src, tgt, preset="indoor", keep_descriptors=True)
    clock["register"] = time.perf_counter() - t
    t = time.perf_counter()
    colors = result_tsne_colors(r, 0, args.tsne_points)[2:]
    clock[f"t-SNE ({args.tsne_points} points)"] = time.perf_counter() - t
    t = time.perf_counter()
    fig = registration_figure(r, gt_transform=G, colors=colors)
    page = save_html(fig, out / "redkitchen-5-0.html")
    clock["HTML page (figure + write)"] = time.perf_counter() - t
    t = time.perf_counter()
    pngs = save_registration_figures(r, out / "png", gt_transform=G, tsne_colors=colors)
    clock["baseline: the three PNGs"] = time.perf_counter() - t

    js = len(plotly.offline.get_plotlyjs().encode())
    size = page.stat().st_size
    print(f"# HTML view of redkitchen 5 -> 0 ({len(r.source):,} / {len(r.target):,} points) on "
          f"{platform.processor() or platform.machine()}, torch threads {torch.get_num_threads()}, "
          f"plotly {plotly.__version__}")
    print("\n| part | bytes | MB |\n|---|---:|---:|")
    for name, n in (("plotly.js (inlined)", js), ("data + layout", size - js), ("page", size),
                    ("baseline: the three PNGs", sum(p.stat().st_size for p in pngs.values()))):
        print(f"| {name} | {n:,} | {n / 1e6:.2f} |")
    print("\n| step | seconds |\n|---|---:|")
    for name, s in clock.items():
        print(f"| {name} | {s:.2f} |")
    print(f"\npage: {page}", flush=True)

    if args.png:
        from PIL import Image

        from riga.viz.browser import find_chromium, screenshot
        from riga.viz.html import write_figure_html

        if find_chromium() is None:
            print("no headless Chromium: no screenshot", file=sys.stderr)
            return 1
        w, h = (int(v) for v in args.size.lower().split("x"))
        shots = []
        for label in ("after + lines", "t-SNE"):
            p = write_figure_html(_state(fig, label), out / f"state-{label.replace(' + ', '-')}.html")
            t = time.perf_counter()
            shots.append(_crop_white(Image.open(screenshot(p, p.with_suffix(".png"), (w, h), timeout=300))))
            print(f"screenshot '{label}': {time.perf_counter() - t:.1f} s", flush=True)
        hh = max(s.height for s in shots)
        canvas = Image.new("RGB", (sum(s.width for s in shots) + 8, hh), "white")
        x = 0
        for s in shots:
            canvas.paste(s, (x, 0))
            x += s.width + 8
        Path(args.png).parent.mkdir(parents=True, exist_ok=True)
        canvas.save(args.png, optimize=True)
        print(f"screenshot: {args.png} ({Path(args.png).stat().st_size:,} bytes)")
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
