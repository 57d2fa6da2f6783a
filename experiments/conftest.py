"""The lab's tests share the product tests' fixtures (tests/conftest.py: the data root and the
moved scan) and import the lab package (experiments/lab) and tests' helpers (tests/_shapes.py)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(_HERE))  # `import lab`
sys.path.insert(0, str(_HERE.parent / "tests"))  # the tests' helper modules

_spec = importlib.util.spec_from_file_location("_riga_tests_conftest", _HERE.parent / "tests" / "conftest.py")
_shared = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_shared)
data_root = _shared.data_root
moved_scan = _shared.moved_scan
