"""One signal policy for every command, under signals at random moments.

Each command runs on small inputs and gets SIGINT (to its process group, as Ctrl-C does),
SIGTERM (to the process, as ``kill`` does) or SIGHUP (to the group, as a closed terminal
does) at a random moment between the instant riga's handlers are installed (read from
``/proc/PID/status``; before it the interpreter itself is still starting) and 1.1 times the
command's uninterrupted run time. Every try must end with exit 128 + n (or 0 when the
command finished first), never a crash, a hang or a traceback, with no temporary file
left and either the whole set of the run's outputs or none of it.

``RIGA_SIGNAL_TRIES`` sets the tries per command and signal (default 2 in the suite; the
recorded run, docs/reliability.md, used 20). ``RIGA_SIGNAL_JSON`` collects the counts.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
import numpy as np
import pytest

import hostile_files as hf

ROOT = Path(__file__).resolve().parents[1]
TRIES = int(os.environ.get("RIGA_SIGNAL_TRIES", "2"))
SMALL = hf.CLOUD[:3000] * 0.5
OBJ = ["--preset", "object", "--weights", "none"]
TINY = ROOT / "tests" / "fixtures" / "train-tiny.yaml"
pytestmark = pytest.mark.slow


def _inputs(d: Path) -> None:
    np.save(d / "c.npy", SMALL)
    scans = d / "scans"
    scans.mkdir()
    for k in range(3):
        np.save(scans / f"cloud_bin_{k}.npy", SMALL + 0.01 * k)
    np.savetxt(d / "T.txt", np.eye(4))
    gt, est = d / "gt" / "scene", d / "est" / "scene"
    gt.mkdir(parents=True)
    est.mkdir(parents=True)
    eye4 = "\n".join(" ".join("1" if i == j else "0" for j in range(4)) for i in range(4))
    eye6 = "\n".join(" ".join("1" if i == j else "0" for j in range(6)) for i in range(6))
    (gt / "gt.log").write_text(f"0 2 3\n{eye4}\n")
    (gt / "gt.info").write_text(f"0 2 3\n{eye6}\n")
    (est / "est.log").write_text(f"0 2 3\n{eye4}\n")


@dataclass(frozen=True)
class Command:
    name: str
    argv: list[str]
    outputs: tuple[str, ...]  # written all together or not at all
    may_stay: tuple[str, ...] = ()  # kept from a stopped run by design (the batch store)


COMMANDS = [
    Command("register", ["register", "c.npy", "c.npy", *OBJ, "--out-transform", "o/T.txt", "--out-aligned", "o/A.ply",
                         "--save-descriptors", "o/D.npz"], ("o/T.txt", "o/A.ply", "o/D.npz")),
    Command("batch", ["batch", "scans", "--out", "o/run", *OBJ, "--quiet"], ("o/run/scans/est.log",),
            ("o/run/results.sqlite",)),  # as issue 40 ran it; its store keeps the pairs done
    Command("map", ["map", "scans/cloud_bin_0.npy", "scans/cloud_bin_1.npy", "scans/cloud_bin_2.npy", "--out",
                    "o/map", "--html", "o/map.html", *OBJ],
            tuple(f"o/map/{n}" for n in ("poses.txt", "poses.npy", "trajectory.log", "edges.json", "map.ply",
                                         "map.png")) + ("o/map.html",)),
    Command("visualize", ["visualize", "c.npy", "c.npy", "--transform", "T.txt", "--out", "o/fig", "--html",
                          "o/pair.html"], ("o/fig", "o/pair.html")),
    Command("evaluate", ["evaluate", "--gt", "gt", "--est", "est"], ()),
    Command("benchmark", ["benchmark", "--suite", "real-scans", "--limit", "1", "--methods", "icp", "--samples",
                          "none", "--out", "o/bench", "--quiet"], ("o/bench/real-scans.md", "o/bench/real-scans.json")),
    Command("demo", ["demo", "--preset", "object"], ()),
    # riga train writes a checkpoint when stopped (riga.training.trainer): its run folder stays
    Command("train", ["train", "--config", str(TINY), "--out", "o/train", "--max-steps", "2"], (), ("o/train",)),
]
SIGNALS = [("SIGINT", signal.SIGINT, True), ("SIGTERM", signal.SIGTERM, False), ("SIGHUP", signal.SIGHUP, True)]


def _caught(pid: int, signals=(signal.SIGINT, signal.SIGTERM, signal.SIGHUP)) -> bool:
    """True once the process catches every one of ``signals`` (its SigCgt mask)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    for line in text.splitlines():
        if line.startswith("SigCgt:"):
            mask = int(line.split()[1], 16)
            return all(mask >> (s - 1) & 1 for s in signals)
    return False


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT / "src"), "RIGA_THREADS": "1"}


def _default_signals() -> None:  # in the child: as from a terminal, even when pytest runs under nohup
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


def _start(cmd: Command, d: Path, preexec=_default_signals) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "riga.cli", *cmd.argv], cwd=d, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=_env(), start_new_session=True,
                            preexec_fn=preexec)


def _files(d: Path) -> set[str]:
    return {str(p.relative_to(d)) for p in d.rglob("*")}


def _clean(d: Path) -> None:
    import shutil

    shutil.rmtree(d / "o", ignore_errors=True)
    (d / "o").mkdir()


def _check_outputs(cmd: Command, d: Path, before: set[str]) -> list[str]:
    """What is wrong with the scratch folder after a try (empty: nothing)."""
    new = _files(d) - before
    bad = [p for p in new if Path(p).name.startswith(".") or ".tmp" in p or p.endswith("-journal")]
    if cmd.outputs:
        present = [o for o in cmd.outputs if (d / o).exists()]
        if present and len(present) != len(cmd.outputs):
            bad.append(f"partial outputs {present}")
    allowed = set(cmd.outputs) | set(cmd.may_stay)
    stray = [p for p in new if not any(p == a or p.startswith(a + "/") or a.startswith(p + "/") or a == p
                                       for a in allowed)]
    return bad + [f"unexpected {p}" for p in stray]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("signals")
    _inputs(d)
    (d / "o").mkdir()
    return d


CALIBRATED: dict[str, float] = {}


@pytest.mark.parametrize("name,signum,group", SIGNALS, ids=[s[0] for s in SIGNALS])
@pytest.mark.parametrize("cmd", COMMANDS, ids=[c.name for c in COMMANDS])
def test_signal_at_random_moments(cmd, name, signum, group, workdir):
    d = workdir
    if cmd.name == "benchmark" and not (Path(os.environ.get("RIGA_DATA", ROOT.parent / "shared" / "data"))
                                        / "3dmatch").is_dir():
        pytest.skip("riga benchmark reads the real data (set RIGA_DATA)")
    _clean(d)
    before = _files(d)
    if cmd.name not in CALIBRATED:  # one run without a signal: it works, and how long it takes
        t = time.perf_counter()
        p = _start(cmd, d)
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
        CALIBRATED[cmd.name] = time.perf_counter() - t
        assert all((d / o).exists() for o in cmd.outputs), err
        assert not _check_outputs(cmd, d, before), _check_outputs(cmd, d, before)
        _clean(d)
    rng = random.Random(f"{cmd.name}-{name}")
    codes: dict[int, int] = {}
    problems = []
    for k in range(TRIES):
        p = _start(cmd, d)
        t0 = time.perf_counter()
        while not _caught(p.pid) and p.poll() is None and time.perf_counter() - t0 < 60:
            time.sleep(0.002)
        time.sleep(rng.uniform(0.0, 1.1 * CALIBRATED[cmd.name]))
        try:
            (os.killpg(p.pid, signum) if group else p.send_signal(signum))
        except ProcessLookupError:
            pass
        try:
            _, err = p.communicate(timeout=180)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            _, err = p.communicate()
            problems.append(f"try {k}: hung")
            continue
        finally:
            try:
                os.killpg(p.pid, signal.SIGKILL)  # nothing of the try may outlive it
            except (ProcessLookupError, PermissionError):
                pass
        codes[p.returncode] = codes.get(p.returncode, 0) + 1
        lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.startswith("riga: ") or "Traceback" in ln]
        if p.returncode not in (128 + signum, 0):
            problems.append(f"try {k}: exit {p.returncode}: {err[-500:]}")
        elif "Traceback" in err:
            problems.append(f"try {k}: traceback: {err[-500:]}")
        elif p.returncode != 0 and not (lines and lines[-1].startswith(("riga: interrupted", "riga: stopped by"))):
            problems.append(f"try {k}: exit {p.returncode} without its line: {err[-300:]}")
        problems += [f"try {k}: {b}" for b in _check_outputs(cmd, d, before)]
        _clean(d)
    report = os.environ.get("RIGA_SIGNAL_JSON")
    if report:
        with open(report, "a", encoding="utf-8") as fh:
            fh.write(json.dumps({"command": cmd.name, "signal": name, "tries": TRIES, "codes": codes,
                                 "segfaults": codes.get(-signal.SIGSEGV, 0), "problems": problems,
                                 "seconds": CALIBRATED[cmd.name]}) + "\n")
    assert not problems, problems


def test_an_ignored_signal_stays_ignored(workdir):
    """``nohup riga ...``: SIGHUP was ignored when riga started, so riga carries on."""
    def hup_ignored():
        _default_signals()
        signal.signal(signal.SIGHUP, signal.SIG_IGN)

    cmd = next(c for c in COMMANDS if c.name == "evaluate")
    p = _start(cmd, workdir, preexec=hup_ignored)
    t0 = time.perf_counter()
    while not _caught(p.pid, (signal.SIGINT, signal.SIGTERM)) and p.poll() is None and time.perf_counter() - t0 < 60:
        time.sleep(0.002)
    os.killpg(p.pid, signal.SIGHUP)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0 and "riga: " not in err, err

