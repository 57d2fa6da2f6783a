# The second option of the data: single-frame pairs. Half real pairs of single back-projected HoloLens
# frames (one every 10 frames of the first four fifths of the walk; the last fifth held out), half
# virtual-scanner pairs, 10-100 % overlap. Everything else is the mixed run's (same seed, same
# synthetic pairs), so the two differ only in what a real training cloud is.
#   riga train --config experiments/real-posed-training/train-single.yaml \
#       --init-weights src/riga/weights/riga-indoor.safetensors --max-steps 1200
base: common.yaml
data:
  kind: mixed
  train_pairs: 4000
  val_pairs: 0
  seed: 101
  options:
    parts:
      - {kind: posed-fragments, share: 0.5, options: {overlap_range: [0.1, 1.0], frames_per_fragment: 1}}
      - {kind: synthetic-indoor, share: 0.5, options: {overlap_range: [0.1, 1.0]}}
run: {out_dir: runs/real-single}
