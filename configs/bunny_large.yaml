# The largest experiment: the bunny refined three times (Loop
# subdivision, 117,570 vertices), ≈ 100,000 control points (11,532 on the
# surface, 88,546 inside, 1.9 mm apart), the same spot as configs/bunny.yaml;
# ground truth on 2 mm cells. Keys not given take their defaults
# (docs/config.md). The state is the estimated region around the spot's path
# (model.active_radius, docs/model.md "The estimated region": ≈ 1,000–2,100
# of the 100,000 points at a time); the whole part in the state would not run
# in useful time (docs/filter.md, "On a 3-D graph").
name: bunny_large
part:
  kind: mesh
  mesh_file: ../data/bunny.obj   # relative to this file's folder
  mesh_scale: 0.015            # m per file unit: ≈ 0.15 m tall
  mesh_up: y
  mesh_subdivisions: 3
  control_point_spacing: 0.0019
  power: 400                   # W
  torch_speed: 0.005           # m/s
  duration: 40                 # s
model:
  heat_input_efficiency: 0.8
  heat_input_radius: 0.003     # m
  torch_noise_radius: 0.003    # m
  active_radius: 0.012         # m: the points within 12 mm of the spot's path ...
  active_hold: 5               # s: ... over the last 5 s and the next update's
process:
  voxel: 0.002                 # m
camera:
  range_min: 273               # K
  range_max: 1273              # K
