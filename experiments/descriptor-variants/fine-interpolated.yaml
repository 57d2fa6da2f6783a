# Control of experiments/descriptor-variants/fine-ppf.yaml: the paper's fine level (interpolated node descriptors ->
# MLP_f), trained the same way (fine level only, from the shipped indoor weights, same pairs).
#   riga train --config experiments/descriptor-variants/fine-interpolated.yaml --init-weights src/riga/weights/riga-indoor.safetensors
name: indoor
base: indoor
sampling:
  max_points: 12000
network:
  num_blocks: 0
  point_features: interpolated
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
  out_dir: runs/fine-interpolated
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
