# The overlap head alone on the shipped indoor descriptors (docs/training.md, "Overlap head"): the same pairs,
# rates and head as experiments/indoor-training/train-indoor-stage6-overlap.yaml, but only MLP_o learns (training.trainable:
# overlap), so every descriptor and every match stays the shipped file's and only the node-pair ranking
# changes, through matching.overlap_weight.
#   riga train --config experiments/indoor-training/train-indoor-stage6-overlap-head.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: train-indoor-stage6-overlap.yaml   # everything not named below is as there
training: {trainable: overlap}
run: {out_dir: runs/train-indoor-stage6-overlap-head}
