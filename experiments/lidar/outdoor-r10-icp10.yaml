# round 10 of the speed rule (README.md, item 5): outdoor whose final ICP runs at most 10 iterations (was 15)
name: outdoor-r10-icp10
base: outdoor
estimator:
  icp: {iterations: 10}
