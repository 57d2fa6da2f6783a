# A sixth stage tried on the shipped indoor weights with an overlap head (docs/training.md, "Overlap head"):
# stage 5-lo (experiments/indoor-training/train-indoor-stage5-lo.yaml: the same learning rate and decay, data seed 41, synthetic pairs
# at 10-50 % overlap, read from the same pool) with MLP_o on d~ trained jointly by binary cross-entropy against
# "this node's vicinity overlaps the other frame". With the shipped weights frozen, a classifier on d~ tells
# overlap nodes apart with ROC AUC 0.68 at 10-30 % overlap; a perfect mask would lift the share of right pairs
# among the 128 closest from 0.136 to 0.362. This asks whether training the network with the head gets there.
#   riga train --config experiments/indoor-training/train-indoor-stage6-overlap.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: train-indoor-stage5-lo.yaml   # everything not named below is as there
network: {overlap_head: true}
training: {overlap_loss_weight: 1.0, overlap_head_lr: 1.5e-3}   # the head at 10x the rest
run: {out_dir: runs/train-indoor-stage6-overlap}
