# Train the CPU "object" preset on synthetic objects in the unit sphere (ModelNet-like).
# For ModelNet40 itself set  data: {kind: modelnet, root: /path/to/modelnet40_ply_hdf5_2048}.
# Paper (ModelNet40): Adam 1e-4, decay 0.95 per epoch, batch 16 pairs, 150 epochs,
# 256 ground-truth node pairs, λ = 1.
name: object-trained
base: object
training:
  learning_rate: 1.0e-4
  lr_decay: 0.95
  epochs: 150
  batch_size: 16
  train_node_pairs: 256
  overlap_threshold: 0.02
  positive_overlap: 0.1
  circle_margin_pos: 0.1
  circle_margin_neg: 1.4
  circle_gamma: 24.0
  fine_weight: 1.0
  seed: 0
data:
  kind: synthetic-object
  train_pairs: 2000
  val_pairs: 64
  seed: 0
  options: {}
run:
  out_dir: runs/object
  checkpoint_every: 500
  keep_checkpoints: 3
  val_every: 5
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.02       # unit sphere: scale the 0.2 m scan threshold to the data
  ir_threshold: 0.02
  fmr_threshold: 0.05
  val_estimator: null
