# The indoor preset with FPFH fused with RIGA's descriptors (matching.fpfh_fusion; not in the
# paper; docs/presets.md, "FPFH fused with RIGA"): the estimator gets the 2500 most distinctive
# mutual matches of [FPFH/|FPFH|, 0.5 d^/|d^|] (d^ RIGA's node descriptor interpolated at each
# point) among 10 000 points of each cloud, instead of RIGA's coarse-to-fine correspondences.
# Not the default: on the held-out validation pairs it registered fewer than `indoor`.
#   riga register A.ply B.ply --preset experiments/indoor-presets/indoor-fused.yaml
name: indoor-fused
base: indoor
matching:
  fpfh_matches: 2500
  fpfh_fusion: 0.5
  fpfh_points: 10000
  coarse_to_fine: false
  consensus_candidates: 0  # no node pairs to arbitrate between
