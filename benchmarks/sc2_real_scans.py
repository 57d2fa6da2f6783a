"""RIGA + SC² beside RIGA + RANSAC + ICP, FPFH + SC² and FPFH + RANSAC on the real pairs, same run.

    .venv/bin/python benchmarks/sc2_real_scans.py [--seed 0] [--motions 3] [--out runs/sc2]

The jobs of ``riga benchmark --suite real-scans`` (the voxelised pairs of pairs.json, original
and ``--motions`` seeded random motions each), scored by the same code path
(:func:`riga.evaluation.benchmark.run_pairs`). RIGA runs with the ``indoor`` preset as shipped
(mutual maxima, RANSAC + ICP with the node-pair hypotheses) and with SC² on two correspondence
sets: the same mutual maxima, and every row maximum of the node pairs' confidence matrices
(``matching.matches_per_row: 1``), each with ICP refining the 5 node-pair poses as well
(``icp_hypotheses`` 5) or the estimate alone (0). Which of them a preset uses is chosen on
held-out synthetic pairs (``experiments/indoor-presets/estimator_sweep.py``), not here.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--motions", type=int, default=3)
    ap.add_argument("--data", default=None, help="data root (default: $RIGA_DATA or ../shared/data)")
    ap.add_argument("--out", default="runs/sc2-real-scans")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--limit", type=int, default=None, help="at most this many ground-truth pairs (smoke runs)")
    ap.add_argument("--no-original", action="store_true", help="moved copies only (the rotated benchmarks)")
    ap.add_argument("--variants", nargs="+", default=["mutual-h5", "mutual-h0", "rows-h5", "rows-h0"],
                    help="RIGA + SC² variants: {mutual,rows}-h{hypotheses}")
    ap.add_argument("--shard", default="0/1", metavar="I/N", help="run every N-th job from the I-th")
    ap.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                    help="only merge the JSON of shards run before into one table")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")

    from riga.evaluation import methods as M
    from riga.evaluation import scoring as S
    from riga.evaluation import suites as U
    from riga.evaluation import tables as TB
    from riga.machine import machine_line
    from riga.config import RigaConfig
    from riga.model.weights import shipped_weights
    from riga.paths import data_root
    from riga.pipeline import Registrator

    root = Path(args.data) if args.data else data_root()
    base = RigaConfig.preset("indoor")
    w = shipped_weights("indoor")

    def reg(matches_per_row: int, hypotheses: int, estimator: str):
        cfg = base.replace(matching={"matches_per_row": matches_per_row},
                           estimator={"icp_hypotheses": hypotheses, "method": estimator})
        return Registrator(cfg, weights=w, seed=args.seed)

    caches = {"mutual": {}, "rows": {}}  # one description per pair and correspondence set
    r_ransac = reg(0, 5, "ransac")
    methods = [M.RigaMethod(r_ransac, "ransac", label="RIGA + RANSAC + ICP (indoor as on main)", cache=caches["mutual"])]
    for v in args.variants:
        kind, h = v.split("-h")
        label = (f"RIGA + SC² + ICP, {'mutual' if kind == 'mutual' else 'row'} maxima"
                 + (f", {h} node-pair poses" if int(h) else ""))
        methods.append(M.RigaMethod(reg(int(kind == "rows"), int(h), "sc2"), "sc2", name=f"riga-sc2-{v}",
                                    label=label, cache=caches[kind]))
    methods += [M.FpfhSc2Method(0.025, args.seed), M.FpfhRansacMethod(0.025, args.seed)]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.merge:
        docs = [json.loads(Path(f).read_text()) for f in args.merge]
        names = set(S.PairResult.__dataclass_fields__)
        results = [S.PairResult(**{k: v for k, v in d.items() if k in names}) for doc in docs for d in doc["pairs"]]
    else:
        i, n = (int(x) for x in args.shard.split("/"))
        jobs = U.real_scan_jobs(root, motions=args.motions, seed=args.seed, limit=args.limit,
                                original=not args.no_original)[i::n]
        results = S.run_pairs(jobs, methods, ir_threshold=0.1, seed=args.seed, progress=not args.quiet,
                              desc=f"sc2 real-scans {args.shard}")
    table, raw = TB.registration_table(results, methods, 0.05, 0.1)
    head = (f"Machine: {machine_line()}. Weights `{w}` (sha256 {r_ransac.weights_sha256[:12]}…); seed {args.seed}; "
            f"{args.motions} motions per pair.\n\n")
    tag = "" if args.merge or args.shard == "0/1" else "-shard" + args.shard.replace("/", "of")
    (out / f"real-scans{tag}.md").write_text(head + table + "\n")
    (out / f"real-scans{tag}.json").write_text(json.dumps({**TB.methods_block(methods), "seed": args.seed,
                                                      "weights_sha256": r_ransac.weights_sha256, "summary": raw,
                                                      "pairs": [r.to_dict() for r in results]}, indent=1,
                                                     default=str))
    print(head + table)
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
