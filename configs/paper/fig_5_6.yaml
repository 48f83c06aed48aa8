name: fig_5_6
description: >
  The 1-DOF cutting model of ch. 5.2 (fig 5.3, (5.19)): exact stability lobes from the closed
  form and from the Nyquist construction (figs 5.5, 5.6), and the semi-discretized lobes of the
  ch. 2 and the kappa-isolated ch. 5 discretizations for several k (fig 5.8).
sdof:
  mass: 1.0              # kg; ASSUMPTION (not given): a 50 Hz workpiece mode
  stiffness: 1.0e5       # N/m; ASSUMPTION (not given)
  damping_ratio: 0.02    # ASSUMPTION (not given): the tube's modal damping ratio
  steps: [18, 36, 72, 144]
  nyquist_rpm: 400       # fig 5.5
cutting:
  overlap: 1.0           # mu = 1, as in the dissertation
lobes:
  speed:
    start: 300           # rpm; ASSUMPTION: the dissertation's figures give no speed range
    stop: 3000
    count: 136
  kappa:
    max: 2.0e6           # N/m; every 1-DOF lobe below 3000 rpm is under 1e6
    min: 1.0e2
    scan_points: 60
    rtol: 1.0e-6
  crossings: first       # figs 5.6 and 5.8 show the lobe (first loss of stability); the default "edges"
                         # would also certify the stable set up to kappa.max (the exact table: 207 s instead of 25 s)
