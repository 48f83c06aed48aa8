name: modal_tube
description: >
  A part from a modal file (workpiece.source: modal): the fig 4.1 tube's 10 modes, damping
  and tool/arm radial rows at the 18 contact positions, as any FE code could write them
  (configs/examples/parts/paper_tube.csv, exported by `thinwall export --modal`). Its exact lobes equal
  fig 4.1's (tests/test_workpiece.py); replace the file by your own part's.
workpiece:
  source: modal
  file: parts/paper_tube.csv   # relative to this file; the format is docs/result-file.md "Modal file"
modes: {keep: 7}               # the first 7 of the file's 10 modes (modes.compute: all of the file)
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
