# The overlap head alone on the shipped indoor descriptors, trained on real views only (docs/training.md,
# "Overlap head"): as experiments/indoor-training/train-indoor-stage6-overlap-head.yaml, but half the pairs are cut from two labelled
# real views (data kind real-views) and half are two crops of one real view (real-crops), both at 10-60 % overlap.
# The synthetic-trained head lowered the real posed frames' RR; this asks whether a head that learnt on real
# frames raises it. Descriptors and matches stay the shipped file's.
#   riga train --config experiments/indoor-training/train-indoor-stage6-overlap-real.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: train-indoor-stage6-views.yaml   # stage 5's rates and mixed data; everything not named below is as there
network: {overlap_head: true}
training: {overlap_loss_weight: 1.0, overlap_head_lr: 1.5e-3, trainable: overlap}   # as the -head run
data:
  options:
    parts:
      - {kind: real-views, share: 0.5, options: {overlap_range: [0.1, 0.6]}}
      - {kind: real-crops, share: 0.5, options: {overlap_range: [0.1, 0.6]}}
run: {out_dir: runs/train-indoor-stage6-overlap-real}
