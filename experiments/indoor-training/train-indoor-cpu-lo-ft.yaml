# Stage 3 of the shipped weights/riga-indoor: stage 2 (experiments/indoor-training/train-indoor-cpu-lo.yaml) continued
# at a lower learning rate, 1.5e-4 instead of 5e-4 (held-out node matching had stopped rising at
# 5e-4), on fresh pairs (data seed 5), overlap 10-100 %.
#   riga train --config experiments/indoor-training/train-indoor-cpu-lo-ft.yaml --init-weights runs/indoor-cpu-lo/checkpoints/step-001209/model.safetensors
base: train-indoor-cpu-lo.yaml   # everything not named below is as there
training: {learning_rate: 1.5e-4}
data: {seed: 5}
run: {out_dir: runs/indoor-cpu-lo-ft}
