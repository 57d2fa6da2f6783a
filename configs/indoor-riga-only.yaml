# The indoor preset without the second pose from FPFH (matching.fpfh_pose: false): every pose comes
# from RIGA's own correspondences, as in the paper, and no pair pays for FPFH. indoor until
# 2026-12-19; on the rotated real pairs it registers 45 / 45 and 19 / 45 (3DMatch / 3DLoMatch,
# seeds 0-2) against indoor's 45 and 34 (docs/presets.md, "A second pose from FPFH").
#   riga register A.ply B.ply --preset configs/indoor-riga-only.yaml
name: indoor-riga-only
base: indoor
matching:
  fpfh_pose: false
