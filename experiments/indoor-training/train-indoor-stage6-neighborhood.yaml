# A sixth stage tried on the shipped indoor weights (docs/training.md, "The neighbourhood descriptor"): stage 5
# (experiments/indoor-training/train-indoor-stage5.yaml: the same pairs, data seed 31, the same steps and learning rate) plus Ψn
# (network.neighborhood_nodes: 32), PPFs of each node to its 32 nearest nodes, added to d0 = g + s from a
# zero-initialised last layer, so step 0 is the shipped model exactly. Stage 5 at the same step is its control.
#   riga train --config experiments/indoor-training/train-indoor-stage6-neighborhood.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: train-indoor-stage5.yaml   # everything not named below is as there
network: {neighborhood_nodes: 32}
run: {out_dir: runs/train-indoor-stage6-neighborhood}
