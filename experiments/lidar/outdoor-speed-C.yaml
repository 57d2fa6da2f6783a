# outdoor-icp-pose-only.yaml with a cheaper verification (max_points: 500): a speed candidate of issue 41 item 5,
# judged by the rule in README.md (tuning_check.py --pairs both)
name: outdoor-speed-C
base: outdoor-icp-pose-only.yaml
policies:
  verify: {max_points: 500}
