# The tall wall with Robot A's torch in the way: the torch body and wire
# feeder above the torch point are a 40 × 40 mm box 0.25 m high (the
# default is 30 × 30 mm, 0.12 m) that follows the deposition. It hides
# the bead being laid and what lies behind it from most views, and the
# camera arm must keep clear of it. The part and its ground truth are
# the tall wall's (the torch is not in the heat simulation). Keys not
# given keep their defaults (docs/config.md).
name: torch_wall
part:
  outer_length: 0.040
  outer_width: 0.030
  beads_per_layer: 1
  layers: 20
  substrate_length: 0.070
  substrate_width: 0.060
  substrate_thickness: 0.008
robot:
  torch_radius: 0.020
  torch_height: 0.25
planning:
  targets: 16
  sphere_views: 16
  fixed_search: 12
