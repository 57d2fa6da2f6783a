# outdoor (since 2026-12-24: outdoor-speed-D.yaml) verifying only a pose with fewer than 20 inlier
# correspondences; on the tuning pairs verification changed no pose with 10 or more (and once turned
# a right one with 42 into a flip). Judged by the rule in README.md (tuning_check.py --pairs both).
name: outdoor-verify-below-20
base: outdoor-speed-D.yaml   # outdoor as it was when this was measured
policies:
  verify: {below: 20}
