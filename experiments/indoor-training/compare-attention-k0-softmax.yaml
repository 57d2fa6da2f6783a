# The coarse-loss variant of compare-attention-k0.yaml: training.coarse_loss softmax, same pairs.
# Same-budget comparison of attention (docs/training.md, "Attention"): the shipped indoor
# weights trained on for the same steps on the same fresh synthetic pairs (10-100 % overlap,
# data seed 21), K = 0 (the control).
#   python -m riga.training.pool --config experiments/indoor-training/compare-attention-k0.yaml   # optional: fill the shared pool ahead
#   riga train --config experiments/indoor-training/compare-attention-k0-softmax.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: compare-attention-k0.yaml   # everything not named below is as there
training: {coarse_loss: softmax, coarse_temperature: 0.1}
run: {out_dir: runs/compare-attention-k0-softmax}
