# outdoor after item 6 (restarts) and before the speed changes that followed (item 5, continued)
name: outdoor-restarts-before-speed
base: outdoor
sampling: {num_nodes: 256}
estimator:
  ransac: {iterations: 50000}
  icp: {iterations: 30}
policies:
  verify: {node_pair_hypotheses: 10, icp_iterations: 10}
