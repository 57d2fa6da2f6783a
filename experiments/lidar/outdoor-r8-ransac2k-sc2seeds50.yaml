# round 8 of the speed rule (README.md, item 5): both of outdoor-r8-ransac2k and outdoor-r8-sc2seeds50
name: outdoor-r8-ransac2k-sc2seeds50
base: outdoor
estimator:
  ransac: {iterations: 2000}
  sc2: {seeds: 50}
