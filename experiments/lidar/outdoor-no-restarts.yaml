# outdoor as it was before this evening's changes (items 5 and 6): one node sampling, RANSAC's
# 50000 iterations, 10 node-pair candidates in the verification
name: outdoor-no-restarts
base: outdoor
estimator:
  ransac: {iterations: 50000}
policies:
  restarts: 1
  restart_below: null
  verify: {node_pair_hypotheses: 10}
