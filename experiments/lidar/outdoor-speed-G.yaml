# outdoor-speed-D.yaml (the shipped outdoor since 2026-12-24) scoring 500 points of each cloud
# instead of 1000 in the verification; judged by the rule in README.md (tuning_check.py --pairs both)
name: outdoor-speed-G
base: outdoor-speed-D.yaml
policies:
  verify: {max_points: 500}
