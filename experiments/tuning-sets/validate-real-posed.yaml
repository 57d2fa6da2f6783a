# Real-viewpoint validation for tuning the indoor preset (data kind real-posed,
# lab.posed_frames): the 5 posed Kinect frames of train-real/slambook-kinect-5-posed, every
# frame pair under random rigid motions. Free for tuning (train-real/), unlike 3dmatch/.
#   .venv/bin/python experiments/indoor-presets/estimator_sweep.py experiments/tuning-sets/validate-real-posed.yaml \
#       src/riga/weights/riga-indoor.safetensors --pairs 30 --thresholds 0.1 --node-pairs 256 \
#       --estimators sc2-groups --fpfh-matches 0 2000
name: indoor
base: indoor
data:
  kind: real-posed
  train_pairs: 30
  val_pairs: 30
  seed: 0
run:
  rr_threshold: 0.2
  ir_threshold: 0.1
