# The configuration that trained the shipped weights/riga-object: the CPU "object" preset on
# synthetic object pairs (procedural objects, ModelNet-style 768-of-1024 partial crops, noise
# N(0, 0.01) clipped at 0.05, full rotations), sized to train on a 2-core CPU (the shipped
# checkpoint: step 2400 = 9600 fresh pairs, 65 min, 1 thread); lr 5e-4 as for indoor.
# riga train --config experiments/object-training/train-object-cpu.yaml
name: object
base: object
network: {num_blocks: 0, attention_centering: false}   # stages before attention; the shipped file's last stage adds K = 2 (weight card)
training:
  learning_rate: 5.0e-4
  lr_decay: 0.95
  epochs: 100
  batch_size: 4
  train_node_pairs: 128
  overlap_threshold: 0.02
  seed: 0
  # loss scaling of the reference code: circle loss / γ, fine NLL averaged per target entry
  circle_normalize: true
  circle_overlap_weighting: sqrt
  fine_reduction: mean
data:
  kind: synthetic-object
  train_pairs: 12000   # fresh pairs every step (the first recipe repeated 2000 pairs; its loss stalled after one epoch)
  val_pairs: 24
  seed: 0
  options: {}
run:
  cache_frames: false   # every pair is seen once: keeping prepared frames only fills memory (~5 MB per indoor pair)
  out_dir: runs/object-cpu
  checkpoint_every: 200
  keep_checkpoints: 30
  val_every: 1
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.1        # unit-sphere objects
  ir_threshold: 0.05
  fmr_threshold: 0.05
  val_estimator: lgr
