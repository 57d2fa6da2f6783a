# `indoor` with 768 nodes per cloud at test time instead of 256, read by its own file,
# riga-indoor-768 (the shipped indoor file trained on for 500 steps at 768 nodes; its card is
# experiments/indoor-presets/riga-indoor-768.md). Denser nodes give smaller vicinities, so a right node
# pair's correspondences lie closer, and a larger pool to rank the 256 node pairs from. On the
# rotated real pairs (seeds 0-2), by RIGA's own correspondences: inlier ratio 20.0 / 3.5 %
# (3DMatch / 3DLoMatch) against `indoor`'s 10.2 / 1.9 %. As it ships (with `indoor`'s FPFH second
# pose) it registers 45 / 33 of 45 against `indoor`'s 45 / 35, in about 1.8-2.5x the time, so it
# is an option, not the default. docs/presets.md, "768 nodes".
#   riga register a.ply b.ply --preset experiments/indoor-presets/indoor-768.yaml
name: indoor-768
base: indoor
weights: riga-indoor-768.safetensors   # beside this file (experiments/indoor-presets/riga-indoor-768.md)
sampling:
  num_nodes: 768
