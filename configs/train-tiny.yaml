# A seconds-per-step configuration for smoke tests and CI: tiny clouds, a tiny network.
# riga train --config configs/train-tiny.yaml --out runs/tiny --max-steps 4
name: train-tiny
base: object
sampling:
  voxel_size: 0.0
  num_nodes: 32
  support_radius: 0.3
  support_points: 16
  vicinity_points: 16
  global_partners: 16
  normal_k: 16
  normal_radius: null
  min_points: 16
network:
  descriptor_dim: 32
  pointnet_widths: [16, 32]
  num_blocks: 1
  num_heads: 2
  head_widths: [16]
  local_distance_scale: 0.3
matching:
  num_node_pairs: 32
  sinkhorn_iterations: 10
estimator:
  method: ransac
  inlier_threshold: 0.05
  ransac_iterations: 1000
  min_inliers: 3
training:
  learning_rate: 1.0e-3
  lr_decay: 0.95
  epochs: 2
  batch_size: 2
  train_node_pairs: 32
  overlap_threshold: 0.05
  seed: 0
data:
  kind: synthetic-object
  train_pairs: 8
  val_pairs: 2
  seed: 0
run:
  out_dir: runs/train-tiny
  checkpoint_every: 2
  keep_checkpoints: 2
  val_every: 1
  rr_threshold: 0.2       # unit-sphere objects: 0.2 of the radius
  ir_threshold: 0.05
  val_estimator: svd
