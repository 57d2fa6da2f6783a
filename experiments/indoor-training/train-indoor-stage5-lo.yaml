# A fifth stage, low-overlap variant (not shipped; docs/results.md, "2026-12-18, evening"): experiments/indoor-training/train-indoor-stage5.yaml on fresh pairs at 10-50 %
# overlap (data seed 41), so more of them fall in 3DLoMatch's 10-30 % range than at 10-100 %.
# Same init, learning rate and decay.
#   riga train --config experiments/indoor-training/train-indoor-stage5-lo.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: train-indoor-stage5.yaml   # everything not named below is as there
data:
  seed: 41
  options:
    overlap_range: [0.1, 0.5]
run: {out_dir: runs/train-indoor-stage5-lo}
