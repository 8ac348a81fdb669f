# The default scenario: the paper's part (Sehr et al. §IV). Identical to the
# defaults compiled into fieldsense (a test checks it). Units: SI (m, s, W).
# Every key: docs/config.md.
name: paper_part
part:
  outer_length: 0.060          # m, footprint along x
  outer_width: 0.040           # m, footprint along y
  bead_width: 0.004            # m
  beads_per_layer: 3           # concentric loops, outermost first
  ribs: 0                      # straight beads across the pocket along y (configs/ribbed_wall.yaml)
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
    substrate_temperature: 300.0    # K, the plate at t = 0
  active_layers: 4
  dt: 0.15                     # s
  deposition_std: 50.0         # K
  deposition_temperature_std: 300.0  # K, the deposition temperature estimated from the captures (0: known)
  process_noise: 1300.0        # K²/s (calibrated: docs/model.md)
  torch_noise: 820000.0        # K²/s, extra at the torch (calibrated)
  torch_noise_radius: 0.0015   # m (calibrated)
  substrate_spacing: 0.004     # m, the substrate plate's lattice in the model
  heat_input_efficiency: 0.0   # torch power into the model (0: none); the prior mean of its estimate
  heat_input_efficiency_std: 0.2  # its prior standard deviation (0: known, not estimated)
  heat_input_radius: 0.003     # m
  radiation: true
  entering: bead               # bead | deposition: when a point enters the state
  adaptive: true               # learn the noise scales and the measurement variance from the innovations
  adaptive_forgetting: 0.9
  adaptive_max_change: 2.0
  adaptive_measurement: true
  adaptive_measurement_variance: 0.0  # K²
  adaptive_gate: 8.0           # σ: readings beyond it are not learned from (0: none)
  robust_dof: 0.0              # > 0: per-measurement variances by variational Bayes with this many dof (0: off)
  cvode:
    relative_tolerance: 0.0001
    absolute_tolerance: 0.01   # K
    max_step: 0.0              # s, 0 = unlimited
    max_steps: 100000
filter:
  kind: sparse                 # sparse | dense
  pattern_rings: 3
  padding_rings: 2
  compensate: false
  prediction: maxdet           # maxdet | truncate
process:                       # the ground truth: fieldsense simulate (docs/ground_truth.md)
  voxel: 0.001                 # m, in-plane cell edge over the part
  voxel_z: 0.0                 # m, 0 = half the layer height
  growth: 1.5                  # cell growth toward the plate's edges and bottom
  material:                    # 316L-like, temperature dependent
    density: 7900.0
    conductivity_T: [300, 500, 800, 1200, 1658, 1723]   # K
    conductivity: [14, 17, 21, 26, 30, 30]              # W/(m·K)
    specific_heat_T: [300, 600, 900, 1200, 1658, 1723]  # K
    specific_heat: [470, 540, 590, 630, 670, 770]       # J/(kg·K)
    solidus: 1658.0            # K
    liquidus: 1723.0           # K
    latent_heat: 270000.0      # J/kg
    emissivity: 0.7
    convection: 15.0           # W/(m²·K)
    ambient_temperature: 300.0 # K
  source:                      # Goldak double ellipsoid; power from the tool path
    efficiency: 0.8
    a_front: 0.002             # m
    a_rear: 0.004              # m
    b: 0.002                   # m
    c: 0.0015                  # m
    f_front: 0.6
    f_rear: 1.4
  initial_temperature: 300.0   # K
  birth_temperature: 300.0     # K
  bottom: convective           # convective | fixed
  bottom_convection: 15.0      # W/(m²·K)
  bottom_temperature: 300.0    # K
  output_interval: 0.6         # s
  birth_interval: 0.1          # s
  max_step: 0.0                # s, 0 = automatic
  cool_down: 0.0               # s
  relative_tolerance: 0.0001
  absolute_tolerance: 0.01     # K
run:
  policy: max_information      # fixed | random | max_value | max_uncertainty | max_information | information_rate
  seed: 1
  end_time: 0.0                # s, 0 = when the tool path ends
  checkpoint_every: 10         # captures between checkpoints (fieldsense run --resume); 0 = none
  static_views: []             # static cameras besides the robot's, at these hemisphere views (as planning.fixed_view)
robot:                         # Robot B, the UR5 carrying the IR camera
  model: ur5                   # ur5 | ur5e | ur10
  base: [0.45, 0.0, 0.0]       # m, in the world (the part is centred on the origin)
  base_yaw_deg: 180.0
  camera_offset: 0.05          # m along the flange z axis
  settle_time: 0.5             # s
  joint_speed: 1.05            # rad/s
  joint_accel: 1.4             # rad/s²
  keep_out_margin: 0.03        # m
  torch_height: 0.12           # m, Robot A's torch (an occluder)
  torch_radius: 0.015          # m
camera:                        # emulated Optris-like IR camera, 382 × 288 px, 53° × 38°
  netd: 0.08                   # K
  offset_band: 2.0             # K
  range_min: 423.0             # K
  range_max: 2173.0            # K
  pixel_match_depth: 0.005     # m: a pixel reads a point only when its ray hits within this depth of it (0: off)
sensing:
  visibility: raycast          # raycast | paper
  max_incidence_deg: 75.0
  surface_tolerance: 0.0015    # m
  gbar: 0.1
  sigma: 2.0                   # K
planning:
  standoff: 0.3                # m
  targets: 24
  sphere_views: 24
  fixed_search: 24             # fixed: the hemisphere views it chooses among (compare's fixed_best runs each)
  fixed_view: -1               # fixed: which of them, from 0; -1 = the first reachable
  lookahead: 1                 # information policies: 2 = score a view by the best two-view plan it starts
  lookahead_views: 8           # lookahead 2: the first views tried (the best by the one-step score)
  predict_to_arrival: true     # score views on the belief predicted to the arrival time
ground_truth:
  file: ""                     # empty: simulate and cache
  cache_dir: ""                 # empty: $XDG_CACHE_HOME/fieldsense, else ~/.cache/fieldsense
