name: fig_5_9
description: >
  Fig 5.9: lobes of the tube with the passive arm of set 1 from the kappa-isolated,
  robust-control-oriented discretization of ch. 5 (k = 18), beside the ch. 2 discretization.
tube:
  inner_radius: 0.12     # m; table 3.1
  thickness: 0.006       # m; table 3.1
  length: 0.3191         # m; ASSUMPTION: fitted to table 3.2 (configs/paper/table_3_2.yaml)
material:
  density: 7800          # kg/m^3; table 3.1
  youngs_modulus: 2.1e8  # Pa; table 3.1, as printed
  poisson_ratio: 0.3
mesh: {axial: 4, circumferential: 18, radial: 1, element: hex8, first_element_deg: -90}
clamp: {jaws: 3, first_jaw_deg: -50, jaw_width_deg: 20, length_fraction: 0.25}  # ASSUMPTION (docs/assumptions.md)
modes: {compute: 10, keep: 7}
damping:
  ratio: 0.02            # ASSUMPTION: value not given in the dissertation
arm:                     # ASSUMPTION: parameter set 1 (not given); chosen so the passive arm helps slightly
  m2: 20.0               # kg, robot arm effective mass
  K3: 1.0e6              # N/m, robot stiffness
  C3: 447.2              # N s/m, 5 % of critical for m2 on K3
  m3: 0.5                # kg, actuator (piezo stack) equivalent mass
  K4: 5.0e6              # N/m, actuator stiffness
  C4: 158.1              # N s/m, 5 % of critical for m3 on K4
  K2: 5.0e3              # N/m, contact (roller) stiffness
  C2: 5.0                # N s/m, contact damping
  precompression: 1.0e-3 # m, alpha_1 (no effect on stability)
cutting:
  overlap: 1.0           # mu = 1 (worst case, ch. 2.4)
  static_force: 49.0     # N, F_c0 of fig 4.4 (no effect on stability)
sdm:
  substeps: 1            # the dissertation's k = 18 steps per revolution
  weights: [0.5, 0.5]    # (2.22)
lobes:
  variants: [passive_arm]
  methods: [sdm, isolated]
  speed: {start: 300, stop: 3000, count: 271}   # rpm; ASSUMPTION: no range is given
  kappa: {max: 6.0e5, min: 1.0e2, scan_points: 40, rtol: 1.0e-4}
robust:                   # ch. 5.3: mu-synthesis (D-K, constant scales) at 1450 rpm (thinwall robust)
  speed: 1450             # rpm, the dissertation's
  ranges:                 # N/m, the two ranges of fig 5.9
    - [1.0e5, 3.0e5]
    - [0.0, 4.0e4]
  iterations: 3           # D-K iterations (the lowest mu bound is kept)
  design_substeps: 2      # the design model resolved 2 steps per pass (the dissertation's k = 18 is 1): at 1 the [1e5, 3e5] controller fails on the converged plant
  published: true         # also the k = 18 design ("as published") of each range, on the exact plant, drawn beside it
  weights: {y: 0.01, lam: 0.001, force: 0.001, noise: 0.01, disturbance: 1.0}   # ASSUMPTION: the dissertation's 0.1 on lambda and F_a relative to y; the overall 0.01 and the sensor noise are ours (docs/assumptions.md)
  kappa: {max: 1.0e6, min: 1.0e2, scan_points: 40, rtol: 1.0e-3}   # the certifying kappa sweep
  check_substeps: 8       # the converged plant: 8 sub-steps per pass, same 18 samples (4 leaves the [1e5, 3e5] upper edge 4 % high against 8)
  reduce_tol: 1.0e-6      # Hankel tolerance of the controller reduction
  lqg_target: 7.0e4       # the LQG of ch. 4 (set 1 target) at the same speed, for comparison
