name: fig_4_2
description: >
  Fig 4.2 (uncontrolled curves): the tube without an arm and with the passive robot arm of
  parameter set 2 (less damped, stiffer contact): the arm helps at some speeds and hurts at
  others, and at some speeds the switching contact is unstable with no cutting at all.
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
arm:                     # ASSUMPTION: parameter set 2 (not given); less damped, stiffer contact
  m2: 20.0               # kg, robot arm effective mass
  K3: 1.0e6              # N/m, robot stiffness
  C3: 89.44              # N s/m, 1 % of critical for m2 on K3
  m3: 0.5                # kg, actuator (piezo stack) equivalent mass
  K4: 5.0e6              # N/m, actuator stiffness
  C4: 31.62              # N s/m, 1 % of critical for m3 on K4
  K2: 3.0e4              # N/m, contact (roller) stiffness
  C2: 1.0                # N s/m, contact damping
  precompression: 1.0e-3 # m, alpha_1 (no effect on stability)
cutting:
  overlap: 1.0           # mu = 1 (worst case, ch. 2.4)
  static_force: 49.0     # N, F_c0 of fig 4.4 (no effect on stability)
sdm:
  substeps: 1            # the dissertation's k = 18 steps per revolution (method sdm, "as published")
  weights: [0.5, 0.5]    # (2.22)
lobes:
  variants: [no_arm, passive_arm]
  methods: [exact, sdm]   # exact Floquet (the model's answer) and the ch. 2 k = 18 "as published"
  speed: {start: 300, stop: 3000, count: 91}    # rpm, every 30 rpm; ASSUMPTION: no range is given
  kappa: {max: 6.0e5, min: 1.0e2, scan_points: 40, rtol: 1.0e-4}   # ASSUMPTION: every kappa_crit (exact and k = 18) is below 4e5 N/m here; crossings are reported up to max
pbh:                       # ch. 4.1: stabilisability of the lifted model through the actuator (thinwall pbh)
  speed: {start: 300, stop: 3000, count: 28}     # rpm, every 100 rpm; ASSUMPTION: the dissertation gives no grid
  kappa: {start: 1.0e4, stop: 6.0e5, count: 25}  # N/m, geometric; covers both design targets (7e4, 2e5)
  substeps: 1              # sensor read once per element pass (k = 18), as the dissertation's controller
design:                   # ch. 4: LQG per design speed (thinwall design)
  target_kappa: 2.0e5      # N/m, the dissertation's target for set 2
  speeds: [300, 600, 900, 1200, 1500, 1800, 2100, 2400, 2700, 3000]   # rpm; ASSUMPTION: not listed in the dissertation
  weights: {q_y: 1.0, q_x: 1.0e-6, r: 1.0e-2, w: 1.0, v: 1.0e-2}     # ASSUMPTION: the dissertation gives no stability-design weights
  kappa: {max: 2.0e6, min: 1.0e2, scan_points: 40, rtol: 1.0e-3}
  check_modes: 10
  check_substeps: 4
