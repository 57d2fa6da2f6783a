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
  num_blocks: 0          # see README 'CPU presets': attention blocks collapsed held-out matching at CPU budgets
  pointnet_norm: layer
  pointnet_pool: max+mean
  head_widths: [64, 32]
matching:
  num_node_pairs: 128
