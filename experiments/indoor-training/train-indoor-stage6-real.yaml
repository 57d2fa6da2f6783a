# A sixth stage tried on the shipped indoor weights with real views (docs/training.md, "Real views"): stage 5
# (experiments/indoor-training/train-indoor-stage5.yaml: the same learning rate and decay, data seed 31) with half of the pairs cut
# from real views of train-real/ (data kind real-crops); the synthetic half is stage 5's pairs of the same
# indices (read from the same pool). Every synthetic-only fine-tune of the shipped file so far raised the
# synthetic hit rate and lowered RR on the real posed Kinect pairs; this asks whether real views stop that.
#   riga train --config experiments/indoor-training/train-indoor-stage6-real.yaml --init-weights src/riga/weights/riga-indoor.safetensors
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
  kind: mixed
  train_pairs: 4000
  val_pairs: 12
  seed: 31
  options:
    parts:
      - {kind: synthetic-indoor, share: 0.5, options: {overlap_range: [0.1, 1.0]}}
      - {kind: real-crops, share: 0.5, options: {overlap_range: [0.1, 1.0]}}
run:
  cache_frames: false
  out_dir: runs/train-indoor-stage6-real
  pool_dir: runs/pool          # the synthetic half: stage 5's prepared pairs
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
