# round 10 of the speed rule (README.md, item 5): outdoor whose verification ICP at 4τ pulls toward 1000 target points (was 2000)
name: outdoor-r10-coarse1000
base: outdoor
policies:
  verify: {coarse_target_points: 1000}
