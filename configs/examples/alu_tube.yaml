name: alu_tube
description: >
  A stiff part: an aluminium tube (modes 2.2-7.5 kHz), the kind of part a user brings, with
  the generated hex27 mesh and the dissertation's clamp, cutting law and arm set 1. Exact
  lobes without the arm and with the passive arm, 500-6000 rpm (bench/stiff.py times it
  against the soft tube of fig 4.1).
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
cutting:
  overlap: 1.0           # mu = 1 (worst case, ch. 2.4)
  specific_force: aluminium_7075
lobes:
  variants: [no_arm, passive_arm]
  methods: [exact]
  speed: {start: 500, stop: 6000, count: 111}   # rpm, every 50 rpm; ASSUMPTION: a turning range for a 80 mm bore
  kappa: {max: 4.0e6, min: 1.0e3, scan_points: 40, rtol: 1.0e-4}  # ASSUMPTION: kappa_crit is 0.5-2e6 N/m here
  crossings: first
