"""Every ``riga`` line of README.md's ```bash blocks runs, as written, on small real data.

The README's file names are placeholders (``source.ply``, ``scans/``, ``frag_*.ply``...).
:data:`INPUTS` makes each one a small real fixture (3DMatch redkitchen fragments, every
4th point) in a scratch folder, and the line runs there exactly as printed: no ``--quiet``
added, globs expanded as a shell would. A file name the table does not know FAILS the
test, naming the placeholder to add, so the README cannot show a command no test ran.
The value after an output option (``--out``, ``--html``...) is an output: it must exist
afterwards, and later lines may read it.

Lines that are not riga commands are either setup (:data:`SETUP`) or listed in
:data:`NOT_RUN` with the reason; any other line fails.
"""

from __future__ import annotations

import glob
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FRAGMENTS = Path("3dmatch") / "fragments" / "7-scenes-redkitchen"
EVERY = 4  # every 4th point of a ~20k-point fragment: ~5k points, a few seconds a pair

# placeholder -> what it is: (fragment id, format) for a file; a list of them for a folder or a glob
INPUTS: dict[str, object] = {
    "source.ply": 5,
    "target.ply": 0,
    "a.pcd": 6,
    "b.pcd": 5,
    "scans/": {"cloud_bin_0.ply": 0, "cloud_bin_5.ply": 5, "cloud_bin_6.ply": 6},
    "frag_*.ply": {"frag_0.ply": 0, "frag_1.ply": 5, "frag_2.ply": 6},
}
OUTPUT_OPTIONS = {"--out", "--out-aligned", "--out-transform", "--html", "--save-descriptors"}
SETUP = (("bash", "scripts/setup.sh"), (".venv/bin/python", "-m", "pytest"), ("python", "-m", "pytest"),
         ("pytest",))
# riga and other lines that a test cannot run, with the reason (keep this short)
NOT_RUN = {
    "bash benchmarks/results.sh": "the README's results table: about 10 minutes on 2 cores, run by hand "
                                  "(its parts are the riga benchmark commands of docs/results.md)",
}
FRAGMENT_FILES = {0: "cloud_bin_0.pth", 5: "cloud_bin_5.pth", 6: "cloud_bin_6.npy"}


def _bash_lines(text: str) -> list[str]:
    """The lines of every ```bash block, comments and blank lines dropped."""
    lines, inside = [], False
    for raw in text.splitlines():
        s = raw.strip()
        if s.startswith("```"):
            inside = s == "```bash" if not inside else False
            continue
        if inside and s and not s.startswith("#"):
            lines.append(s)
    return lines


def _commands(line: str) -> list[list[str]]:
    """A line's commands (split on ``&&`` and ``;``), each as shell words."""
    return [shlex.split(part, comments=True) for part in re.split(r"&&|;", line) if part.strip()]


def _is_riga(words: list[str]) -> bool:
    return bool(words) and words[0] in ("riga", ".venv/bin/riga")


def _is_setup(words: list[str]) -> bool:
    return any(tuple(words[: len(s)]) == s for s in SETUP)


README_LINES = _bash_lines(README.read_text(encoding="utf-8"))
RIGA_LINES = [ln for ln in README_LINES if any(_is_riga(w) for w in _commands(ln))]


def test_the_readme_shows_riga_commands():
    assert len(RIGA_LINES) >= 3, README_LINES
    other = [ln for ln in README_LINES if ln not in RIGA_LINES
             and not all(_is_setup(w) for w in _commands(ln)) and " ".join(ln.split("#")[0].split()) not in NOT_RUN]
    assert not other, (f"README lines that are neither riga commands nor setup: {other}; make them riga "
                       "commands or add them to NOT_RUN in tests/test_readme_commands.py with the reason")


def _fragment(data_root: Path, k: int, path: Path) -> None:
    from riga.geometry.cloud import PointCloud
    from riga.geometry.io import load_cloud, save_cloud

    pts = load_cloud(data_root / FRAGMENTS / FRAGMENT_FILES[k]).points[::EVERY]
    save_cloud(path, PointCloud(np.ascontiguousarray(pts)))


@pytest.fixture(scope="module")
def workdir(data_root, tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("readme")
    for name, what in INPUTS.items():
        if isinstance(what, dict):
            folder = d / name if name.endswith("/") else d
            folder.mkdir(exist_ok=True)
            for file, k in what.items():
                _fragment(data_root, k, folder / file)
        else:
            _fragment(data_root, what, d / name)
    return d


def _looks_like_path(word: str) -> bool:
    if word.startswith("-"):
        return False
    try:
        float(word)
        return False
    except ValueError:
        pass
    return "/" in word or "*" in word or bool(re.search(r"\.[A-Za-z]\w*$", word))


def _riga_executable() -> list[str]:
    exe = Path(sys.executable).with_name("riga")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "riga.cli"]


OUTPUTS_SEEN: set[str] = set()


def _plan(words: list[str], cwd: Path) -> tuple[list[str], list[str]]:
    """(argv to run, outputs that must exist afterwards) for one riga command of the README."""
    argv, outputs = _riga_executable(), []
    args = words[1:]
    for k, w in enumerate(args):
        if k and args[k - 1] in OUTPUT_OPTIONS:
            outputs.append(w)
            argv.append(w)
            continue
        if not _looks_like_path(w):
            argv.append(w)
            continue
        if w in INPUTS or w in OUTPUTS_SEEN:
            matches = sorted(glob.glob(w, root_dir=cwd)) if "*" in w else [w]
            assert matches, f"{w}: the fixture made no file matching it"
            argv.extend(matches)
        elif (ROOT / w).exists():  # a file of the checkout (configs/..., benchmarks/...)
            argv.append(str(ROOT / w))
        else:
            pytest.fail(f"README command {' '.join(words)!r}: no fixture for {w!r}; add the placeholder "
                        f"{w!r} to INPUTS in tests/test_readme_commands.py (or make the README name a file "
                        "of the checkout)")
    return argv, outputs


def test_a_file_name_without_a_fixture_fails_naming_it(tmp_path):
    """A README line with a file the table cannot make fails, and says what to add."""
    with pytest.raises(pytest.fail.Exception, match=r"no fixture for 'room\.e57'; add the placeholder 'room\.e57'"):
        _plan(["riga", "register", "room.e57", "target.ply"], tmp_path)
    argv, outputs = _plan(["riga", "register", "source.ply", "target.ply", "--out-transform", "T.txt"], tmp_path)
    assert argv[-5:] == ["register", "source.ply", "target.ply", "--out-transform", "T.txt"] and outputs == ["T.txt"]


def _id(line: str) -> str:
    return " ".join(shlex.split(line, comments=True)[:3])[:40]


@pytest.mark.slow  # 4-7 minutes on 2 busy cores: the t-SNE of `riga visualize` and the demo dominate
@pytest.mark.parametrize("line", RIGA_LINES, ids=[f"{k}:{_id(ln)}" for k, ln in enumerate(RIGA_LINES)])
def test_readme_command_runs_as_written(line, workdir):
    for words in _commands(line):
        if _is_setup(words):
            continue
        if not _is_riga(words):
            pytest.fail(f"README line {line!r}: {' '.join(words)!r} is neither riga nor setup")
        if " ".join(words) in NOT_RUN:
            pytest.skip(NOT_RUN[" ".join(words)])
        argv, outputs = _plan(words, workdir)
        env = {**os.environ, "RIGA_THREADS": "2"}
        proc = subprocess.run(argv, cwd=workdir, capture_output=True, text=True, timeout=600, env=env)
        assert proc.returncode == 0, f"{' '.join(words)}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
        assert "Traceback" not in proc.stderr, proc.stderr
        for out in outputs:
            p = workdir / out
            assert p.exists(), f"{' '.join(words)}: {out} was not written"
            if out.endswith("/"):
                assert p.is_dir() and any(p.iterdir()), f"{out} is empty"
            else:
                assert p.stat().st_size > 0, f"{out} is empty"
            OUTPUTS_SEEN.add(out)
        assert not [p for p in workdir.rglob(".*") if p.is_file()], "temporary files left behind"
