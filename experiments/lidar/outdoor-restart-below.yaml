# outdoor, plus restarts only where the verification is unsure: a pair whose verified score
# (fitness - 2 x free space) is below 0.25 is registered again with another node sampling, up
# to 3 runs, and the run of the highest verified score is kept (experiments/lidar/README.md, item 6)
name: outdoor-restart-below
base: outdoor
policies:
  restarts: 3
  restart_below: 0.25
