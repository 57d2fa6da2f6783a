# Half real fragment pairs of the HoloLens office walk (riga.data.posed_fragments; its last fifth held
# out), half virtual-scanner pairs, 10-100 % overlap.
#   riga train --config experiments/real-posed-training/train-mixed.yaml \
#       --init-weights src/riga/weights/riga-indoor.safetensors --max-steps 1200
base: common.yaml
data:
  kind: mixed
  train_pairs: 4000
  val_pairs: 0
  seed: 101
  options:
    parts:
      - {kind: posed-fragments, share: 0.5, options: {overlap_range: [0.1, 1.0]}}
      - {kind: synthetic-indoor, share: 0.5, options: {overlap_range: [0.1, 1.0]}}
run: {out_dir: runs/real-mixed}
