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
  num_blocks: 2          # self + cross, 4 heads; centred updates (docs/training.md, "Attention")
  attention_centering: true
  pointnet_norm: layer
  pointnet_pool: max+mean
  head_widths: [64, 32]
  local_distance_scale: 0.3
matching:
  num_node_pairs: 256   # the paper's test-time value
  # node pairs ranked by hub-corrected distance (CSLS; riga.model.matching.hub_corrected_node_pairs;
  # not in the paper, whose ranking is node_selection: distance). Chosen on the 30 real posed
  # Kinect pairs of train-real (SC² + ICP, RR 53.3 -> 66.7 %), confirmed on synthetic pairs 88-103
  # (RR 14 -> 15 of 16 at 30-100 %, 5 -> 6 of 16 at 10-30 %); docs/presets.md, "Node-pair selection"
  node_selection: hub
  hub_neighbors: 50
  # node consensus with its arbiter (not in the paper; docs/presets.md, "Node consensus"): half of
  # the 256 node pairs are chosen among the next 896 ranked by their agreement on node-to-node
  # lengths (riga.model.matching.node_consensus, 0.15 m); SC² + ICP estimates a pose from these
  # and one from the ranking's 256 alone, and the consensus pose is kept only if more of the
  # ranking's correspondences support it than the consensus's support the ranking's pose
  # (riga.registration.arbiter). Chosen on 120 tuning pairs (RR 69 -> 72); rotated real pairs,
  # seeds 0-2: 43 -> 44 of 45 on 3DMatch, 15 -> 16 of 45 on 3DLoMatch; 0.4-0.7 s more a pair
  # where the two poses differ. configs/indoor-ranking.yaml is the preset without it.
  consensus_candidates: 1024
  consensus_radius: 0.15
  consensus_share: 0.5
  consensus_arbiter: true
  # a second pose from FPFH's own mutual matches when RIGA's pose has fewer than 50 inlier
  # correspondences (not in the paper; riga.registration.arbiter.fpfh_choice; docs/presets.md,
  # "A second pose from FPFH"): Open3D FPFH of the prepared clouds, the same SC² and ICP, and the
  # pose with more inliers over both correspondence sets is kept. Validation RR (posed frames 90,
  # synthetic 10-30 % 40, real-scan crops 10-30 % 40): 58 / 19 / 13 -> 58 / 19 / 18. Rotated real
  # pairs, seeds 0-2: 45 -> 45 of 45 (3DMatch), 19 -> 34 of 45 (3DLoMatch; FPFH + SC² 30); fresh
  # seeds 3-5, run once afterwards: 45 -> 45, 14 -> 30 (FPFH + SC² 31); seeds 6-8: 45, 36 (FPFH +
  # SC² 45, 32). About
  # 2.6 s more on a 3DMatch-size pair where it runs; the redkitchen runtime pair (60 inliers) skips it.
  # configs/indoor-riga-only.yaml is the preset without it.
  fpfh_pose: true
  fpfh_pose_below: 50
# SC² consensus at 10 cm (riga.registration.sc2), then point-to-plane ICP coarse to fine (0.2,
# 0.1, 0.05 m) on its pose alone. Held-out synthetic pairs 72-87, per overlap range: RR 15/16 at
# 30-100 % and 10/16 at 10-30 %; RANSAC + the same ICP with 5 node-pair poses 14/16 and 9/16
# (scripts/estimator_sweep.py --estimators ransac sc2 --icp-hypotheses 0 5; docs/presets.md).
estimator:
  method: sc2
  inlier_threshold: 0.1
  icp: true
  icp_scales: [4, 2, 1]
  # node-pair poses as extra ICP candidates do not help SC² (pairs 72-87: 14/16 and 10/16 with
  # them, 15/16 and 10/16 without) and cost 0.6 s of ICP; with --estimator ransac they do
  # (estimator.icp_hypotheses: 5; docs/presets.md)
  icp_hypotheses: 0
  # success = at least 12 correspondences within 10 cm of the final pose, chosen on the K = 2
  # weights (scripts/success_indicator.py; docs/results.md, "The success indicator"): on the 30
  # real posed Kinect pairs of train-real it flags 13 of 16 right poses and none of the 14 wrong
  # ones (at 20: 5 of 16); on synthetic pairs 72-87 19 of 19 right and 5 of 13 wrong, as at 20
  min_inliers: 12
  # node pairs as SC² groups (riga.registration.sc2): a node pair's correspondences do not vouch
  # for each other, and the pose with most node pairs agreeing wins. Held-out synthetic pairs
  # 88-103, SC² + this ICP: RR 13/16 either way at 30-100 % overlap, 8/14 against 6/14 at
  # 10-30 % (scripts/estimator_sweep.py --estimators sc2 sc2-groups; docs/presets.md)
  sc2_distinct_groups: true
