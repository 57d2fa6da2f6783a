# CPU preset for indoor scans at 3DMatch scale (2.5 cm voxels, metres).
# Same method as paper-3dmatch, sized for about 1.3 s per pair on a 2-core CPU:
# fewer nodes and support points, narrower network, and a global signature over the
# first 128 farthest-point nodes instead of all of them (still rotation invariant).
name: indoor
base: paper-3dmatch
sampling:
  num_nodes: 256
  support_radius: 0.3
  support_points: 64
  vicinity_points: 64
  global_partners: 128
network:
  descriptor_dim: 128
  pointnet_widths: [32, 64, 128]
  num_blocks: 0          # see README 'CPU presets': attention blocks collapsed held-out matching at CPU budgets
  pointnet_norm: layer
  pointnet_pool: max+mean
  head_widths: [64, 32]
  local_distance_scale: 0.3
matching:
  num_node_pairs: 256   # the paper's test-time value
# RANSAC at 10 cm, then point-to-plane ICP coarse to fine (0.2, 0.1, 0.05 m): on 48 held-out
# synthetic pairs (24 at 30-100 % overlap, 24 at 10-30 %) RR 27/48; 5 cm RANSAC alone 16/48,
# with one 5 cm ICP pass 23/48 (scripts/estimator_sweep.py; chosen without touching real scans)
estimator:
  inlier_threshold: 0.1
  icp: true
  icp_scales: [4, 2, 1]
  # ICP also refines the 5 best node-pair poses (on 2000 source points; the winner then on all)
  # and keeps the refined pose with most inliers. Held-out synthetic pairs 24-71 (not used
  # before), RANSAC + ICP -> with the 5 hypotheses: 10-30 % overlap 7/24 -> 9/24 and
  # 4/24 -> 6/24, 30-100 % 19/24 -> 19/24 (README, 'CPU presets')
  icp_hypotheses: 5
  # success = at least 20 correspondences within 10 cm of the final pose
  # (scripts/success_indicator.py, 48 held-out synthetic pairs, this estimator): flags 30 of 32
  # right poses and 4 of 16 wrong ones (at 10: 31 of 32 and 7 of 16, since the node-pair
  # hypotheses let wrong poses gather more inliers; before them 10 flagged 31/32 and 5/16)
  min_inliers: 20
