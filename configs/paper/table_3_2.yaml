name: table_3_2
description: >
  The dissertation's tube (table 3.1) on its 4 x 18 x 1 hex8 mesh with a three-jaw clamp
  (fig 3.2), 10 modes solved and 7 kept (table 3.2, fig 3.3), and the static 8 N check
  (table 3.3).
tube:
  inner_radius: 0.12     # m; table 3.1 inner diameter 24 cm
  thickness: 0.006       # m; table 3.1
  length: 0.3191         # m; ASSUMPTION (not given): `thinwall calibrate` fit to table 3.2 with E as printed
material:
  density: 7800          # kg/m^3; table 3.1
  youngs_modulus: 2.1e8  # Pa; table 3.1 prints 21 x 10^7 Pa, used as printed
  poisson_ratio: 0.3     # table 3.1
mesh:
  axial: 4
  circumferential: 18
  radial: 1
  element: hex8
  first_element_deg: -90 # ASSUMPTION: element 1 at the bottom (-y) so its radial force is along y (table 3.3)
clamp:
  jaws: 3
  first_jaw_deg: -50     # ASSUMPTION: jaws on elements 3, 9, 15; best shape match to table 3.3 (docs/assumptions.md)
  jaw_width_deg: 20      # one element of the paper's mesh
  length_fraction: 0.25  # one element row of the paper's mesh
modes:
  compute: 10            # table 3.2 lists 10
  keep: 7                # ch. 3.1
damping:
  ratio: 0.02            # ASSUMPTION: "a constant average number based on [AA99]", value not given
checks:
  static:
    force: 8.0           # N, radial, outward (the tool pushes the wall out)
    position: 1
    face: inner
    # table 3.3, global y displacement (m) of the outer first-row nodes: Abaqus and Matlab columns
    reference_fem_y: [-0.11994e-3, -0.077427e-3, -0.03435e-3, -0.015363e-3, -0.015202e-3,
                      -0.016235e-3, -0.0065674e-3, 0.012246e-3, 0.027958e-3, 0.02811e-3,
                      0.010492e-3, -0.014754e-3, -0.033446e-3, -0.038742e-3, -0.037447e-3,
                      -0.047233e-3, -0.079784e-3, -0.1188e-3]
    reference_modal_y: [-0.104559006823022e-3, -0.07739056618224e-3, -0.039539986810888e-3,
                        -0.017863661733957e-3, -0.016183133304872e-3, -0.017483483400488e-3,
                        -0.007970054196326e-3, 0.009956735907117e-3, 0.024461446567872e-3,
                        0.025916076103434e-3, 0.01209893377829e-3, -0.010866754881578e-3,
                        -0.030522495391546e-3, -0.036931936862647e-3, -0.034840860035384e-3,
                        -0.043065872979678e-3, -0.070614586528317e-3, -0.100011644131153e-3]
calibration:
  # table 3.2, omega^2 in rad^2/s^2
  target_omega2: [60435, 60435, 177627, 177627, 406833, 418586, 445321, 687745, 816184, 816185]
  fit: [length]
  length_bounds: [0.1, 1.0]
