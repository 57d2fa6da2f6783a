# The indoor preset with the paper's node-pair ranking (top-K by 1/‖d̂x − d̂y‖) instead of the
# preset's hub-corrected one (docs/presets.md, "Node-pair selection"); the shipped indoor weights
# fit it, so `--preset experiments/indoor-presets/indoor-distance.yaml` loads them by default.
name: indoor
base: indoor
matching:
  node_selection: distance
  consensus_candidates: 0  # the paper's ranking alone
