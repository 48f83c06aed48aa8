name: fig_7_10
description: >
  Ch. 7.1.2 and 7.2: the identified 6th-order, 2-input 2-output model of the MBC 500 magnetic
  bearing (7.12) with output integrators (7.13), taken to the delta domain (7.15), v = delta u
  and y with two derivatives penalised. Conventional Q = beta I sweep against W1 and W3
  (figs 7.10-7.12), observer-based step responses (figs 7.13, 7.14), and the Kalman filter
  tuned by W_p, W_dp, W_s1/W_s2, W_ds1/W_ds2 on estimation-error impulse responses
  (figs 7.15-7.18, (7.20)).
tune:
  model:
    domain: discrete
    dt: 1.0e-3             # s; ASSUMPTION: not given (fig 7.17's impulses 0.03 s apart suggest ms steps)
    A: [[0.8594, 0.09443, -1.406, -0.07994, -1.921, 0.6],
        [-0.05813, 0.9384, 0.03512, -1.493, 0.7622, 2.113],
        [-0.02181, 0.01143, 0.9344, 0.05907, 2.413, -0.8436],
        [0.004357, -0.007153, -0.05078, 0.9571, -1.061, -2.649],
        [0.003451, -0.003319, 0.02762, -0.02151, 0.6748, 0.1246],
        [-0.002228, 0.001817, -0.02862, -0.001072, 0.009399, 0.6878]]
    B: [[0.1723, 0.1725],
        [-0.1161, 0.125],
        [-0.00438, -0.006968],
        [-0.005223, -0.004001],
        [0.001426, 0.00692],
        [0.0, 0.0]]          # ASSUMPTION: the print has five rows for six states; the sixth is taken as zero
    C: [[0.2348, -0.2328, 0.3563, -0.3668, -0.4774, -0.2074],
        [0.2355, 0.2396, 0.3673, 0.3573, -0.2221, 0.4909]]
  integrator: true
  output_order: 2          # y, delta y, delta^2 y (7.16)
  input_order: 1           # v = delta u
  weights:                 # ASSUMPTION: base weights not given
    Q0: [1, 1, 1, 1, 1, 1, 1.0e7, 1.0e7]   # x_s, then the integrators
    R_inputs: [1.0]
    R_v: 1.0e-4
    W: [0, 0, 0]
  t_final: 0.15
  sweeps:
    - {name: fig_7_10_beta, parameter: Q0_identity, values: [0.01, 0.1, 1, 10, 100]}
    - {name: fig_7_11_W1, parameter: W, index: 0, values: [0, 1, 10, 100, 1000]}
    - {name: fig_7_12_W3, parameter: W, index: 2, values: [0, 1.0e-8, 1.0e-7, 1.0e-6, 1.0e-5]}
    - {name: fig_7_13_observer_W1, parameter: W, index: 0, values: [1, 100], observer: true}
    - {name: fig_7_14_observer_W2, parameter: W, index: 1, values: [0, 1.0e-3], observer: true}
  observer_initial_state: [0.01, -0.01, 0.005, 0.0, 0.0, 0.0]   # ASSUMPTION: unknown to the filter
  estimator:
    # w = [process noise, sensor 1, sensor 2]; ASSUMPTION: process noise enters as a force on input 1
    B1: [[0.1723, 0, 0], [-0.1161, 0, 0], [-0.00438, 0, 0], [-0.005223, 0, 0], [0.001426, 0, 0], [0.0, 0, 0]]
    D21: [[0, 1, 0], [0, 0, 1]]
    W: [1.0, 1.0, 1.0]               # W_p, W_s1, W_s2 (7.20)
    W_derivative: [0.0, 0.0, 0.0]    # W_dp, W_ds1, W_ds2
    state: 5                          # "state 6 of the magnetic bearing model"
    steps: 1300
  estimator_sweeps:
    - {name: fig_7_15_Wp, parameter: W, indices: [0], values: [1, 10, 100, 1000], impulses: [[0.0, 0]]}
    - {name: fig_7_16_Wdp, parameter: W_derivative, indices: [0], values: [0, 1.0e-6, 1.0e-5, 1.0e-4], impulses: [[0.0, 0]]}
    - {name: fig_7_17_Ws, parameter: W, indices: [1, 2], values: [1, 10, 100, 1000], impulses: [[0.97, 1], [1.0, 2]]}
    - {name: fig_7_18_Wds, parameter: W_derivative, indices: [1, 2], values: [0, 1.0e-6, 1.0e-5, 1.0e-4], impulses: [[0.97, 1], [1.0, 2]]}
