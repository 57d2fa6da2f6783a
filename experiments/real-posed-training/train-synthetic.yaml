# The control: the same run without the real pairs (virtual-scanner pairs only, the same seed, so its
# synthetic pairs are the mixed run's and more).
#   riga train --config experiments/real-posed-training/train-synthetic.yaml \
#       --init-weights src/riga/weights/riga-indoor.safetensors --max-steps 1200
base: common.yaml
data:
  kind: synthetic-indoor
  train_pairs: 4000
  val_pairs: 0
  seed: 101
  options: {overlap_range: [0.1, 1.0]}
run: {out_dir: runs/real-control}
