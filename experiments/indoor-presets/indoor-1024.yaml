# `indoor` with 1024 nodes per cloud at test time, read by riga-indoor-768 (the shipped indoor file
# trained on for 500 steps at 768 nodes; experiments/indoor-presets/riga-indoor-768.md). Denser nodes still:
# smaller vicinities, so the fine level's correspondences lie closer to the truth, at some cost in
# node-pair precision. On the rotated real pairs (seeds 0-2), by RIGA's own correspondences:
# inlier ratio 23.4 / 4.7 % (3DMatch / 3DLoMatch) against indoor-768's 20.0 / 3.5 % and the same
# 45 / 17 registered; on fresh seeds 12-14 22.7 / 3.7 % and 45 / 15 against 20.3 / 3.6 % and 45 / 17
# (the low-overlap gain does not hold). About 1.6x indoor-768's time. An option, not the default.
# docs/presets.md, "1024 nodes".
#   riga register a.ply b.ply --preset experiments/indoor-presets/indoor-1024.yaml
name: indoor-1024
base: indoor
weights: riga-indoor-768.safetensors   # beside this file (experiments/indoor-presets/riga-indoor-768.md)
sampling:
  num_nodes: 1024
