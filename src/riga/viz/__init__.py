"""riga.viz: pictures of registrations.

PNG (Matplotlib, headless): :mod:`riga.viz.report` (``save_registration_figures``,
``show_before_after`` ...). Interactive offline HTML (Plotly): ``save_html(result, path)``,
``registration_figure(result)`` (inline in a notebook), ``save_map_html(clouds, poses,
edges, path)``. Imported on first use, so ``import riga`` does not load Plotly.
"""

from __future__ import annotations

_LAZY = {
    "save_html": "riga.viz.html", "save_pair_html": "riga.viz.html", "registration_figure": "riga.viz.html",
    "pair_figure": "riga.viz.html", "map_figure": "riga.viz.map_html", "save_map_html": "riga.viz.map_html",
    "save_registration_figures": "riga.viz.report", "save_pair_figures": "riga.viz.report",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'riga.viz' has no attribute {name!r}")
