# round 10 of the speed rule (README.md, item 5): outdoor-r10-sc2seeds50 and outdoor-r10-coarse1000 together
name: outdoor-r10-sc2seeds50-coarse1000
base: outdoor
estimator:
  sc2: {seeds: 50}
policies:
  verify: {coarse_target_points: 1000}
