name: ringed_tube
description: >
  A part the generated tube cannot make, from a mesh file (workpiece.source: mesh): the
  aluminium sleeve of configs/examples/alu_tube.yaml (bore 80 mm, wall 3 mm, length 120 mm) with an
  outer stiffening ring (to radius 50 mm, 10 mm wide, 50-60 mm from the chuck end), meshed in
  quadratic tetrahedra with the gmsh Python API (docs/scripts/ringed_tube_mesh.py, 6 mm
  elements, 41 472 DOF). Clamp, contact path, damping, arm and cutting law as alu_tube.
workpiece:
  source: mesh
  file: parts/ringed_tube.msh   # relative to this file; made by docs/scripts/ringed_tube_mesh.py 0.006
  units: m
  axis: z                        # the chuck end is the mesh's lowest z, the free end its highest
material:
  density: 2700          # kg/m^3, aluminium
  youngs_modulus: 7.0e10 # Pa, aluminium
  poisson_ratio: 0.33
clamp: {jaws: 3, first_jaw_deg: -50, jaw_width_deg: 20, length_fraction: 0.25}  # ASSUMPTION: the fig 4.1 clamp, relative to the mesh's axial extent
contact: {positions: 18, first_deg: -90}   # distance_from_free_end: default 1/8 of the axial extent (15 mm)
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
lobes:
  variants: [no_arm, passive_arm]
  methods: [exact]
  speed: {start: 500, stop: 6000, count: 56}    # rpm, every 100 rpm; ASSUMPTION: as alu_tube at half the density
  kappa: {max: 4.0e6, min: 1.0e3, scan_points: 40, rtol: 1.0e-4}  # ASSUMPTION: as alu_tube
  crossings: first
