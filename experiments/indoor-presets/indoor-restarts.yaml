# The indoor preset with three restarts (estimator.restarts, not in the paper; docs/presets.md,
# "Restarts"): prepare, describe, match and estimate three times, each with its own node
# sampling, and keep the result with most inlier correspondences. About three times slower.
#   riga register A.ply B.ply --preset experiments/indoor-presets/indoor-restarts.yaml      (or: riga register A.ply B.ply --restarts 3)
name: indoor-restarts
base: indoor
estimator:
  restarts: 3
