name: alu_boring_bar
description: >
  A flexible tool on a stiff part: the aluminium tube of configs/examples/alu_tube.yaml (wall modes
  2.2-7.5 kHz) cut by a boring bar whose first radial mode (700 Hz) is below the wall's. The
  chip follows the relative tool-wall displacement; the lobes drop towards the bar's own
  1-DOF lobes (minimum 2 k zeta (1 + zeta) = 2.04e5 N/m) where the rigid-tool lobes of
  alu_tube are 5-9e5 N/m.
tube:
  inner_radius: 0.04     # m; ASSUMPTION: a typical thin-walled aluminium sleeve
  thickness: 0.003       # m; ASSUMPTION
  length: 0.12           # m; ASSUMPTION
material:
  density: 2700          # kg/m^3, aluminium
  youngs_modulus: 7.0e10 # Pa, aluminium
  poisson_ratio: 0.33
mesh: {axial: 4, circumferential: 18, radial: 1, element: hex27, first_element_deg: -90}  # coarse on purpose (fast); its lobes are about 13 % high on this tube (docs/methods/fem.md): omit mesh for the converged choice (32 x 144 x 1)
clamp: {jaws: 3, first_jaw_deg: -50, jaw_width_deg: 20, length_fraction: 0.25}  # ASSUMPTION: the fig 4.1 clamp
modes: {compute: 10, keep: 7}
damping:
  ratio: 0.02            # ASSUMPTION: as fig 4.1
arm:                     # ASSUMPTION: parameter set 1 of fig 4.1 (a soft contact: it barely changes this stiff part)
  m2: 20.0
  K3: 1.0e6
  C3: 447.2
  m3: 0.5
  K4: 5.0e6
  C4: 158.1
  K2: 5.0e3
  C2: 5.0
tool:                    # ASSUMPTION: a steel boring bar of a 80 mm bore, L/D about 5 (a typical tool-tip FRF)
  modes:
    - {frequency_hz: 700.0, damping_ratio: 0.02, stiffness: 5.0e6}   # Hz, -, N/m (modal stiffness at the tip)
cutting:
  overlap: 1.0           # mu = 1 (worst case, ch. 2.4)
  specific_force: aluminium_7075
lobes:
  variants: [no_arm]
  methods: [exact]
  speed: {start: 500, stop: 6000, count: 56}    # rpm, every 100 rpm; ASSUMPTION: a turning range for a 80 mm bore
  kappa: {max: 4.0e6, min: 1.0e3, scan_points: 40, rtol: 1.0e-4}  # ASSUMPTION: as alu_tube
  crossings: first
