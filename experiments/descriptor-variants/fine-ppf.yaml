# The fine level with per-point PPF features (network.point_features "interpolated+ppf",
# docs/training.md "The fine level"): the shipped indoor weights grown by Ψf (zero-initialised,
# so step 0 is the shipped model) and only the fine level trained (Ψf, MLP_f, slack); the node
# descriptors stay the shipped ones, so any change in correspondences is the fine level's.
#   python -m riga.training.pool --config experiments/descriptor-variants/fine-ppf.yaml     # optional: fill the pool ahead
#   riga train --config experiments/descriptor-variants/fine-ppf.yaml --init-weights src/riga/weights/riga-indoor.safetensors
# The control, experiments/descriptor-variants/fine-interpolated.yaml, trains the paper's fine level the same way.
name: indoor
base: indoor
sampling:
  max_points: 12000
  point_neighbors: 16
network:
  num_blocks: 0
  point_features: interpolated+ppf
training:
  trainable: fine
  learning_rate: 5.0e-4
  lr_decay: 0.95
  epochs: 100
  batch_size: 1
  train_node_pairs: 128
  overlap_threshold: 0.0375
  seed: 0
  circle_normalize: true
  circle_overlap_weighting: sqrt
  fine_reduction: mean
data:
  kind: synthetic-indoor
  train_pairs: 4000
  val_pairs: 12
  seed: 21
  options: {overlap_range: [0.1, 1.0]}
run:
  cache_frames: false
  out_dir: runs/fine-ppf
  pool_dir: runs/pool          # the same prepared pairs as configs/compare-attention-*.yaml
  checkpoint_every: 100
  keep_checkpoints: 20
  val_every: 0
  max_steps: 580
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.2
  ir_threshold: 0.1
  fmr_threshold: 0.05
  val_estimator: lgr
