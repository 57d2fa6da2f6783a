# Objects normalised to the unit sphere (ModelNet scale), as points or sampled meshes.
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
  num_blocks: 2
  attention_centering: true
  pointnet_norm: layer
  pointnet_pool: max+mean
  head_widths: [64, 32]
matching:
  num_node_pairs: 256
  node_selection: hub
  hub_neighbors: 50
estimator:
  method: sc2
  inlier_threshold: 0.03
  min_inliers: 5
  sc2: {distinct_groups: true}
  icp: {enabled: true, scales: [4, 2, 1]}
policies:
  verify: {enabled: true, sc2_hypotheses: 3}   # flips of near-symmetric shapes, told apart by the clouds
