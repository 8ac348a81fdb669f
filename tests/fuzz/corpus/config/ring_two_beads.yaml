# A part the shipped scenarios do not cover, for checking that the filter's
# defaults are consistent beyond the parts they were chosen on (docs/model.md,
# "What chose the defaults"): two beads per layer, a slow heavy torch.
name: ring_two_beads
part:
  outer_length: 0.040
  outer_width: 0.030
  beads_per_layer: 2
  layers: 6
  torch_speed: 0.008
  power: 1200
  substrate_length: 0.060
  substrate_width: 0.050
  substrate_thickness: 0.008
model:
  active_layers: 3
planning:
  targets: 8
  sphere_views: 8
