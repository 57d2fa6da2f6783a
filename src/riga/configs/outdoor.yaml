# Outdoor LiDAR scans in metres (KITTI scale, 0.3 m voxels).
# No outdoor training data is reachable here, so this preset runs the *indoor* model at a
# rescaled resolution: every length of the indoor preset is multiplied by 12 (= 0.3 / 0.025),
# so the point pair features the network reads (distances divided by the scales below,
# angles) follow the same distribution as on 2.5 cm indoor fragments. The weights shipped
# for "indoor" are used (see riga.model.weights.SHIPPED_WEIGHTS).
name: outdoor
base: indoor
sampling:
  voxel_size: 0.3
  support_radius: 3.6
  normal_k: 33
  normal_orientation: sensor   # the LiDAR sits at the origin of each scan
network:
  local_distance_scale: 3.6
  global_distance_scale: 36.0
estimator:
  # RANSAC + ICP with the 5 node-pair poses, as before indoor moved to sc2 (sc2 is unmeasured
  # outdoors: no outdoor training or validation data here)
  method: ransac
  icp_hypotheses: 5
  inlier_threshold: 0.6
  lgr_inlier_threshold: 1.2
  icp_threshold: 0.6
matching:
  consensus_candidates: 0  # indoor's node consensus and arbiter are unmeasured outdoors
  fpfh_pose: false  # so is indoor's second pose from FPFH
training:
  overlap_threshold: 0.45
