name: fig_4_3_limit
description: >
  The controlled lobe diagram of fig 4.3's tube and arm (set 1), beyond the dissertation: at
  every speed of the lobe grid the highest target kappa_t whose LQG (the fig 4.3 weights,
  and two other control weights r for the envelope) keeps the cut stable on all of
  [0, kappa_t] on the exact closed loop of the plant, so that it can be switched on before
  the tool touches the part; drawn over the uncontrolled exact lobes without and with the
  passive arm.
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
  specific_force: steel_1045  # K_c = 2000 N/mm^2; ASSUMPTION: not in the dissertation (density 7800: a steel); limits also as b_lim = kappa / K_c
lobes:
  variants: [no_arm, passive_arm]
  methods: [exact]       # the uncontrolled curves under the controlled one
  speed: {start: 300, stop: 3000, count: 91}    # rpm, every 30 rpm, fig 4.3's grid
  kappa: {max: 6.0e5, min: 1.0e2, scan_points: 40, rtol: 1.0e-4}
design:
  target_kappa: max        # per speed the deepest cut E such that the LQG designed for some target holds
                           #   all of [0, E] on the exact closed loop (safe to switch on before the cut)
  limit_r: [1.0e-4, 1.0e-6]   # ASSUMPTION: the envelope over r = 1e-2 (weights.r), 1e-4, 1e-6 (docs/assumptions.md:
                           #   at r >= 1e-2 the LQR is at its expensive-control limit, the gain within 0.13 % of
                           #   r = 1e4's at 1000 rpm; smaller r is where the design changes)
  limit_substeps: [4]      # and r = 1e-2 on the design model resolved 4 steps per pass (the k = 18 model is
                           #   stable at the targets at low speed, so its LQG does nothing there: 300 rpm
                           #   2.03e4 N/m on m = 1, 6.8e4 on m = 4; docs/methods/lqg.md)
  limit_rtol: 0.01         # the bracket on each limit: 1 %
  weights: {q_y: 1.0, q_x: 1.0e-6, r: 1.0e-2, w: 1.0, v: 1.0e-2}     # fig 4.3's (ASSUMPTION there)
  kappa: {max: 2.0e6, min: 1.0e2, scan_points: 40, rtol: 1.0e-3}     # the closed loop's certified search
