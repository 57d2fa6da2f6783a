"""Where riga finds real data: the RIGA_DATA setting (default ../shared/data)."""

from __future__ import annotations

import os
from pathlib import Path


def data_root() -> Path:
    """The real-data folder: $RIGA_DATA, else ``../shared/data`` from the current directory,
    else ``../shared/data`` beside the source checkout (``src/riga/paths.py`` -> checkout = parents[2])."""
    env = os.environ.get("RIGA_DATA")
    if env:
        return Path(env).expanduser().resolve()
    here = Path.cwd() / ".." / "shared" / "data"
    if here.is_dir():
        return here.resolve()
    return (Path(__file__).resolve().parents[2] / ".." / "shared" / "data").resolve()
