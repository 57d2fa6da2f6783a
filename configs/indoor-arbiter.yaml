# indoor-consensus with the consensus arbiter (matching.consensus_arbiter; not in the paper):
# each pair is matched twice from one description, once with the preset's ranked node pairs
# and once with half of them chosen by node consensus; SC² + ICP estimates a pose from each,
# and the consensus pose is kept only if it has more cross support: each pose counted on the
# other set's correspondences, the ones it was not estimated from
# (riga.registration.arbiter; docs/presets.md, "Node consensus"). The shipped indoor weights fit it.
#   riga register A.ply B.ply --preset configs/indoor-arbiter.yaml
name: indoor-arbiter
base: indoor
matching:
  consensus_candidates: 1024
  consensus_radius: 0.15
  consensus_share: 0.5
  consensus_arbiter: true
