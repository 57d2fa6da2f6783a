#!/usr/bin/env bash
# The measurements behind docs/results.md (the README's summary) and the weight cards, on the real data
# in $RIGA_DATA (default ../shared/data). About 25-30 minutes on a 2-core CPU.
#   bash benchmarks/acceptance.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-runs/acceptance}
DATA=${RIGA_DATA:-../shared/data}
mkdir -p "$OUT"
RIGA=.venv/bin/riga
# Indoor: every voxelized pair of pairs.json, original + 3 independent random motions per pair,
# RIGA (4 estimators: the indoor preset's ICP follows each) vs Open3D FPFH + RANSAC, FPFH + SC² and ICP,
# with the #samples sweep.
$RIGA benchmark --suite real-scans --motions 3 --out "$OUT/real-scans" --quiet
# The same with two more motion seeds (seed also drives FPS and RANSAC), RIGA + SC² / RANSAC + ICP
# against FPFH + SC² / RANSAC only: 15 rotated pairs move RR by 6.7 points each, so pool 45.
for s in 1 2; do
  $RIGA benchmark --suite real-scans --motions 3 --seed $s --methods riga-sc2 riga-ransac fpfh-sc2 fpfh-ransac --samples none \
    --out "$OUT/real-scans-seed$s" --quiet
done
.venv/bin/python benchmarks/pooled_rr.py "$OUT"/real-scans "$OUT"/real-scans-seed1 "$OUT"/real-scans-seed2 \
  | tee "$OUT/pooled-rr.md"
# FPFH + RANSAC at 5 cm voxels, its better setting on these pairs (the runs above use the preset's
# 2.5 cm): the descriptor issue's recall line is "at least FPFH + RANSAC's best voxel setting".
# Pooled on its own (the method's name is the same at both voxels); about 1 minute a seed.
for s in 0 1 2; do
  $RIGA benchmark --suite real-scans --motions 3 --seed $s --methods fpfh-ransac --baseline-voxel 0.05 --samples none \
    --out "$OUT/real-scans-fpfh5cm-seed$s" --quiet
done
.venv/bin/python benchmarks/pooled_rr.py "$OUT"/real-scans-fpfh5cm-seed0 "$OUT"/real-scans-fpfh5cm-seed1 \
  "$OUT"/real-scans-fpfh5cm-seed2 | tee "$OUT/pooled-rr-fpfh5cm.md"
# The descriptor issue's inlier-ratio goal (20 / 5 %): experiments/indoor-presets/indoor-1536-consensus.yaml by RIGA's own
# correspondences (its FPFH second pose off, so every pose and IR is RIGA's), seeds 0-2; about 1.5 minutes a seed.
printf 'base: %s\npolicies: {second_pose: {enabled: false}}\n' "$(pwd)/experiments/indoor-presets/indoor-1536-consensus.yaml" \
  > "$OUT/indoor-1536-consensus-riga-only.yaml"
for s in 0 1 2; do
  $RIGA benchmark --suite real-scans --motions 3 --seed $s --methods riga-sc2 --samples none \
    --preset "$OUT/indoor-1536-consensus-riga-only.yaml" --out "$OUT/real-scans-1536-consensus-seed$s" --quiet
done
.venv/bin/python benchmarks/pooled_rr.py "$OUT"/real-scans-1536-consensus-seed0 "$OUT"/real-scans-1536-consensus-seed1 \
  "$OUT"/real-scans-1536-consensus-seed2 | tee "$OUT/pooled-1536-consensus.md"
# Objects: real meshes, ModelNet protocol (unseen/noise x 45/180 deg), 3 pairs per mesh.
$RIGA benchmark --suite objects --pairs-per-mesh 3 --out "$OUT/objects" --quiet
# Outdoor: the Velodyne pair with the outdoor preset (indoor model at 12x resolution), with and without ICP.
V="$DATA/outdoor/velodyne-pair"
$RIGA register "$V/source.ply" "$V/target.ply" --preset outdoor --json > "$OUT/outdoor.json"
$RIGA register "$V/source.ply" "$V/target.ply" --preset outdoor --icp --json > "$OUT/outdoor-icp.json"
.venv/bin/python - "$OUT" "$V/T_target_source.txt" <<'PY'
import json, sys, numpy as np
from riga.evaluation.metrics import relative_rotation_error, relative_translation_error
out, ref = sys.argv[1], np.loadtxt(sys.argv[2])
for name in ("outdoor", "outdoor-icp"):
    r = json.load(open(f"{out}/{name}.json"))
    T = np.array(r["transformation"])
    rre = relative_rotation_error(ref[:3, :3], T[:3, :3]); rte = relative_translation_error(ref[:3, 3], T[:3, 3])
    print(f"{name}: RRE {rre:.3f} deg, RTE {rte:.3f} m, "
          f"{r['num_correspondences']} correspondences, {r['timings']['description_s']:.2f} s + {r['timings']['registration_s']:.2f} s")
PY
# Runtime (Table A1): the redkitchen 0/5 pair, subprocess per method, ratio to FPFH + RANSAC.
.venv/bin/python benchmarks/runtime.py | tee "$OUT/runtime.md"
