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
  num_blocks: 2          # self + cross, 4 heads; centred updates (docs/training.md, "Attention")
  attention_centering: true
  pointnet_norm: layer
  pointnet_pool: max+mean
  head_widths: [64, 32]
matching:
  num_node_pairs: 256   # the paper's test-time value
  # hub-corrected node-pair ranking (as indoor; not in the paper): held-out synthetic object
  # pairs 88-111, SC² + ICP, RR 22 -> 23 of 24, IR 17.8 -> 20.5 % (docs/presets.md, "Node-pair selection")
  node_selection: hub
  hub_neighbors: 50
# RANSAC (0.02), then point-to-plane ICP coarse to fine (0.08, 0.04, 0.02): on 48 held-out
# synthetic object pairs RR (RMSE < 0.1) 22.9 % with RANSAC on 128 node pairs, 37.5 % on 256,
# 64.6 % on 256 with this ICP (scripts/estimator_sweep.py; chosen without touching real meshes)
estimator:
  # SC² at 0.03 with node pairs as groups, then the same ICP: on 48 held-out synthetic pairs
  # (144-191) RR 35/48; at 0.02 SC² 30/48 and RANSAC 25/48, RANSAC at 0.03 / 0.04 32 / 35 of 48
  # (scripts/estimator_sweep.py --first 144 --pairs 48 --thresholds 0.02 0.03 0.04 --estimators
  # ransac sc2-groups; docs/presets.md)
  method: sc2
  sc2_distinct_groups: true
  inlier_threshold: 0.03
  icp: true
  icp_scales: [4, 2, 1]
  # no node-pair hypotheses for ICP (icp_hypotheses 5 gave 26/48 against 27/48 without, on held-out
  # synthetic pairs 48-95)
  icp_hypotheses: 0
  # success = at least 5 correspondences within 0.03 of the final pose: on 48 held-out synthetic
  # object pairs (192-239) it flags 15 of 37 right poses and none of the 11 wrong ones; the
  # paper-modelnet value 10 flagged 7 of 37, 3 flags 26 of 37 but 2 wrong ones, and the fitness
  # at 0.03 separates no better (AUC 0.84 against 0.85 for num_inliers; scripts/success_indicator.py
  # configs/train-object-cpu.yaml src/riga/weights/riga-object.safetensors --first 192 --pairs 48
  # --no-low-overlap; docs/presets.md)
  min_inliers: 5
