# round 8 of the speed rule (README.md, item 5): outdoor with RANSAC at most 2000 iterations (was 5000)
name: outdoor-r8-ransac2k
base: outdoor
estimator:
  ransac: {iterations: 2000}
