name: fig_4_5
description: >
  Figs 4.4 and 4.5 at 900 rpm, kappa = 7e4 N/m, F_c0 = 49 N, arm parameter set 1: the
  cut surface of the LQG controller without and with integral action, and the settling
  of the sensor readings with the output-derivative tuning of table 4.1 (cost (4.6)),
  on the k = 18 design model and on the converged plant.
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
  specific_force: steel_1045  # K_c = 2000 N/mm^2; ASSUMPTION: not in the dissertation (density 7800: a steel); lobes also as b_lim = kappa_crit / K_c
sdm:
  substeps: 1            # the dissertation's k = 18 steps per revolution (method sdm, "as published")
  weights: [0.5, 0.5]    # (2.22)
design:                   # ch. 4: LQG per design speed (thinwall design)
  target_kappa: 7.0e4      # N/m, the dissertation's target for set 1
  speeds: [900]            # rpm: the speed of figs 4.4 and 4.5
  weights: {q_y: 1.0, q_x: 1.0e-6, r: 1.0e-2, w: 1.0, v: 1.0e-2}     # ASSUMPTION: the dissertation gives no stability-design weights
  kappa: {max: 2.0e6, min: 1.0e2, scan_points: 40, rtol: 1.0e-3}     # range search of the closed loop
  check_modes: 10          # spillover check (fig 4.3 circles)
  check_substeps: 4        # the converged plant: 4 sub-steps per element pass, same 18 samples
  settling:                # ch. 4.3, fig 4.5: output-derivative LQR with integral action, cost (4.6)
    speed: 900             # rpm
    W1: 6.0e5              # on y (m^2); table 4.1
    W2: 2.0e-2             # on dy/dt; table 4.1
    W3: 2.0e-3             # on d2y/dt2; table 4.1
    R: 1.0e-4              # on u (N^2); table 4.1
    R_d: 1.0e-4            # on du/dt; table 4.1
    q_i: 2.1e9             # on the integrator of y; table 4.1
    duration: 40.0         # s of response from rest (the dissertation: settled within 15 s)
    band: 0.02             # settled: every reading within 2 % of its peak
    target_s: 15.0         # beside table 4.1: R, R_d, W1-W3 tuned until the plant settles within the dissertation's
                           #   "less than 15 seconds" (controllers.lqg.tune_settling; table 4.1 kept as published above)
