# A small scenario for tests and quick looks: one bead per layer on a
# 30 × 20 mm ring, 6 layers, 2 active layers. Keys not given keep their
# defaults (docs/config.md).
name: small
part:
  outer_length: 0.030
  outer_width: 0.020
  beads_per_layer: 1
  layers: 6
  substrate_length: 0.050
  substrate_width: 0.040
  substrate_thickness: 0.006
model:
  active_layers: 2
planning:
  targets: 8
  sphere_views: 8
