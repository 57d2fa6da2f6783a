# Same-budget comparison of the PPF encodings (docs/training.md, "Normals without a sensor"):
# network.ppf_encoding signed, trained from scratch for 400 steps on the same synthetic pairs
# (10-100 % overlap, data seed 21, the shared pair pool) as compare-ppf-sign-free.yaml.
#   riga train --config experiments/descriptor-variants/compare-ppf-signed.yaml
#   .venv/bin/python experiments/tools/node_hit_rate.py experiments/descriptor-variants/compare-ppf-signed.yaml runs/compare-ppf-signed/riga-final.safetensors --pairs 12
name: indoor
base: indoor
sampling:
  max_points: 12000
network:
  num_blocks: 0
  ppf_encoding: signed
training:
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
  out_dir: runs/compare-ppf-signed
  pool_dir: runs/pool
  checkpoint_every: 100
  keep_checkpoints: 10
  val_every: 0
  max_steps: 400
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.2
  ir_threshold: 0.1
  fmr_threshold: 0.05
  val_estimator: lgr
