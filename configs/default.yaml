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
model:
  material:                    # steel, 316L-like
    density: 7900.0            # kg/m³
    specific_heat: 500.0       # J/(kg·K)
    conductivity: 20.0         # W/(m·K)
    emissivity: 0.7
    convection: 15.0           # W/(m²·K)
    ambient_temperature: 300.0 # K
    deposition_temperature: 1700.0  # K, prior mean of a new point
    substrate_temperature: 300.0    # K
  active_layers: 4
  dt: 0.15                     # s
  deposition_std: 50.0         # K
  process_noise: 50.0          # K²/s (provisional: docs/model.md)
  torch_noise: 0.0             # K²/s
  torch_noise_radius: 0.004    # m
  radiation: true
  cvode:
    relative_tolerance: 0.0001
    absolute_tolerance: 0.01   # K
    max_step: 0.0              # s, 0 = unlimited
    max_steps: 100000
filter:
  kind: sparse                 # sparse | dense
  pattern_rings: 2
  padding_rings: 2
  compensate: false
  prediction: maxdet           # maxdet | truncate
