# `indoor` with 768 nodes per cloud at test time instead of 256 (the weights trained at 256; the
# network reads any count, and the global signature reads the same first 128 farthest-point
# nodes). Denser nodes give smaller vicinities, so a right node pair's correspondences lie
# closer, and a larger pool to rank the 256 node pairs from: about twice `indoor`'s inlier ratio
# on the rotated real pairs (3DMatch 18.7-20.4 % against 10.0-10.3 %, seeds 0-2) at the same
# recall on 3DMatch (45 / 45) and one pair fewer on 3DLoMatch (34 against 35 of 45), in about
# 1.8-2.5x the time (redkitchen pair: 1.74 s against 0.94 s, and 2.56 s against 1.04 s, in two
# runs). docs/presets.md, "768 nodes".
#   riga register a.ply b.ply --preset configs/indoor-768.yaml
name: indoor-768
base: indoor
sampling:
  num_nodes: 768
