# The paper's ModelNet40 sizes (Sec. 4.1): for GPUs.
name: paper-modelnet
sampling:
  voxel_size: 0.0          # ModelNet clouds are used as they are
  num_nodes: 256
  support_radius: 0.2
  support_points: 64
  vicinity_points: 32
  global_partners: null
  normal_k: 30
  normal_radius: 0.1
  normal_orientation: centroid
network:
  descriptor_dim: 256
  pointnet_widths: [64, 128, 256, 512]
  num_blocks: 6
  num_heads: 4
  head_widths: [128, 64, 32]
  local_distance_scale: 0.2
  global_distance_scale: 2.0
matching:
  num_node_pairs: 256
  sinkhorn_iterations: 100
estimator:
  method: ransac
  inlier_threshold: 0.02
  min_inliers: 10
training:
  epochs: 150
  batch_size: 16
  overlap_threshold: 0.02
