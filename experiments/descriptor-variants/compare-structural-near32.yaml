# Same-budget comparison of the structural context (docs/training.md, "The structural descriptor at low overlap"): the shipped indoor
# weights trained on for the same steps on the same fresh synthetic pairs (10-100 % overlap,
# data seed 21) as experiments/indoor-training/compare-attention-k0.yaml (the control), s over each node's 32 nearest nodes.
#   python -m riga.training.pool --config experiments/indoor-training/compare-attention-k0.yaml   # optional: fill the shared pool ahead
#   riga train --config experiments/descriptor-variants/compare-structural-near32.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: ../indoor-training/compare-attention-k0.yaml   # everything not named below is as there
network: {structural_neighbors: 32}
run: {out_dir: runs/compare-structural-near32}
