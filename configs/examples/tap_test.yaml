name: tap_test
description: >
  A part known only by a tap test (workpiece.source: frf): UFF type-58 receptances from a
  hammer at tool positions 1, 4 and 7 to the 18 tool and 18 arm positions (0, 60 and 120
  degrees see this tube's pairs; they would miss one mode of any pair with 3 or 6 waves
  around: docs/your-own-part.md advises 1, 5, 8)
  (configs/examples/parts/paper_tube_tap.uff; simulated from the fig 4.1 tube's first 7 FE modes with
  2 % noise by docs/scripts/synthetic_tap_test.py, so the identified model can be checked).
  Modes identified by LSCF (sdypy-EMA) and a least-squares refinement, then lobes as fig 4.1.
workpiece:
  source: frf
  file: parts/paper_tube_tap.uff   # relative to this file
  band: [30.0, 140.0]              # Hz: the identification band (the FRFs' lines cover it)
  tool_nodes: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18]   # UFF node of tool position i
  arm_nodes: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 117, 118]
  max_order: 40                    # highest LSCF order of the stabilisation chart
modes: {keep: 6}           # every identified mode (the 99 Hz FE mode has radial rows below 1 %: invisible, and irrelevant to the cut)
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
  variants: [no_arm, passive_arm]
  methods: [exact]
  speed: {start: 300, stop: 3000, count: 91}    # rpm, as fig 4.1
  kappa: {max: 6.0e5, min: 1.0e2, scan_points: 40, rtol: 1.0e-4}
  crossings: first
