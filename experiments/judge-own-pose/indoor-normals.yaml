# indoor with the second-pose choice that also weighs the normals (experiments/judge-own-pose/README.md)
base: indoor
policies:
  second_pose: {choice: inliers+normals}
