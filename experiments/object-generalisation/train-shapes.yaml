# Issue 42 item 3: the object model trained on for more shape variety, from the shipped
# riga-object weights (same network: K = 2 centred attention blocks), same loss as its stage 2
# (softmax coarse loss + slack NLL). Data: ShapePairs (riga.data.synthetic.shape_pairs) under
# the ModelNet / PRNet noise protocol: procedural shapes of every family (superquadrics,
# lathes, extrusions, smooth bumps, CSG unions, near-symmetric shapes on purpose, the old
# primitives) and, for a quarter of the pairs, the 16 shared meshes. None of the held-out
# meshes (README.md) is read. Validation: procedural shapes of another seed.
#   nice -n 5 riga train --config experiments/object-generalisation/train-shapes.yaml \
#       --init-weights src/riga/weights/riga-object.safetensors --max-minutes 60
name: object
base: object
training:
  learning_rate: 2.0e-4
  lr_decay: 0.95
  epochs: 100
  batch_size: 4
  train_node_pairs: 128
  overlap_threshold: 0.02
  seed: 0
  circle_normalize: true
  circle_overlap_weighting: sqrt
  fine_reduction: mean
  coarse_loss: softmax
  coarse_temperature: 0.1
data:
  kind: synthetic-shapes
  train_pairs: 40000
  val_pairs: 24
  seed: 42
  options:
    mesh_share: 0.25
    meshes: [objects/modelnet40-meshes/airplane_0627.off, objects/modelnet40-meshes/bed_0516.off,
             objects/modelnet40-meshes/modelnet_airplane_0675.off, objects/scanned-and-cad-models/beetle.obj,
             objects/scanned-and-cad-models/cow.obj, objects/scanned-and-cad-models/fandisk.obj,
             objects/scanned-and-cad-models/igea.ply, objects/scanned-and-cad-models/nefertiti.obj,
             objects/scanned-and-cad-models/rocker-arm.obj, objects/scanned-and-cad-models/spot.obj,
             objects/scanned-and-cad-models/stanford-bunny.obj, objects/scanned-and-cad-models/teapot.obj,
             objects/trimesh-models/chair_model.obj, objects/trimesh-models/featuretype.STL,
             objects/trimesh-models/rabbit.obj, objects/trimesh-models/teapot.stl]
  val_options: {}   # procedural shapes only
run:
  cache_frames: false
  out_dir: runs/object-shapes
  checkpoint_every: 100
  keep_checkpoints: 60
  val_every: 1
  num_workers: 1
  augment_rotation: true
  rotation_max_deg: 360.0
  rr_threshold: 0.1
  ir_threshold: 0.05
  fmr_threshold: 0.05
  val_estimator: lgr
