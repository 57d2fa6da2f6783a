# outdoor-speed-D.yaml (verification ICP at 4τ and τ only) with the 180° flips of outdoor-speed-E.yaml;
# judged by the rule in README.md (tuning_check.py --pairs both)
name: outdoor-speed-F
base: outdoor-speed-D.yaml
policies:
  verify: {flip_angles_deg: [180]}
