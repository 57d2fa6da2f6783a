# A fifth training stage tried on the shipped indoor weights (not shipped; docs/results.md, "2026-12-18, evening"): the
# stage-4 file (K = 2 centred attention, softmax coarse loss, lr 3e-4 flat) trained on with a decaying learning rate, on fresh synthetic pairs
# (data seed 31: none of them seen before; the held-out sets of compare-attention-k2c.yaml use
# seed 22, and node_hit_rate.py's low-overlap sets the same).
#   riga train --config experiments/indoor-training/train-indoor-stage5.yaml --init-weights src/riga/weights/riga-indoor.safetensors
# lr 1.5e-4, times 0.7 every 250 steps (training.lr_decay_every): 1.5e-4, 1.05e-4, 7.4e-5, 5.1e-5, ...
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
  seed: 31
  options: {overlap_range: [0.1, 1.0]}
run:
  cache_frames: false
  out_dir: runs/train-indoor-stage5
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
