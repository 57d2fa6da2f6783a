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
# SC² consensus at 10 cm (riga.registration.sc2), then point-to-plane ICP coarse to fine on its
# pose alone: on held-out synthetic pairs 72-87 (never used before) RR 15/16 at 30-100 % overlap and
# 10/16 at 10-30 %, against 14/16 and 9/16 for the previous RANSAC + ICP with 5 node-pair poses
# (scripts/estimator_sweep.py --estimators ransac sc2 --icp-hypotheses 0 5; README 'CPU presets').
# Before: RANSAC at 10 cm, then point-to-plane ICP coarse to fine (0.2, 0.1, 0.05 m): on 48 held-out
# synthetic pairs (24 at 30-100 % overlap, 24 at 10-30 %) RR 27/48; 5 cm RANSAC alone 16/48,
# with one 5 cm ICP pass 23/48 (scripts/estimator_sweep.py; chosen without touching real scans)
estimator:
  method: sc2
  inlier_threshold: 0.1
  icp: true
  icp_scales: [4, 2, 1]
  # ICP also refines the 5 best node-pair poses (on 2000 source points; the winner then on all)
  # and keeps the refined pose with most inliers. Held-out synthetic pairs 24-71 (not used
  # before), RANSAC + ICP -> with the 5 hypotheses: 10-30 % overlap 7/24 -> 9/24 and
  # 4/24 -> 6/24, 30-100 % 19/24 -> 19/24 (README, 'CPU presets'). With sc2 they do not help
  # (pairs 72-87: 14/16 and 10/16 with them, 15/16 and 10/16 without) and cost 0.6 s of ICP, so
  # they are off; `--estimator ransac` users get them back with estimator.icp_hypotheses: 5.
  icp_hypotheses: 0
  # success = at least 20 correspondences within 10 cm of the final pose. With sc2 + ICP on the
  # held-out synthetic pairs 72-87 (32 pairs) it flags 21 of 25 right poses and none of the 7 wrong
  # ones; AUC of num_inliers 0.97 / 0.96 (30-100 % / 10-30 % overlap), better than the size of
  # sc2's winning consensus before ICP (0.67 / 0.75), so success stays num_inliers-based.
  # (RANSAC + ICP with 5 node-pair poses, scripts/success_indicator.py, 48 other pairs: 30 of 32
  # right and 4 of 16 wrong; on pairs 72-87 AUC 0.86 / 0.92.)
  min_inliers: 20
