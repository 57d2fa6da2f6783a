# A sixth stage tried on the shipped indoor weights (docs/training.md, "The neighbourhood descriptor"): stage 5
# (configs/train-indoor-stage5.yaml: the same pairs, data seed 31, the same steps and learning rate) plus Ψn
# (network.neighborhood_nodes: 32), PPFs of each node to its 32 nearest nodes, added to d0 = g + s from a
# zero-initialised last layer, so step 0 is the shipped model exactly. Stage 5 at the same step is its control.
#   riga train --config configs/train-indoor-stage6-neighborhood.yaml --init-weights src/riga/weights/riga-indoor.safetensors
name: indoor
base: indoor
network: {num_blocks: 2, attention_centering: true, neighborhood_nodes: 32}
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
  out_dir: runs/train-indoor-stage6-neighborhood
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
