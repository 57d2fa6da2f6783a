#!/usr/bin/env bash
# The README's results table, every method of a row in the same runs, on the real data in
# $RIGA_DATA (default ../shared/data); the tables and JSON of each run stay in OUT_DIR.
#   bash benchmarks/results.sh [OUT_DIR]          # about 12 minutes on a 2-core CPU without the shapes
# The unseen-shapes row needs the optional held-out meshes (bash scripts/fetch-held-out-meshes.sh,
# a lab step); without them that row is left out with a note. KISS-Matcher: pip install 'riga[lidar]'.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-runs/results}
RIGA=.venv/bin/riga
mkdir -p "$OUT"
for s in 0 1 2; do  # rotated 3DMatch / 3DLoMatch pairs: 10 pairs x 3 random motions a seed
  $RIGA benchmark --suite real-scans --motions 3 --seed $s --methods riga-sc2 fpfh-sc2 --samples none \
    --out "$OUT/indoor-seed$s" --quiet
  $RIGA benchmark --suite real-scans --motions 3 --seed $s --methods fpfh-ransac --baseline-voxel 0.05 --samples none \
    --out "$OUT/ransac5cm-seed$s" --quiet
done
if [ -d "${RIGA_HELD_OUT_MESHES:-data/held-out-meshes/cgal}" ]; then
  $RIGA benchmark --suite shapes --methods riga-sc2 fpfh-ransac-icp --shape-sets held-out --seeds 0 1 2 \
    --pairs-per-mesh 2 --out "$OUT/shapes" --quiet
else
  rm -rf "$OUT/shapes"  # an earlier run's shapes must not stand in the table as this run's
fi
$RIGA benchmark --suite lidar --gaps 2 4 8 12 24 32 40 48 --per-gap 3 --motion-seeds 0 1 2 --out "$OUT/lidar" --quiet
.venv/bin/python benchmarks/results_table.py "$OUT" | tee "$OUT/table.md"
