# The paper's 3DMatch / 3DLoMatch sizes (Sec. 4.1): for GPUs; seconds a cloud on a CPU.
name: paper-3dmatch
sampling:
  voxel_size: 0.025
  num_nodes: 512
  support_radius: 0.3
  support_points: 512
  vicinity_points: 128
  global_partners: null    # every other node
  normal_k: 33
  normal_orientation: sensor
network:
  descriptor_dim: 256
  pointnet_widths: [64, 128, 256, 512]
  num_blocks: 6
  num_heads: 4
  head_widths: [128, 64, 32]
  local_distance_scale: 0.3
  global_distance_scale: 3.0
matching:
  num_node_pairs: 256
  sinkhorn_iterations: 100
estimator:
  method: ransac
  inlier_threshold: 0.05
training:
  epochs: 20
  batch_size: 2
  overlap_threshold: 0.0375
