# outdoor with ICP on the estimator's pose alone (no node-pair ICP candidates): the verification
# stage still scores SC²'s top 5 and 10 node-pair poses. Speed study of issue 41 item 5.
name: outdoor-icp-pose-only
base: outdoor
estimator:
  icp: {hypotheses: 0}
