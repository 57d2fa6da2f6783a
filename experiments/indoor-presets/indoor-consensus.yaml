# The indoor preset's node consensus without its arbiter (matching.consensus_candidates; not in
# the paper): half of the 256 node pairs by the preset's hub-corrected ranking, the other half chosen among the next
# 896 by their agreement on node-to-node lengths (riga.model.matching.node_consensus), and their
# pose is used whatever the arbiter would say. About twice the inlier ratio; at low overlap it
# registers fewer pairs (docs/presets.md, "Node consensus"). The shipped indoor weights fit it.
#   riga register A.ply B.ply --preset experiments/indoor-presets/indoor-consensus.yaml
name: indoor-consensus
base: indoor
matching:
  consensus_candidates: 1024
  consensus_radius: 0.15
  consensus_share: 0.5
  consensus_arbiter: false
