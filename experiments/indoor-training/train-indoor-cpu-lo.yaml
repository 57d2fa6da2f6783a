# Stage 2 of the shipped weights/riga-indoor: continue the stage-1 model (experiments/indoor-training/train-indoor-cpu.yaml,
# overlap 30-100 %) on fresh synthetic pairs with 10-100 % overlap, the range of Predator's
# 3DMatch training split, so that 3DLoMatch-like pairs (10-30 %) are seen in training too.
# Same network and recipe otherwise; data seed 3 (stage 1 used 0). Checkpoints were chosen on the
# stage-1 validation pairs (seed 1) in both overlap ranges (experiments/tools/node_hit_rate.py --val-overlap).
#   riga train --config experiments/indoor-training/train-indoor-cpu-lo.yaml --init-weights runs/indoor-cpu/checkpoints/step-002652/model.safetensors
base: train-indoor-cpu.yaml   # everything not named below is as there
data:
  seed: 3
  options:
    overlap_range: [0.1, 1.0]
run: {out_dir: runs/indoor-cpu-lo}
