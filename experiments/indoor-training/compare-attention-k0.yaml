# Same-budget comparison of attention (docs/training.md, "Attention"): the shipped indoor
# weights trained on for the same steps on the same fresh synthetic pairs (10-100 % overlap,
# data seed 21), K = 0 (the control).
#   python -m riga.training.pool --config experiments/indoor-training/compare-attention-k0.yaml   # optional: fill the shared pool ahead
#   riga train --config experiments/indoor-training/compare-attention-k0.yaml --init-weights src/riga/weights/riga-indoor.safetensors
name: indoor
base: indoor
network: {num_blocks: 0}
sampling:
  max_points: 12000
training:
  learning_rate: 3.0e-4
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
  out_dir: runs/compare-attention-k0
  pool_dir: runs/pool          # both runs read the same prepared pairs
  checkpoint_every: 100
  keep_checkpoints: 40
  val_every: 1
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.2
  ir_threshold: 0.1
  fmr_threshold: 0.05
  val_estimator: lgr
