# Real-fragment validation for tuning the indoor preset at low overlap (data kind real-crops,
# riga.data.real_crops): two crops of one real scan of train-real/ that share 10-30 % of their
# points, each keeping its own random half of them (so the shared surface is sampled apart),
# under a random rigid motion. The views are the fused Open3D fragment, the two laser room scans
# and the Kinect office view: scans that are not single
# Kinect frames, closer to 3DMatch's fused fragments than validate-real-posed.yaml. Free for
# tuning (train-real/); the shipped weights never saw a real scan. Both crops come from one
# viewpoint, which real pairs do not.
#   .venv/bin/python experiments/indoor-presets/variant_sweep.py experiments/tuning-sets/validate-real-fragments.yaml \
#       src/riga/weights/riga-indoor.safetensors --pairs 40 --variant preset:
name: indoor
base: indoor
data:
  kind: real-crops
  train_pairs: 40
  val_pairs: 40
  seed: 0
  val_seed: 151
  options:
    overlap_range: [0.1, 0.3]
    keep: 0.5
  val_options:
    overlap_range: [0.1, 0.3]
    keep: 0.5
    views:
      - open3d-fragment/fragment.pcd
      - pcl-room-scans/room_scan1.pcd
      - pcl-room-scans/room_scan2.pcd
      - pcl-single-views/office1.pcd
run:
  rr_threshold: 0.2
  ir_threshold: 0.1
