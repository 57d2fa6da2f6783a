# The indoor preset at 384 nodes and 512 test node pairs, with the same weights (trained at 256):
# more pairs registered on the validation sets, about 0.1-0.2 s more a pair (docs/presets.md,
# "Nodes at test time"; not the default: it goes over the 1 s goal of the runtime table).
#   riga register A.ply B.ply --preset experiments/indoor-presets/indoor-384.yaml --weights src/riga/weights/riga-indoor.safetensors
name: indoor-384
base: indoor
sampling:
  num_nodes: 384
matching:
  num_node_pairs: 512
  consensus_candidates: 0  # measured without node consensus
