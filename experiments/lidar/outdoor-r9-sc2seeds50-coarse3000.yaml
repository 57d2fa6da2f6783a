# round 9 of the speed rule (README.md, item 5): outdoor-r9-sc2seeds50 and outdoor-r9-coarse3000 together
name: outdoor-r9-sc2seeds50-coarse3000
base: outdoor
estimator:
  sc2: {seeds: 50}
policies:
  verify: {coarse_target_points: 3000}
