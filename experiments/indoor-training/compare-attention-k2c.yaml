# Same-budget comparison of attention (docs/training.md, "Attention"): the shipped indoor
# weights trained on for the same steps on the same fresh synthetic pairs (10-100 % overlap,
# data seed 21), K = 2 attention blocks with per-frame centring, grown from the K = 0 weights (zero-initialised, so step 0 equals them).
#   python -m riga.training.pool --config experiments/indoor-training/compare-attention-k0.yaml   # optional: fill the shared pool ahead
#   riga train --config experiments/indoor-training/compare-attention-k2c.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: compare-attention-k0.yaml   # everything not named below is as there
network: {num_blocks: 2, attention_centering: true}
run: {out_dir: runs/compare-attention-k2c}
