# round 8 of the speed rule (README.md, item 5): outdoor matching 192 node pairs (was 256)
name: outdoor-r8-pairs192
base: outdoor
matching:
  num_node_pairs: 192
