# What real views add (docs/training.md, "Real views"): the shipped indoor weights trained on for
# 500 steps with half of the pairs cut from real views of train-real/ (data kind real-crops) and
# half the synthetic pairs of experiments/indoor-training/compare-attention-k0.yaml (its control at the same budget:
# the same steps, learning rate and synthetic pairs, which this run reads from the same pool).
#   riga train --config experiments/descriptor-variants/compare-real-crops.yaml --init-weights src/riga/weights/riga-indoor.safetensors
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
  kind: mixed
  train_pairs: 4000
  val_pairs: 12
  seed: 21
  options:
    parts:
      - {kind: synthetic-indoor, share: 0.5, options: {overlap_range: [0.1, 1.0]}}
      - {kind: real-crops, share: 0.5, options: {overlap_range: [0.1, 1.0]}}
run:
  cache_frames: false
  out_dir: runs/compare-real-crops
  pool_dir: runs/pool          # the synthetic half comes from compare-attention-k0's pool
  checkpoint_every: 100
  keep_checkpoints: 40
  val_every: 0
  max_steps: 500
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.2
  ir_threshold: 0.1
  fmr_threshold: 0.05
  val_estimator: lgr
