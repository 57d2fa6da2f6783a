# The indoor preset without node consensus and its arbiter (matching.consensus_candidates: 0):
# the 256 node pairs of the hub-corrected ranking alone, one pose. The preset before
# 2026-12-18; 0.4-0.7 s a pair faster where the arbiter's two poses differ, one pair in 45
# fewer registered on each rotated real subset (docs/presets.md, "Node consensus").
#   riga register A.ply B.ply --preset experiments/indoor-presets/indoor-ranking.yaml
name: indoor-ranking
base: indoor
matching:
  consensus_candidates: 0
