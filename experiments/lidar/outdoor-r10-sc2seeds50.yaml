# round 10 of the speed rule (README.md, item 5): outdoor with SC²'s hypotheses grown from 50 seeds (was 100)
name: outdoor-r10-sc2seeds50
base: outdoor
estimator:
  sc2: {seeds: 50}
