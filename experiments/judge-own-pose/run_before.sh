#!/usr/bin/env bash
# indoor as shipped before this study (riga-sc2 row: SC² + ICP, arbiter, FPFH second pose, the old choice
# rule `inliers`: indoor-inliers.yaml)
# on the rotated real pairs, with RIGA's own pose and the oracle beside it (the benchmark's new table).
#   RIGA_DATA=/work/shared/data bash experiments/judge-own-pose/run_before.sh "0 1 2" runs/judge
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-"0 1 2"}
OUT=${2:-runs/judge}
for s in $SEEDS; do
  nice -n 5 .venv/bin/riga benchmark --suite real-scans --motions 3 --seed "$s" --methods riga-sc2 --samples none \
    --preset experiments/judge-own-pose/indoor-inliers.yaml --out "$OUT/before-seed$s" --quiet ${EXTRA:-}
done
