# Stage 3 of the shipped weights/riga-indoor: stage 2 (configs/train-indoor-cpu-lo.yaml) continued
# at a lower learning rate, 1.5e-4 instead of 5e-4 (held-out node matching had stopped rising at
# 5e-4), on fresh pairs (data seed 5), overlap 10-100 %.
#   riga train --config configs/train-indoor-cpu-lo-ft.yaml --init-weights runs/indoor-cpu-lo/checkpoints/step-001209/model.safetensors
name: indoor
base: indoor
network: {num_blocks: 0, attention_centering: false}   # stages before attention; the shipped file's last stage adds K = 2 (weight card)
sampling:
  max_points: 12000
training:
  learning_rate: 1.5e-4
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
  seed: 5
  # overlap 10-100 %: the range of Predator's 3DMatch training split (3DMatch and 3DLoMatch pairs)
  options: {overlap_range: [0.1, 1.0]}
run:
  cache_frames: false   # every pair is seen once: keeping prepared frames only fills memory (~5 MB per indoor pair)
  out_dir: runs/indoor-cpu-lo-ft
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
