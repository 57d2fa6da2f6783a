# outdoor as it was before this evening's changes (items 5, continued, and 6): one node sampling,
# 256 nodes, RANSAC's 50000 iterations, 30 ICP iterations, 10 node-pair candidates and 10 ICP
# iterations in the verification
name: outdoor-no-restarts
base: outdoor
sampling: {num_nodes: 256}
estimator:
  ransac: {iterations: 50000}
  icp: {iterations: 30}
policies:
  restarts: 1
  restart_below: null
  verify: {node_pair_hypotheses: 10, icp_iterations: 10}
