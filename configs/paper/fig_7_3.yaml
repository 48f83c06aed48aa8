name: fig_7_3
description: >
  Ch. 7.1.1: the two-mass-spring benchmark (fig 7.1, (7.1)) with an output integrator,
  v = u'' and y with six derivatives penalised. Base LQI (Q = beta I, q_i, R, R1, R2), then
  the output-derivative weights W1, W2, W3, W5, W7 on top (figs 7.3-7.7), and the
  conventional Q = beta C'C against W on higher derivatives (fig 7.8).
tune:
  model:
    domain: continuous
    # m1 = m2 = K = 1 (ASSUMPTION: the dissertation gives no values); force on mass 1,
    # output the position of mass 2. Row 4 is K/m2 x1 - K/m2 x2 (the print's -K/m2 in
    # column 1 is a typo: a spring pulls mass 2 toward mass 1).
    A: [[0, 1, 0, 0], [-1, 0, 1, 0], [0, 0, 0, 1], [1, 0, -1, 0]]
    B: [[0], [1], [0], [0]]
    C: [[0, 0, 1, 0]]
  integrator: true
  output_order: 6          # y ... y^(6): the first with a v = u'' term is y^(6) (CA^3B != 0)
  input_order: 2           # v = u''
  weights:                 # ASSUMPTION: base LQI not given; oscillatory enough to show smoothing
    Q0: [0.01, 0.01, 0.01, 0.01, 1.0]   # beta = 0.01 on x, q_i = 1 on the integrator
    R_inputs: [0.01, 0.01]              # R on u, R1 on u'
    R_v: 0.01                           # R2 on u''
    W: [0, 0, 0, 0, 0, 0, 0]
  t_final: 40.0
  samples: 4001
  sweeps:
    - {name: fig_7_3_W1, parameter: W, index: 0, values: [0, 0.1, 1, 10]}
    - {name: fig_7_4_W2, parameter: W, index: 1, values: [0, 0.1, 1, 10, 100]}
    - {name: fig_7_5_W3, parameter: W, index: 2, values: [0, 0.01, 0.1, 1]}
    - {name: fig_7_6_W5, parameter: W, index: 4, values: [0, 0.001, 0.01, 0.1]}
    - {name: fig_7_7_W7, parameter: W, index: 6, values: [0, 0.001, 0.01, 0.1, 1]}
    # fig 7.8, the dissertation's comparison on one base Q0 = beta C'C (beta = 0.01, oscillatory):
    # raising beta (the conventional fix) against adding derivative weights on the same base
    - {name: fig_7_8_beta_CtC, parameter: Q0_output, values: [0.01, 1, 100], figure: fig_7_8,
       title: "fig 7.8: Q = beta C'C, beta raised"}
    - {name: fig_7_8_derivative_weights, parameter: W, index: 2, values: [0.1, 1], base_Q0_output: 0.01,
       figure: fig_7_8, title: "fig 7.8: Q = 0.01 C'C plus W3 (same base)"}
