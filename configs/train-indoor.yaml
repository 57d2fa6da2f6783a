# Train the CPU "indoor" preset on synthetic indoor fragments (virtual scanner).
# riga train --config configs/train-indoor.yaml             (one process)
# torchrun --nproc_per_node 4 -m riga train --config configs/train-indoor.yaml   (DDP)
# Paper (3DMatch): Adam 1e-4, decay 0.95 per epoch, batch 2 pairs, 20 epochs,
# 256 ground-truth node pairs per pair, τ_p = 3.75 cm, λ = 1.
name: indoor-trained
base: indoor
training:
  learning_rate: 1.0e-4
  lr_decay: 0.95
  epochs: 20
  batch_size: 2
  train_node_pairs: 256
  overlap_threshold: 0.0375
  positive_overlap: 0.1
  circle_margin_pos: 0.1
  circle_margin_neg: 1.4
  circle_gamma: 24.0
  fine_weight: 1.0
  seed: 0
data:
  kind: synthetic-indoor
  train_pairs: 2000
  val_pairs: 50
  seed: 0
  options: {}
run:
  out_dir: runs/indoor
  checkpoint_every: 500
  keep_checkpoints: 3
  val_every: 1
  num_workers: 1
  augment_rotation: true   # Euler angles in [0, 360°) on the source, as 3DMatch training
  rotation_max_deg: 360.0
  rr_threshold: 0.2        # metres (RMSE over source points, Rotated 3DMatch)
  ir_threshold: 0.1        # metres
  fmr_threshold: 0.05
  val_estimator: null      # the config's estimator (RANSAC)
