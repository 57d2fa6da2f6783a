# Same-budget comparison of attention for the object preset (docs/training.md, "The coarse loss"):
# the shipped object weights trained on for the same steps on the same fresh synthetic object
# pairs (data seed 21), softmax coarse loss, K = 0 (the control).
#   python -m riga.training.pool --config experiments/object-training/compare-object-k0-softmax.yaml   # optional: fill the shared pool ahead
#   riga train --config experiments/object-training/compare-object-k0-softmax.yaml --init-weights src/riga/weights/riga-object.safetensors --max-steps 400
name: object
base: object
network: {num_blocks: 0}
training:
  learning_rate: 3.0e-4
  lr_decay: 0.95
  epochs: 100
  batch_size: 4
  train_node_pairs: 128
  overlap_threshold: 0.02
  seed: 0
  circle_normalize: true
  circle_overlap_weighting: sqrt
  fine_reduction: mean
  coarse_loss: softmax
  coarse_temperature: 0.1
data:
  kind: synthetic-object
  train_pairs: 12000
  val_pairs: 24
  seed: 21
  options: {}
run:
  cache_frames: false
  out_dir: runs/compare-object-k0-softmax
  pool_dir: runs/pool
  checkpoint_every: 100
  keep_checkpoints: 40
  val_every: 1
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.1
  ir_threshold: 0.05
  fmr_threshold: 0.05
  val_estimator: lgr
