# Experiment, not shipped (docs/presets.md, "1024 nodes"): riga-indoor-768 trained on at the 1024 nodes
# experiments/indoor-presets/indoor-1024.yaml reads it at; fresh pairs (data seed 81), lr 1.5e-4. 951 steps in 50 min on the
# 2-core CPU; tuning IR 0.234 at the last step against the 0.236 its rule asked (0.226 for its start).
#   riga train --config experiments/indoor-training/train-indoor-1024.yaml --init-weights experiments/indoor-presets/riga-indoor-768.safetensors --max-minutes 50
base: train-indoor-768.yaml   # everything not named below is as there
sampling: {num_nodes: 1024}
data: {seed: 81}
run: {out_dir: runs/train-indoor-1024, pool_dir: runs/pool1024, checkpoint_every: 50}
