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
