name: pass_alu_tube
description: >
  A boring pass along the aluminium tube of alu_tube.yaml: the tool moves from 5 mm to
  100 mm from the free end in 20 stations, the bore machined 0.5 mm deeper behind it, the
  arm following the tool. The exact lobes at every station of the in-process part, the best
  single speed and the speed programme along the whole pass, where the arm is needed for the
  planned width of cut, and the form the pass leaves.
tube:
  inner_radius: 0.04     # m; ASSUMPTION: as alu_tube.yaml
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
  specific_force: aluminium_7075
  static_force: 380.0    # N; ASSUMPTION: K_c b h0 = 8.5e8 N/m^2 x 0.9 mm (pass.width) x 0.5 mm (pass.depth)
lobes:
  variants: [no_arm, passive_arm]
  methods: [exact]
  speed: {start: 500, stop: 6000, count: 111}   # rpm, every 50 rpm; ASSUMPTION: as alu_tube.yaml
  kappa: {max: 4.0e6, min: 1.0e3, scan_points: 40, rtol: 1.0e-4}
  crossings: first
  trace: none            # the pass map is on the speed grid: every depth it reports is a certified grid value
pass:
  start: 0.005           # m from the free end; ASSUMPTION: the pass starts at the free end
  stop: 0.100            # m from the free end; the jaws hold the last 30 mm
  count: 20
  depth: 0.0005          # m, radial depth removed (the chip thickness); ASSUMPTION: a 0.5 mm pass
  width: 0.0009          # m, planned width of cut b; ASSUMPTION: where it needs the arm is printed
  arm: follow
  gain: 0.1              # change speed only where a segment gains more than 10 %
