"""Regenerate docs/reliability.md from the hostile-input tests.

    python benchmarks/reliability_table.py

Runs ``pytest tests/test_hostile.py`` with RIGA_RELIABILITY_JSON set, so every case that
passes records its input, exit code and the one line riga printed; the page is that
record as a table. ``tests/test_hostile.py::test_reliability_doc_is_current`` fails when a
case's code or message no longer matches the page.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GROUPS = [("segfault", "1. A segfault"), ("garbage", "2. Garbage coordinates that were accepted with exit 0"),
          ("traceback", "3. Tracebacks"), ("refused", "4. Settings that are refused"), ("weights", "5. Weights"),
          ("lost output", "6. Output that was silently lost"), ("messages", "7. Messages that misled"),
          ("python api", "8. Python API (raises RigaError)")]

HEAD = """# Reliability: hostile input

What riga does with input a hostile user might give it (issue 15). Every row is a test in
`tests/test_hostile.py` that failed before its fix; this page is generated from those tests by
`python benchmarks/reliability_table.py` (do not edit by hand), and
`test_reliability_doc_is_current` fails when a row no longer matches what riga prints.
`<tmp>` stands for the test's scratch folder, `<riga>` for the checkout.

Exit codes: 0 success, 2 bad input (one line on stderr naming the problem), 130 interrupted.
Where a file is valid riga returns exactly its points; the fuzz suite (`tests/test_fuzz.py`,
hypothesis) and `benchmarks/fuzz_readers.py` (atheris) hold the readers to that.

Not covered: a Ctrl-C in the few milliseconds before the interpreter runs riga's first line
(Python itself prints that traceback).
"""


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "rows.jsonl"
        env = {**os.environ, "RIGA_RELIABILITY_JSON": str(out), "PYTHONPATH": str(ROOT / "src")}
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                               str(ROOT / "tests" / "test_hostile.py"), "--deselect",
                               "tests/test_hostile.py::test_reliability_doc_is_current"], cwd=ROOT, env=env)
        if proc.returncode != 0:
            print("reliability_table: some hostile cases fail; fix them first", file=sys.stderr)
            return 1
        rows = [json.loads(line) for line in out.read_text().splitlines()]
    parts = [HEAD]
    for key, title in GROUPS:
        mine = [r for r in rows if r["group"] == key]
        if not mine:
            continue
        parts += [f"\n## {title}\n", "| Input | Exit | Message |", "|---|---:|---|"]
        parts += [f"| {r['input']} | {r['code']} | {r['message'].replace('|', '/')} |" for r in mine]
    path = ROOT / "docs" / "reliability.md"
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
    print(f"wrote {path} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
