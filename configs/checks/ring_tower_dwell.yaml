# A part the shipped scenarios do not cover (docs/model.md, "What chose the
# defaults"): a small square tower of ten layers, a slow 900 W torch and a
# 3 s dwell between layers.
name: ring_tower_dwell
part:
  outer_length: 0.024
  outer_width: 0.024
  beads_per_layer: 1
  layers: 10
  torch_speed: 0.006
  power: 900
  dwell_between_layers: 3
  substrate_length: 0.040
  substrate_width: 0.040
  substrate_thickness: 0.010
model:
  active_layers: 3
planning:
  targets: 8
  sphere_views: 8
