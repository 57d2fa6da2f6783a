# riga-indoor-768 read at 1536 nodes per cloud, with all 256 node pairs chosen by node consensus
# (not in the paper; riga.model.matching.node_consensus): among the 1024 best pairs of the preset's
# ranking, the 256 that agree most on node-to-node lengths (0.15 m), and no arbiter (their pose is
# used). The consensus uses node positions only, never a pose or the ground truth, so the IR below
# is that of the correspondences the matcher hands the estimator. On the rotated real pairs
# (seeds 0-2), RIGA's own correspondences: IR 59.0 / 10.2 % (3DMatch / 3DLoMatch) against
# indoor-1024's 23.4 / 4.7 %, 45 / 17 registered; fresh seeds 20-22 58.3 / 10.9 %, 44 / 15. With
# the FPFH second pose (as here) 45 / 33 registered against indoor-1024's 45 / 34 and `indoor`'s
# 45 / 35. Most of the gain is the consensus, not the node count (seed 0: 1536 nodes with indoor's
# half-consensus and arbiter 25.3 / 4.5 %; 1024 nodes with all pairs by consensus 49.4 / 7.7 %).
# Where the node pairs of one wrong but self-consistent structure outnumber the right ones, it
# keeps them all (2 of the 4 synthetic demo pairs lose IR). About 2.8 s on the redkitchen runtime
# pair against FPFH + RANSAC's 4.6 s (0.62x). An option, not the default. docs/presets.md, "All node
# pairs by consensus".
#   riga register a.ply b.ply --preset experiments/indoor-presets/indoor-1536-consensus.yaml
name: indoor-1536-consensus
base: indoor
weights: riga-indoor-768.safetensors   # beside this file (experiments/indoor-presets/riga-indoor-768.md)
sampling:
  num_nodes: 1536
matching:
  consensus_candidates: 1024
  consensus_radius: 0.15
  consensus_share: 1.0
  consensus_arbiter: false
