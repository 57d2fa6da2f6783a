# outdoor after item 6 (restarts) and before the second speed change (item 5, continued)
name: outdoor-restarts-before-speed
base: outdoor
estimator:
  ransac: {iterations: 50000}
policies:
  verify: {node_pair_hypotheses: 10}
