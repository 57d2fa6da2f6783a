# Outdoor LiDAR in metres (KITTI scale): the indoor network at 12x the lengths (30 cm voxels).
name: outdoor
base: indoor
sampling:
  voxel_size: 0.3
  num_nodes: 192               # indoor's 256 cost time and registered no more tuning pairs
  support_radius: 3.6
  normal_orientation: sensor   # the LiDAR sits at the origin of each scan
network:
  local_distance_scale: 3.6
  global_distance_scale: 36.0
matching:
  consensus_candidates: 0      # indoor's node consensus is unmeasured outdoors
estimator:
  method: ransac
  ransac: {iterations: 2000}   # the verification's SC² and node-pair candidates stand beside its pose
  sc2: {seeds: 50}             # SC²'s hypotheses for the verification, from 50 seeds
  inlier_threshold: 0.6
  lgr: {inlier_threshold: 1.2}
  icp: {threshold: 0.6, iterations: 15}
policies:
  arbiter: false
  second_pose: {enabled: false}
  restarts: 3                  # up to 3 node samplings, but only while the verification is unsure:
  restart_below: 0.25          # a verified score below 0.25 and no two runs on one pose (far pairs)
  verify: {enabled: true, sc2_hypotheses: 5, node_pair_hypotheses: 5, flip_angles_deg: [],   # far pairs that turn or slide
           icp_scales: [4, 1], icp_iterations: 6,   # each candidate's short ICP at 2.4 m, then 0.6 m,
           coarse_target_points: 1000}              # the 2.4 m one toward 1000 target points
training:
  overlap_threshold: 0.45
