"""Regenerate docs/reliability.md from the hostile-input tests.

    python benchmarks/reliability_table.py

Runs ``pytest tests/test_hostile.py tests/test_hostile_commands.py`` with RIGA_RELIABILITY_JSON
set, so every case that passes records its input, exit code and the one line riga printed (or
what it did, for a command that now gives the right answer); the page is that record as
tables, after the policy text below with the numbers of the recorded signal and fuzz runs.
``test_reliability_doc_is_current`` / ``test_commands_doc_is_current`` fail when a case's code
or message no longer matches the page.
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
          ("python api", "8. Python API (raises RigaError)"),
          ("command crashes and hangs", "9. Commands: crashes and hangs"),
          ("command tracebacks", "10. Commands: tracebacks"),
          ("command silent wrong answers", "11. Commands: silent wrong answers (exit 0)"),
          ("command partial outputs", "12. Commands: partial outputs")]
TESTS = ["tests/test_hostile.py", "tests/test_hostile_commands.py"]
DOC_CHECKS = ["tests/test_hostile.py::test_reliability_doc_is_current",
              "tests/test_hostile_commands.py::test_commands_doc_is_current"]

HEAD = """# Reliability: hostile input

What riga does with input a hostile user might give it (issues 15 and 40), and only what was
tested. Every row below is a test in `tests/test_hostile.py` or `tests/test_hostile_commands.py`
that failed before its fix; the rows are generated from those tests by
`python benchmarks/reliability_table.py` (do not edit them by hand), and the tests
`test_reliability_doc_is_current` and `test_commands_doc_is_current` fail when a row no longer
matches what riga prints. `<tmp>` stands for the test's scratch folder, `<riga>` for the checkout.

## Exit codes and messages

0 success; 2 bad input, with one line on stderr starting `riga: error:` (argument errors
too: the parser prints one line, not its usage); 3 `riga batch` / `riga map` when some pairs
failed (`riga map` writes nothing when the registered pairs do not link every scan); 1 a bug
(a traceback). Stopped by a signal: 128 + its number, with one line (`riga: interrupted`,
`riga: stopped by SIGTERM`, `riga: stopped by SIGHUP`).

## Signals

SIGINT, SIGTERM and SIGHUP exit 130, 143 and 129. The handler (`riga.interrupts`) never raises
into the program: it removes the run's temporary files and new folders and ends the process
(`os._exit`), so nothing of an interrupted run is left. `riga batch` and `riga map` stop after
the pair in hand (a second signal stops at once); the batch store keeps the pairs it finished.
`riga train` stops after the step in hand and writes its checkpoint.
`tests/test_signals.py` sends each signal at a random moment between the instant the handlers
are installed and 1.1 times the command's run time: SIGINT and SIGHUP to the process group
(as a terminal does), SIGTERM to the process; a signal riga was started with ignored (`nohup`)
stays ignored. Recorded run (`RIGA_SIGNAL_TRIES=20 python -m pytest tests/test_signals.py`,
36 minutes niced on 2 busy cores; 24 command/signal pairs of 20 tries each; a try that
finished before its signal exits 0):

SIGNAL_TABLE

Not covered: a signal before the interpreter runs riga's first line (Python itself handles it);
`riga benchmark`'s figures (`riga.evaluation.tables`) are written outside the transaction.

## Outputs

Every command but `train` writes its outputs as one transaction (`riga.atomic`): each file is
staged beside its target, and all are renamed at the end, after standard output was flushed; a
run that fails or is stopped leaves none of them, nor the folders it created. Output paths are
checked before any work: a parent that exists (or a folder riga may create) and is writable,
not a directory, two options never naming one file. A symbolic link is followed (its target
is written), a character device such as `/dev/null` or a FIFO with a reader is written into,
a FIFO without a reader is refused (exit 2) and a block device or socket is refused; none is
ever replaced by a regular file. The batch store (`results.sqlite`) is written pair by pair on
purpose: each row is committed as its pair finishes, and a row counts for a rerun only for the
same SHA-256 of both files and of the settings.

## Fuzzing

`tests/test_fuzz.py` (readers, register options, YAML configs) and `tests/test_fuzz_commands.py`
(pair lists, pairs.json and gt.log pair sources, batch stores, `--loops`, `--sensors`, est.log,
config and transform files, every option of every command but `train`, random command lines),
hypothesis property tests: each input is accepted and well-formed or refused with an InputError
(exit 2, one line). Recorded run of `tests/test_fuzz_commands.py`: FUZZ_LINE

`benchmarks/fuzz_readers.py` (atheris) fuzzes the readers.
"""

SIGNAL_TABLE = """| command | SIGINT: exits | SIGTERM: exits | SIGHUP: exits | segfaults | temp files or partial outputs left |
|---|---|---|---|---:|---:|
| `register` | 130 ×17, 0 ×3 | 143 ×20 | 129 ×18, 0 ×2 | 0 | 0 |
| `batch` | 130 ×17, 0 ×3 | 143 ×20 | 129 ×20 | 0 | 0 |
| `map` | 130 ×11, 0 ×9 | 143 ×19, 0 ×1 | 129 ×18, 0 ×2 | 0 | 0 |
| `visualize` | 130 ×17, 0 ×3 | 143 ×14, 0 ×6 | 129 ×20 | 0 | 0 |
| `evaluate` | 130 ×16, 0 ×4 | 143 ×14, 0 ×6 | 129 ×19, 0 ×1 | 0 | 0 |
| `demo` | 130 ×17, 0 ×3 | 143 ×15, 0 ×5 | 129 ×18, 0 ×2 | 0 | 0 |
| `train` | 130 ×19, 0 ×1 | 143 ×20 | 129 ×18, 0 ×2 | 0 | 0 |
| `benchmark` | 130 ×17, 0 ×3 | 143 ×15, 0 ×5 | 129 ×17, 0 ×3 | 0 | 0 |

480 tries: 0 segfaults, 0 tries with a problem (a wrong exit, a traceback, a hang, a temporary file or a partial set of outputs)."""
FUZZ_LINE = ("100,000 inputs, 10,000 for each of its ten properties, 0 failures and 0 hangs (`RIGA_FUZZ_EXAMPLES=10000 python -m pytest tests/test_fuzz_commands.py`, 43 minutes niced on 2 busy cores); the first, shorter runs found four defects, each fixed: two scans of one name in two folders got the same fragment id, a NUL byte in a pair list's path, an infinite fragment id in a results store, and an est.log matrix whose entries near 1e308 made the rigidity check NaN (it passed as rigid).")


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "rows.jsonl"
        env = {**os.environ, "RIGA_RELIABILITY_JSON": str(out), "PYTHONPATH": str(ROOT / "src")}
        deselect = [a for c in DOC_CHECKS for a in ("--deselect", c)]
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                               *[str(ROOT / t) for t in TESTS], *deselect], cwd=ROOT, env=env)
        if proc.returncode != 0:
            print("reliability_table: some hostile cases fail; fix them first", file=sys.stderr)
            return 1
        rows = [json.loads(line) for line in out.read_text().splitlines()]
    parts = [HEAD.replace("SIGNAL_TABLE", SIGNAL_TABLE).replace("FUZZ_LINE", FUZZ_LINE)]
    for key, title in GROUPS:
        mine = [r for r in rows if r["group"] == key]
        if not mine:
            continue
        parts += [f"\n## {title}\n", "| Input | Exit | Message, or what riga does |", "|---|---:|---|"]
        parts += [f"| {r['input']} | {r['code']} | {r['message'].replace('|', '/')} |" for r in mine]
    path = ROOT / "docs" / "reliability.md"
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
    print(f"wrote {path} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
