# Experiment (docs/training.md, "A global softmax"): experiments/indoor-training/train-indoor-1024.yaml (riga-indoor-768 trained
# on at 1024 nodes, lr 1.5e-4) with the coarse term's global softmax added at weight 1
# (training.coarse_global_weight), on fresh pairs (data seed 91). Its control is train-indoor-1024.yaml's
# run: the same file, node count, pairs' distribution and learning rate, without the global term.
# Result (not shipped): 1374 steps in 75 min, tuning IR 0.242 at the last step against the 0.246 its rule asked
# (the control's best 0.234).
#   riga train --config experiments/indoor-training/train-indoor-1024-global.yaml --init-weights experiments/indoor-presets/riga-indoor-768.safetensors --max-minutes 75
base: train-indoor-1024.yaml   # everything not named below is as there
training: {coarse_global_weight: 1.0}
data: {seed: 91}
run: {out_dir: runs/train-indoor-1024-global, pool_dir: runs/pool1024g, checkpoint_every: 50}
