# indoor, with the FPFH second pose estimated from the 2500 mutual matches with the best Lowe ratio
# (the fpfh-sc2 baseline's selection) instead of all of them
base: indoor
policies:
  second_pose: {max_matches: 2500}
