"""Two weights files on the same registrations, pair by pair: which registrations each one gains
and loses, and how likely that split is by chance (an exact two-sided sign test).

    .venv/bin/python experiments/indoor-presets/compare_sweeps.py A.json B.json [--names A B]

A.json and B.json are ``experiments/indoor-presets/estimator_sweep.py ... --json`` outputs of the same pairs and
sampling draws (same ``--pairs``, ``--first``, ``--sampling-draw`` and RR threshold), for example
the shipped file and a candidate on ``experiments/tuning-sets/validate-real-posed.yaml``. One table row per
setting the two files share (estimator, threshold, ICP). A registration counts as a success when
its RMSE is below the sweep's RR threshold. With only a few registrations that change, the
pooled RR of two files can differ by several pairs from node sampling alone
(docs/results.md, "2026-12-18, day"); the p-value says how far a split is from a coin toss.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from riga.errors import InputError

_KEY = ("estimator", "nodes", "node_pairs", "matches_per_row", "fpfh_matches", "threshold", "icp", "icp_hypotheses")


def _read(path: str) -> dict:
    p = Path(path)
    if not p.is_file():
        raise InputError(f"sweep results not found: {p}")
    try:
        doc = json.loads(p.read_text())
        rows = {json.dumps([r[k] for k in _KEY]): np.asarray(r["rmse"], dtype=np.float64) for r in doc["rows"]}
        return {"rr_threshold": float(doc["rr_threshold"]), "first": doc["first"],
                "draws": doc.get("sampling_draws"), "rows": rows}  # None: a sweep too old to record them
    except (ValueError, KeyError, TypeError) as e:
        raise InputError(f"{p} is not an estimator_sweep.py --json output ({type(e).__name__}: {e})") from None


def sign_test(gained: int, lost: int) -> float:
    """Two-sided exact binomial p-value of ``gained`` against ``lost`` changes at p = ½ (1 with none)."""
    from scipy.stats import binomtest

    n = gained + lost
    return 1.0 if n == 0 else float(binomtest(gained, n, 0.5).pvalue)


def compare(a: dict, b: dict, names: tuple[str, str] = ("A", "B")) -> str:
    """The markdown table of :func:`main` for two :func:`_read` results."""
    for what in ("rr_threshold", "first", "draws"):
        if a[what] != b[what]:
            raise InputError(f"the two sweeps differ in {what} ({a[what]!r} against {b[what]!r}): "
                             "compare runs of the same pairs and draws")
    shared = [k for k in a["rows"] if k in b["rows"]]
    if not shared:
        raise InputError("the two sweeps share no setting (estimator, threshold, ICP, ...)")
    thr = a["rr_threshold"]
    na, nb = names
    lines = [f"| setting | registrations | {na} RR | {nb} RR | {nb} gains | {nb} loses | sign test p |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for k in shared:
        ea, eb = a["rows"][k], b["rows"][k]
        if len(ea) != len(eb):
            raise InputError(f"the two sweeps hold {len(ea)} and {len(eb)} registrations of one setting")
        oa, ob = ea < thr, eb < thr
        gained, lost = int((ob & ~oa).sum()), int((oa & ~ob).sum())
        s = dict(zip(_KEY, json.loads(k)))
        icp = "no ICP" if s["icp"] is None else "ICP " + ", ".join(f"{x:g}" for x in s["icp"])
        lines.append(f"| {s['estimator']}, {s['threshold']:g} m, {icp} | {len(ea)} | {int(oa.sum())} | {int(ob.sum())} | "
                     f"{gained} | {lost} | {sign_test(gained, lost):.3f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--names", nargs=2, default=None, metavar=("A", "B"))
    args = ap.parse_args(argv)
    names = tuple(args.names) if args.names else (Path(args.a).stem, Path(args.b).stem)
    print(compare(_read(args.a), _read(args.b), names))
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
