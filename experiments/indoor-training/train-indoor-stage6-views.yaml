# A sixth stage tried on the shipped indoor weights with two different real views per pair (docs/training.md,
# "Real views"): stage 5 (experiments/indoor-training/train-indoor-stage5.yaml: the same learning rate and decay, data seed 31) with
# 30 % of its pairs cut from two labelled views of train-real/ (data kind real-views, overlap 10-60 %); the
# synthetic 70 % is stage 5's pairs of the same indices (read from the same pool). Half crops of one real view
# (train-indoor-stage6-real.yaml) did not help on the real posed frames; this asks whether a real second
# viewpoint does.
#   riga train --config experiments/indoor-training/train-indoor-stage6-views.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: train-indoor-stage6-real.yaml   # stage 5 as mixed data; everything not named below is as there
data:
  kind: mixed
  options:
    parts:
      - {kind: synthetic-indoor, share: 0.7, options: {overlap_range: [0.1, 1.0]}}
      - {kind: real-views, share: 0.3, options: {overlap_range: [0.1, 0.6]}}
run: {out_dir: runs/train-indoor-stage6-views}
