name: steel_tube
description: >
  A stiff chucked steel tube as a shop brings to a tap test (110 mm bore, 3 mm wall, 250 mm;
  modes 1.07-6.8 kHz, 11 of them in 900-4100 Hz, among them pairs with 1, 2 and 3 waves
  around and, 4 % above that band, a strong pair with 4), with configs/examples/alu_tube.yaml's
  mesh (6 element rows), clamp, cutting law and arm set 1. bench/taptest.py and
  tests/test_workpiece.py simulate its tap test (2 Hz lines over 900-4100 Hz) from its 24
  modes and compare what is identified with the 11 kept.
tube:
  inner_radius: 0.055    # m; ASSUMPTION: a typical thin-walled steel sleeve
  thickness: 0.003       # m; ASSUMPTION
  length: 0.25           # m; ASSUMPTION
material:
  density: 7850          # kg/m^3, steel
  youngs_modulus: 2.1e11 # Pa, steel
  poisson_ratio: 0.3
mesh: {axial: 6, circumferential: 18, radial: 1, element: hex27, first_element_deg: -90}
clamp: {jaws: 3, first_jaw_deg: -50, jaw_width_deg: 20, length_fraction: 0.25}  # ASSUMPTION: the fig 4.1 clamp
modes: {compute: 24, keep: 11}   # the 11 modes in 900-4100 Hz; the 24 for the FRFs a tap test would measure
damping:
  ratio: 0.02            # ASSUMPTION: as fig 4.1
arm:                     # ASSUMPTION: parameter set 1 of fig 4.1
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
  specific_force: steel_1045
lobes:
  variants: [no_arm]
  methods: [exact]
  speed: {start: 1000, stop: 6000, count: 51}   # rpm; ASSUMPTION
  kappa: {max: 4.0e7, min: 1.0e3, scan_points: 40, rtol: 1.0e-4}  # ASSUMPTION: kappa_crit is 1.3-2.1e6 N/m here
  crossings: first
