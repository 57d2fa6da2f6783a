# Stage 1 of the shipped weights/riga-indoor (2652 steps, then experiments/indoor-training/train-indoor-cpu-lo.yaml and
# experiments/indoor-training/train-indoor-cpu-lo-ft.yaml; src/riga/weights/riga-indoor.md): the CPU "indoor" preset on
# synthetic indoor fragments from riga's virtual scanner (30-100 % overlap), sized to train on a
# 2-core CPU, 1 thread. lr 5e-4: with the preset's network
# (no attention blocks) it raised held-out node matching faster than 1e-4; with K = 4
# attention blocks 5e-4 drove it below the untrained model's (docs/presets.md).
# Departures for the CPU: 128 ground-truth node pairs per pair instead of 256, at most 12k
# points per fragment, constant lr within the one (unfinished) epoch.
# riga train --config experiments/indoor-training/train-indoor-cpu.yaml
name: indoor
base: indoor
network: {num_blocks: 0, attention_centering: false}   # stages before attention; the shipped file's last stage adds K = 2 (weight card)
sampling:
  max_points: 12000
training:
  learning_rate: 5.0e-4
  lr_decay: 0.95
  epochs: 100
  batch_size: 1
  train_node_pairs: 128
  overlap_threshold: 0.0375
  seed: 0
  # loss scaling of the reference code: circle loss / γ, fine NLL averaged per target entry
  circle_normalize: true
  circle_overlap_weighting: sqrt
  fine_reduction: mean
data:
  kind: synthetic-indoor
  train_pairs: 4000   # fresh pairs every step: 400 pairs repeated over epochs overfit (val worse after epoch 2)
  val_pairs: 12
  seed: 0
  options: {}
run:
  cache_frames: false   # every pair is seen once: keeping prepared frames only fills memory (~5 MB per indoor pair)
  out_dir: runs/indoor-cpu
  checkpoint_every: 200
  keep_checkpoints: 30
  val_every: 1
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.2
  ir_threshold: 0.1
  fmr_threshold: 0.05
  val_estimator: lgr
