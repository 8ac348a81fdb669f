# A part the shipped scenarios do not cover (docs/model.md, "What chose the
# defaults"): a long narrow single-bead ring, a fast 2 kW torch, two
# estimated layers.
name: ring_narrow_fast
part:
  outer_length: 0.050
  outer_width: 0.012
  beads_per_layer: 1
  layers: 8
  torch_speed: 0.015
  power: 2000
  substrate_length: 0.070
  substrate_width: 0.030
  substrate_thickness: 0.006
model:
  active_layers: 2
planning:
  targets: 8
  sphere_views: 8
