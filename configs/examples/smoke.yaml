name: smoke_lobes
description: >
  CI smoke case: the fig 4.1 tube on a small speed grid, both variants and all three methods.
tube:
  inner_radius: 0.12     # m; table 3.1
  thickness: 0.006       # m; table 3.1
  length: 0.3191         # m; ASSUMPTION: fitted to table 3.2 (configs/paper/table_3_2.yaml)
material:
  density: 7800          # kg/m^3; table 3.1
  youngs_modulus: 2.1e8  # Pa; table 3.1, as printed
  poisson_ratio: 0.3
mesh: {axial: 4, circumferential: 18, radial: 1, element: hex8, first_element_deg: -90}  # the paper mesh, for speed: far from converged (the run warns)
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
  substeps: 1            # the dissertation's k = 18 steps per revolution
  weights: [0.5, 0.5]    # (2.22)
lobes:
  variants: [no_arm, passive_arm]
  methods: [exact, sdm, isolated]
  speed: {start: 800, stop: 1600, count: 3}   # rpm; ASSUMPTION: no range is given
  kappa: {max: 6.0e5, min: 1.0e2, scan_points: 40, rtol: 1.0e-4}
