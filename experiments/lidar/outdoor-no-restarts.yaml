# outdoor as it was before the restarts (item 6): one node sampling
name: outdoor-no-restarts
base: outdoor
policies:
  restarts: 1
  restart_below: null
