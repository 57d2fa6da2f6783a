# outdoor-icp-pose-only.yaml with a cheaper verification (icp_iterations: 5): a speed candidate of issue 41 item 5,
# judged by the rule in README.md (tuning_check.py --pairs both)
name: outdoor-speed-B
base: outdoor-icp-pose-only.yaml
policies:
  verify: {icp_iterations: 5}
