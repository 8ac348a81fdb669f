# The large-mesh experiment: the Stanford bunny scaled to ≈ 0.15 m,
# ≈ 9,500 control points (1,987 on the surface, 7,528 inside, 4.2 mm apart),
# heated by a 400 W spot travelling over its back at 5 mm/s; ground truth
# from the voxelized bunny (3 mm cells). Keys not given take their defaults
# (docs/config.md). The state is the region around the spot's path
# (57–156 points, ≈ 11 s for the run; docs/model.md "The estimated region");
# --set model.active_radius=0 puts every point in the state (≈ 1 h on this
# 2-core host: one prediction on the bunny's 3-D graph takes ≈ 8 s).
name: bunny
part:
  kind: mesh
  mesh_file: ../data/bunny.obj   # relative to this file's folder
  mesh_scale: 0.015            # m per file unit: ≈ 0.15 m tall
  mesh_up: y
  mesh_subdivisions: 1         # 7,300 vertices for the surface selection
  control_point_spacing: 0.0042
  power: 400                   # W
  torch_speed: 0.005           # m/s
  duration: 40                 # s
model:
  heat_input_efficiency: 0.8   # the model puts the absorbed spot power in (as process.source.efficiency)
  active_radius: 0.012         # m: the points within 12 mm of the spot's path ...
  active_hold: 5               # s: ... over the last 5 s and the next update's
  heat_input_radius: 0.003     # m
  torch_noise_radius: 0.003    # m
process:
  voxel: 0.003                 # m
camera:
  range_min: 273               # K: a range for a part near room temperature (saturated pixels are not measurements)
  range_max: 1273              # K
