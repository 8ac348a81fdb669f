# The default scenario: the paper's part (Sehr et al. §IV). Identical to the
# defaults compiled into fieldsense (a test checks it). Units: SI (m, s, W).
# Every key: docs/config.md.
name: paper_part
part:
  outer_length: 0.060          # m, footprint along x
  outer_width: 0.040           # m, footprint along y
  bead_width: 0.004            # m
  beads_per_layer: 3           # concentric loops, outermost first
  layer_height: 0.0015         # m
  layers: 12
  torch_speed: 0.010           # m/s
  dwell_between_layers: 0.0    # s
  power: 1500.0                # W (scan-path power column)
  substrate_length: 0.100      # m
  substrate_width: 0.080       # m
  substrate_thickness: 0.010   # m
  control_point_spacing: 0.002 # m, in-plane lattice spacing (≤ bead_width)
