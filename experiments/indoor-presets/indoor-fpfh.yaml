# The indoor preset with FPFH matches added to RIGA's for the consensus (matching.fpfh_matches,
# not in the paper; docs/presets.md, "FPFH matches"). Not the default: on held-out synthetic
# pairs it did not register more.
#   riga register A.ply B.ply --preset experiments/indoor-presets/indoor-fpfh.yaml --weights src/riga/weights/riga-indoor.safetensors
name: indoor-fpfh
base: indoor
matching:
  fpfh_matches: 2000
  consensus_candidates: 0  # measured without node consensus
