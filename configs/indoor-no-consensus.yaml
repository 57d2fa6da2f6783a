# The indoor preset without its node consensus: all 256 node pairs by the hub-corrected ranking,
# as before 2026-12-18 (docs/presets.md, "Node consensus"); the shipped indoor weights fit it.
name: indoor
base: indoor
matching:
  consensus_candidates: 0
