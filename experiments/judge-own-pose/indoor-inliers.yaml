# indoor with the second-pose choice it shipped before this study (inliers over both sets, no normals veto)
base: indoor
policies:
  second_pose: {choice: inliers}
