# The outdoor preset as it was before the speed change of 2026-12-24 (ICP on the pose and 5
# node-pair poses; verification ICP at 4, 2 and 1 τ), for runs beside today's preset.
name: outdoor-before
base: outdoor
estimator:
  icp: {hypotheses: 5}
policies:
  verify: {icp_scales: [4, 2, 1]}
