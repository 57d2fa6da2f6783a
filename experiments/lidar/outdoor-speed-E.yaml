# outdoor-icp-pose-only.yaml with the 180° flips of the pose among the verified candidates (as the
# object preset has them): the flips the cropped tuning pairs show (kitti-crop28); judged by the
# rule in README.md (tuning_check.py --pairs both)
name: outdoor-speed-E
base: outdoor-icp-pose-only.yaml
policies:
  verify: {flip_angles_deg: [180]}
