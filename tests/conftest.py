"""Shared test fixtures. Real data is read through RIGA_DATA (default ../shared/data)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("RIGA_DATA", ROOT.parent / "shared" / "data")).resolve()


@pytest.fixture(scope="session")
def data_root() -> Path:
    if not DATA.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"real data not found at {DATA}: CI must see ../shared/data (or set RIGA_DATA)")
        pytest.skip(f"real data not found at {DATA} (set RIGA_DATA)")
    return DATA


@pytest.fixture(scope="module")
def moved_scan():
    """(source, target, T): a virtual-scanner fragment and a copy of it under a random rigid
    motion T (sensor moved with it), for the FPFH-path tests (test_fusion, test_fpfh_pose)."""
    import numpy as np

    from riga.data import synthetic as S
    from riga.geometry.se3 import make_transform, random_rotation, transform_points

    pair = S.make_indoor_pair(3, overlap_range=(0.5, 1.0), n_views=4, max_points=6000)
    rng = np.random.default_rng(4)
    T = make_transform(random_rotation(rng), rng.uniform(-1, 1, 3))
    src = pair.source
    tgt = type(src)(transform_points(T, src.points), sensor=transform_points(T, src.sensor[None])[0])
    return src, tgt, T
