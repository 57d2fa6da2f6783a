# experiments/gpu-paper/gpu_train.py: the paper's 3DMatch sizes (paper-3dmatch: 512 nodes, 512 support points,
# vicinities of 128, width 256, K = 6 attention blocks) trained on one GPU in a 10-minute box,
# on synthetic indoor pairs the machine's CPUs generate first into the pool. Attention updates
# are centred (network.attention_centering): without it K > 0 collapses at small budgets
# (docs/training.md, "Attention"); the weights carry the switch, so load them with
# Registrator.from_weights / a YAML naming it.
name: paper-3dmatch-gpu
base: paper-3dmatch
network:
  attention_centering: true
training:
  learning_rate: 1.0e-4
  lr_decay: 0.95
  epochs: 1000            # the time box ends the run (run.max_minutes)
  batch_size: 1
  train_node_pairs: 256
  overlap_threshold: 0.0375
  circle_normalize: true
  circle_overlap_weighting: sqrt
  fine_reduction: mean
  seed: 0
data:
  kind: synthetic-indoor
  train_pairs: 300        # what 14 CPU workers generate in about 4 minutes; repeated, with fresh rotations
  val_pairs: 8
  seed: 0
  options: {}
run:
  out_dir: runs/gpu-paper-3dmatch
  pool_dir: runs/gpu-pool
  cache_frames: true
  checkpoint_every: 500
  keep_checkpoints: 2
  val_every: 0
  num_workers: 2
  max_minutes: 5.0
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.2
  ir_threshold: 0.1
  fmr_threshold: 0.05
  device: auto
