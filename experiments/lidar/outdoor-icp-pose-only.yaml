# outdoor with ICP on the estimator's pose alone (no node-pair ICP candidates): the verification
# stage still scores SC²'s top 5 and 10 node-pair poses. Speed study of issue 41 item 5.
name: outdoor-icp-pose-only
base: outdoor-before.yaml   # the preset as it was when this was measured
estimator:
  icp: {hypotheses: 0}
