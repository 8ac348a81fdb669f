# The tall wall with a rib: one bead per layer on a 40 × 30 mm ring and a
# straight bead across its pocket at x = 0, 20 layers (30 mm high). The rib
# splits the pocket into two 14 × 22 mm wells; its faces and the ring's
# inner faces facing it are seen only by views looking down into one well
# at a steep angle, and each such view shades the other well (self-
# occlusion). Keys not given keep their defaults (docs/config.md).
name: ribbed_wall
part:
  outer_length: 0.040
  outer_width: 0.030
  beads_per_layer: 1
  ribs: 1
  layers: 20
  substrate_length: 0.070
  substrate_width: 0.060
  substrate_thickness: 0.008
planning:
  targets: 16
  sphere_views: 16
  fixed_search: 12
