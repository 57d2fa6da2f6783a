# What both runs of this study share: the shipped indoor network (256 nodes, K = 2 centred blocks)
# fine-tuned from riga-indoor.safetensors with the softmax coarse loss + slack NLL, lr 1.5e-4.
name: indoor
base: indoor
sampling: {max_points: 12000}
training:
  learning_rate: 1.5e-4
  lr_decay: 0.95
  epochs: 100
  batch_size: 1
  train_node_pairs: 128
  overlap_threshold: 0.0375
  seed: 0
  circle_normalize: true
  circle_overlap_weighting: sqrt
  fine_reduction: mean
  coarse_loss: softmax
  coarse_temperature: 0.1
run:
  cache_frames: false
  pool_dir: runs/pool-real      # the synthetic pairs are shared by both runs (same seed, same order)
  checkpoint_every: 100
  keep_checkpoints: 0
  val_every: 0                  # the curve is measured offline (curve.py), on the held-out walk
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  val_estimator: lgr
