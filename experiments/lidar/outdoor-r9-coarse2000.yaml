# round 9 of the speed rule (README.md, item 5): outdoor whose verification ICP at 4τ pulls toward 2000 target points (was all)
name: outdoor-r9-coarse2000
base: outdoor
policies:
  verify: {coarse_target_points: 2000}
