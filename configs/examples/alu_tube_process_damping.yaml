name: alu_tube_process_damping
description: >
  The aluminium tube of alu_tube.yaml cut slowly: exact lobes without the arm and with the
  passive arm at 100-2000 rpm with process damping (cutting.process_damping), where the
  tool's flank rubbing the wavy surface damps chatter. Each lobe table is stored beside its
  regenerative-only twin (/lobes/<variant>_regenerative) and both are drawn; the summary
  gives the speed below which process damping matters.
tube:
  inner_radius: 0.04     # m; ASSUMPTION: a typical thin-walled aluminium sleeve (as alu_tube.yaml)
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
  specific_force: aluminium_7075   # K_c = 850 N/mm^2; ASSUMPTION: a handbook value (case/materials.py); process damping needs it (nu = C_i / (K_c V))
  process_damping:
    coefficient: 2.0e3   # C_i, N/m; ASSUMPTION: not a measured value (thinwall has no per-material default, docs/assumptions.md); chosen so that the flank damps the 2-7.5 kHz chatter of this tube noticeably below ~1000 rpm. Identify it for your tool and material.
    # radius: 0.04       # R, m: defaults to the contact circle, the tube's inner radius (the bore is cut); give it for a modal-file or tap-test part
lobes:
  variants: [no_arm, passive_arm]
  methods: [exact]
  speed: {start: 100, stop: 2000, count: 39}    # rpm, every 50 rpm; ASSUMPTION: the slow end of a turning range for a 80 mm bore (V = 0.4-8.4 m/s)
  kappa: {max: 4.0e6, min: 1.0e3, scan_points: 40, rtol: 1.0e-4}  # ASSUMPTION: as alu_tube.yaml (its kappa_crit is 0.5-2e6 N/m)
  crossings: first
  trace: none            # the grid only: below ~1850 rpm this tube's lobes are far narrower than the 50 rpm grid (about 135 per interval at 200 rpm), and a trace there follows every one of them (200-250 rpm alone: 254 s without process damping, 655 s with it)
