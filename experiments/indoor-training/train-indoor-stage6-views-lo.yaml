# The replicate of train-indoor-stage6-views.yaml on another data draw (docs/results.md, "2026-12-18"):
# stage 5-lo (experiments/indoor-training/train-indoor-stage5-lo.yaml: data seed 41, synthetic overlap 10-50 %, its pooled pairs)
# with 30 % of the pairs cut from two labelled real views (data kind real-views), so stage 5-lo at the same
# step is its control, as stage 5 is stage6-views'.
#   riga train --config experiments/indoor-training/train-indoor-stage6-views-lo.yaml --init-weights src/riga/weights/riga-indoor.safetensors
base: train-indoor-stage6-views.yaml   # everything not named below is as there
data:
  seed: 41
  options:
    parts:
      - {kind: synthetic-indoor, share: 0.7, options: {overlap_range: [0.1, 0.5]}}
      - {kind: real-views, share: 0.3, options: {overlap_range: [0.1, 0.6]}}
run: {out_dir: runs/train-indoor-stage6-views-lo}
