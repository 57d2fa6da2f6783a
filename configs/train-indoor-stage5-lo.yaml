# A fifth stage, low-overlap variant (not shipped; docs/results.md, "2026-12-18, evening"): configs/train-indoor-stage5.yaml on fresh pairs at 10-50 %
# overlap (data seed 41), so more of them fall in 3DLoMatch's 10-30 % range than at 10-100 %.
# Same init, learning rate and decay.
#   riga train --config configs/train-indoor-stage5-lo.yaml --init-weights src/riga/weights/riga-indoor.safetensors
name: indoor
base: indoor
network: {num_blocks: 2, attention_centering: true}
sampling:
  max_points: 12000
training:
  learning_rate: 1.5e-4
  lr_decay: 0.7
  lr_decay_every: 250
  epochs: 1
  batch_size: 1
  train_node_pairs: 128
  overlap_threshold: 0.0375
  seed: 0
  circle_normalize: true
  circle_overlap_weighting: sqrt
  fine_reduction: mean
  coarse_loss: softmax
  coarse_temperature: 0.1
data:
  kind: synthetic-indoor
  train_pairs: 4000
  val_pairs: 12
  seed: 41
  options: {overlap_range: [0.1, 0.5]}
run:
  cache_frames: false
  out_dir: runs/train-indoor-stage5-lo
  pool_dir: runs/pool
  checkpoint_every: 100
  keep_checkpoints: 40
  val_every: 0
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.2
  ir_threshold: 0.1
  fmr_threshold: 0.05
  val_estimator: lgr
