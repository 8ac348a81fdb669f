# A tall thin-walled part: one bead per layer on a 40 × 30 mm ring, 20
# layers (30 mm high). Most of its surface is the walls' outer and inner
# faces, which face sideways: a camera above sees the top layer's upper
# face, one at the side one or two outer faces; no single view sees them
# all. Keys not given keep their defaults (docs/config.md).
name: tall_wall
part:
  outer_length: 0.040
  outer_width: 0.030
  beads_per_layer: 1
  layers: 20
  substrate_length: 0.070
  substrate_width: 0.060
  substrate_thickness: 0.008
planning:
  targets: 16
  sphere_views: 16
  fixed_search: 12
