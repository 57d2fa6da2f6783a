# Indoor scans in metres at 3DMatch scale (2.5 cm voxels): RGB-D fragments, indoor LiDAR.
# The paper's method at CPU sizes (about a second a pair on 2 cores); docs/presets.md says how
# each setting was chosen.
name: indoor
base: paper-3dmatch
sampling:
  num_nodes: 256
  support_radius: 0.3
  support_points: 64
  vicinity_points: 64
  global_partners: 128     # the global signature reads the first 128 FPS nodes
network:
  descriptor_dim: 128
  pointnet_widths: [32, 64, 128]
  num_blocks: 2            # self + cross attention, per-frame centred updates
  attention_centering: true
  pointnet_norm: layer
  pointnet_pool: max+mean
  head_widths: [64, 32]
  local_distance_scale: 0.3
matching:
  num_node_pairs: 256
  node_selection: hub      # hub-corrected ranking (not the paper's plain distance)
  hub_neighbors: 50
  consensus_candidates: 1024   # half the node pairs chosen by geometric agreement
  consensus_radius: 0.15
  consensus_share: 0.5
estimator:
  method: sc2
  inlier_threshold: 0.1
  min_inliers: 12          # success: at least 12 correspondences within 10 cm
  sc2: {distinct_groups: true}
  icp: {enabled: true, scales: [4, 2, 1]}
policies:
  arbiter: true            # consensus pose only when the ranking's correspondences support it more
  second_pose: {enabled: true, below: 50,   # FPFH's own pose when RIGA's has < 50 inliers,
                choice: inliers+normals}  # kept on more inliers, unless under half RIGA's normal fitness
