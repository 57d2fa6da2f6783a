# CPU preset for objects at ModelNet scale (normalised to the unit sphere).
name: object
base: paper-modelnet
sampling:
  num_nodes: 192
  support_points: 64
  vicinity_points: 32
  global_partners: 96
network:
  descriptor_dim: 128
  pointnet_widths: [32, 64, 128]
  num_blocks: 0          # docs/presets.md: attention blocks collapse held-out matching at CPU budgets
  pointnet_norm: layer
  pointnet_pool: max+mean
  head_widths: [64, 32]
matching:
  num_node_pairs: 256   # the paper's test-time value
# RANSAC (0.02), then point-to-plane ICP coarse to fine (0.08, 0.04, 0.02): on 48 held-out
# synthetic object pairs RR (RMSE < 0.1) 22.9 % with RANSAC on 128 node pairs, 37.5 % on 256,
# 64.6 % on 256 with this ICP (scripts/estimator_sweep.py; chosen without touching real meshes)
estimator:
  icp: true
  icp_scales: [4, 2, 1]
  # no node-pair hypotheses for ICP (icp_hypotheses 5 gave 26/48 against 27/48 without, on held-out
  # synthetic pairs 48-95)
  icp_hypotheses: 0
