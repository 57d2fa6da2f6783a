# Stage 2 of the shipped weights/riga-indoor: continue the stage-1 model (configs/train-indoor-cpu.yaml,
# overlap 30-100 %) on fresh synthetic pairs with 10-100 % overlap, the range of Predator's
# 3DMatch training split, so that 3DLoMatch-like pairs (10-30 %) are seen in training too.
# Same network and recipe otherwise; data seed 3 (stage 1 used 0). Checkpoints were chosen on the
# stage-1 validation pairs (seed 1) in both overlap ranges (scripts/node_hit_rate.py --val-overlap).
#   riga train --config configs/train-indoor-cpu-lo.yaml --init-weights runs/indoor-cpu/checkpoints/step-002652/model.safetensors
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
  seed: 3
  # overlap 10-100 %: the range of Predator's 3DMatch training split (3DMatch and 3DLoMatch pairs)
  options: {overlap_range: [0.1, 1.0]}
run:
  cache_frames: false   # every pair is seen once: keeping prepared frames only fills memory (~5 MB per indoor pair)
  out_dir: runs/indoor-cpu-lo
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
