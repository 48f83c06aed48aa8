"""Output-derivative LQR and its Kalman dual (ch. 6, 7) against python-control and theory."""
import control
import numpy as np
import pytest
import yaml
from scipy.linalg import expm

from thinwall_cli.controllers.tuning import (
    continuous_lqr,
    delta_from_z,
    delta_lqr,
    dual_estimator,
    extend,
    output_derivative_lqr,
    with_integrator,
)
from thinwall_cli.part.files import parse_case
from thinwall_cli.studies.tune import tune_tree

from .conftest import CONFIGS

A2 = np.array([[0, 1, 0, 0], [-1, 0, 1, 0], [0, 0, 0, 1], [1, 0, -1, 0.0]])
B2 = np.array([[0], [1], [0], [0.0]])
C2 = np.array([[0, 0, 1, 0.0]])


def test_extended_output_map_matches_repeated_differentiation():
    """C̃X̃ + D̃v is ρ^j y of the plant driven by u, u̇ and v = ü (7.4): CB = CAB = CA²B = 0."""
    m = extend(A2, B2, C2, output_order=6, input_order=2)
    assert np.allclose(m.D[:6], 0) and m.D[6, 0] == pytest.approx((C2 @ np.linalg.matrix_power(A2, 3) @ B2)[0, 0])
    with pytest.raises(ValueError, match="input_order"):
        extend(A2, B2, C2, output_order=6, input_order=1)  # y^(6) would need u'' beyond v = u'


def test_zero_W_is_standard_lqr_continuous():
    Aa, Ba, Ca, _ = with_integrator(A2, B2, C2)
    Q0 = np.diag([1, 2, 3, 4, 5.0])
    g = output_derivative_lqr(Aa, Ba, Ca, Q0, [0.5, 0.2], 0.1, np.zeros(7), 6, 2)
    Qt = np.diag([1, 2, 3, 4, 5, 0.5, 0.2])
    sys = control.ss(g.model.A, g.model.B, np.eye(7), 0)
    K, _, _ = control.lqr(sys, Qt, 0.1 * np.eye(1))
    assert np.allclose(g.K, K, rtol=1e-8, atol=1e-10)


def test_zero_W_is_standard_lqr_delta():
    """Delta domain, W = 0: the gain of python-control's dlqr on the z-domain equivalent."""
    Az = np.array(yaml.safe_load((CONFIGS / "paper" / "fig_7_10.yaml").read_text())["tune"]["model"]["A"])
    Bz = np.array(yaml.safe_load((CONFIGS / "paper" / "fig_7_10.yaml").read_text())["tune"]["model"]["B"])
    Cz = np.array(yaml.safe_load((CONFIGS / "paper" / "fig_7_10.yaml").read_text())["tune"]["model"]["C"])
    dt = 1e-3
    A, B = delta_from_z(Az, Bz, dt)
    g = output_derivative_lqr(A, B, Cz, np.eye(6), [2.0], 0.5, np.zeros(3), 2, 1, dt)
    m = g.model
    Qt = np.diag([1.0] * 6 + [2.0, 2.0])
    K, _, _ = control.dlqr(np.eye(8) + dt * m.A, dt * m.B, dt * Qt, dt * 0.5 * np.eye(2))
    assert np.allclose(g.K, K, rtol=1e-8, atol=1e-10 * np.abs(K).max())


def test_change_of_variables_equals_cross_term_lqr():
    """(6.18–6.23) against the direct LQR with Q = Q̃ + C̃ᵀWC̃, R = R_p + D̃ᵀWD̃, N = C̃ᵀWD̃."""
    Aa, Ba, Ca, _ = with_integrator(A2, B2, C2)
    W = np.array([1.0, 0.3, 0.2, 0.1, 0.05, 0.02, 0.01])
    g = output_derivative_lqr(Aa, Ba, Ca, np.eye(5), [0.5, 0.2], 0.1, W, 6, 2)
    m, Wm = g.model, np.diag(W)
    Q = np.diag([1, 1, 1, 1, 1, 0.5, 0.2]) + m.C.T @ Wm @ m.C
    R = 0.1 + m.D.T @ Wm @ m.D
    N = m.C.T @ Wm @ m.D
    K, _ = continuous_lqr(m.A, m.B, Q, R, N)
    assert np.allclose(g.K, K, rtol=1e-8, atol=1e-10)


def delta_riccati_residual(A, B, Q, R, P, dt):
    BtPB = R + dt * B.T @ P @ B
    G = P @ B + dt * A.T @ P @ B
    return Q + A.T @ P + P @ A + dt * A.T @ P @ A - G @ np.linalg.solve(BtPB, G.T)


def test_delta_riccati_mapping_solves_the_delta_equation():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(4, 4))
    B = rng.normal(size=(4, 2))
    Q, R = np.eye(4), np.eye(2)
    for dt in (1e-1, 1e-3):
        K, P = delta_lqr(A, B, Q, R, dt)
        res = delta_riccati_residual(A, B, Q, R, P, dt)
        assert np.abs(res).max() < 1e-8 * np.abs(P).max()
        # the delta design and its z-domain equivalent have the same closed-loop poles
        Az, Bz = np.eye(4) + dt * A, dt * B
        Kz, _, _ = control.dlqr(Az, Bz, dt * Q, dt * R)
        assert np.allclose(np.sort_complex(np.linalg.eigvals(np.eye(4) + dt * (A - B @ K))),
                           np.sort_complex(np.linalg.eigvals(Az - Bz @ Kz)))


def test_delta_design_converges_to_continuous_design():
    """Exact ZOH discretisation of the two-mass plant, mapped to δ by (7.15), tuned with the same
    output-derivative weights: the gain tends to the continuous one as Δ → 0."""
    Aa, Ba, Ca, _ = with_integrator(A2, B2, C2)
    errs = []
    # with sampling C_δB_δ ≠ 0, so keep ỹ to ρ²y (v = ρ²u covers every term in both domains)
    ref = output_derivative_lqr(Aa, Ba, Ca, np.eye(5), [1.0, 1.0], 1.0, [1, 0.1, 0.01], 2, 2)
    for dt in (1e-1, 1e-2, 1e-3):
        M = expm(np.block([[Aa, Ba], [np.zeros((1, 6))]]) * dt)
        Ad, Bd = delta_from_z(M[:5, :5], M[:5, 5:], dt)
        g = output_derivative_lqr(Ad, Bd, Ca, np.eye(5), [1.0, 1.0], 1.0, [1, 0.1, 0.01], 2, 2, dt)
        errs.append(np.abs(g.K - ref.K).max() / np.abs(ref.K).max())
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-2


def test_dual_estimator_equals_dlqe():
    data = yaml.safe_load((CONFIGS / "paper" / "fig_7_10.yaml").read_text())["tune"]
    A, C = np.array(data["model"]["A"]), np.array(data["model"]["C"])
    B1, D21 = np.array(data["estimator"]["B1"]), np.array(data["estimator"]["D21"])
    for W in ([1.0, 1.0, 1.0], [10.0, 0.5, 2.0]):
        e = dual_estimator(A, B1, C, D21, W)
        L, P, _ = control.dlqe(A, B1[:, :1], C, np.diag(W[:1]), np.diag(W[1:]))
        assert np.allclose(e.F, L, rtol=1e-8, atol=1e-12)
        assert np.allclose(e.M, P @ C.T @ np.linalg.inv(C @ P @ C.T + np.diag(W[1:])), rtol=1e-8)
    # the derivative-weighted estimator adds one weighting-filter state per noise channel
    ed = dual_estimator(A, B1, C, D21, [1.0, 1.0, 1.0], [1e-5, 1e-5, 1e-5], dt=1e-3)
    assert ed.A.shape == (9, 9) and np.all(np.abs(np.linalg.eigvals(ed.A - ed.F @ ed.C2)) < 1)


def decreasing(x, slack=0.01):
    """A downward trend over the sweep: lower at the end, and no step up by more than
    ``slack`` of the metric's range (several sweeps saturate at their largest weights)."""
    x = np.asarray(x, dtype=float)
    return bool(x[-1] < x[0] and np.all(np.diff(x) <= slack * (x.max() - x.min())))


def increasing(x, slack=0.01):
    return decreasing(-np.asarray(x, dtype=float), slack)


def test_two_mass_trends():
    tree = tune_tree(parse_case((CONFIGS / "paper" / "fig_7_3.yaml").read_text()).tune)
    s = {k.rsplit("/", 1)[1]: v for k, v in tree.items() if "/sweeps/" in k}
    assert decreasing(s["fig_7_3_W1"]["overshoot"])  # W1 up → overshoot down
    assert increasing(s["fig_7_4_W2"]["rise_time"])  # W2 up → rise time up
    assert decreasing(s["fig_7_5_W3"]["ripple"])  # W3 up → less ripple
    assert decreasing(s["fig_7_6_W5"]["ripple"])  # W5 too, at lower values
    w7 = s["fig_7_7_W7"]
    assert w7["ripple"][3] < w7["ripple"][0] and increasing(w7["rise_time"])
    # fig 7.8 on one base (Q = 0.01 CᵀC): W3 = 1 smooths more than raising β to 1, nearly as
    # fast, and far faster than β = 100
    beta, w3 = s["fig_7_8_beta_CtC"], s["fig_7_8_derivative_weights"]
    assert w3["ripple"][-1] < beta["ripple"][1] and w3["rise_time"][-1] < 1.1 * beta["rise_time"][1]
    assert beta["rise_time"][2] > 5 * w3["rise_time"][-1]
    assert w3["K"].shape == (2, 1, 7)  # each sweep value's gain is stored


def magnetic_bearing(sixth_row=None, dt=None):
    data = yaml.safe_load((CONFIGS / "paper" / "fig_7_10.yaml").read_text())
    t = data["tune"]
    if sixth_row is not None:
        t["model"]["B"][5] = sixth_row
        t["estimator"]["B1"][5][0] = sixth_row[0]
    if dt is not None:
        t["model"]["dt"] = dt
        t["t_final"] = max(t["t_final"], 150 * dt)
        t["estimator"]["steps"] = int(1.3 / dt)
    return {k.rsplit("/", 1)[1]: v for k, v in tune_tree(parse_case(yaml.safe_dump(data)).tune).items()
            if "sweeps/" in k}


@pytest.mark.parametrize("sixth_row,dt", [(None, None), ([0.001426, -0.00692], None), (None, 5e-4), (None, 2e-3)])
def test_magnetic_bearing_trends_do_not_hinge_on_missing_row_or_dt(sixth_row, dt):
    s = magnetic_bearing(sixth_row, dt)
    # one reference stepped at a time: with our sixth row of B_d no undershoot at all (the "dip"
    # came from stepping both references); with the alternative row a 24 % dip remains
    if sixth_row is None and dt is None:
        assert all(np.all(s[k]["undershoot"] == 0) for k in ("fig_7_10_beta", "fig_7_11_W1", "fig_7_12_W3"))
    w1 = s["fig_7_11_W1"]
    assert np.all(np.diff(w1["undershoot"]) <= 1e-12) and increasing(w1["rise_time"])  # W1: less dip, slower
    assert increasing(s["fig_7_12_W3"]["overshoot"])  # W3 up → more overshoot: the claimed smoothing fails here
    assert decreasing(s["fig_7_15_Wp"]["settling_time"])  # W_p up → faster decay
    wdp = s["fig_7_16_Wdp"]
    assert increasing(wdp["duration"]) and decreasing(wdp["max_slope"])  # W_dp up → slower, smoother
    assert decreasing(s["fig_7_17_Ws"]["peak"])  # W_s up → smaller error peak
    wds = s["fig_7_18_Wds"]
    assert increasing(wds["duration"]) and decreasing(wds["max_slope"])  # W_ds up → slower, smoother


def test_resonator_internal_model_rejects_its_frequency():
    """With a resonator at ω the closed loop tracks r = sin ωt with no steady-state error."""
    from thinwall_cli.controllers.tuning import with_resonator
    from thinwall_cli.methods.linalg import block_exponential

    w = 0.5
    Aa, Ba, Ca, Br = with_resonator(A2, B2, C2, w)
    assert np.allclose(np.sort(np.abs(np.linalg.eigvals(Aa[4:, 4:]).imag)), [w, w])
    g = output_derivative_lqr(Aa, Ba, Ca, np.diag([1, 1, 1, 1, 10, 10.0]), [1.0, 1.0], 1.0, np.zeros(7), 6, 2)
    m = g.model
    Acl = m.A - m.B @ g.K
    Bcl = np.vstack([Br, np.zeros((2, 1))])
    h = 0.01
    x = np.zeros(Acl.shape[0])
    err = []
    for k in range(20000):  # 200 s, exact ZOH of r over each step
        P, VB = block_exponential(Acl, Bcl, h)
        r = np.sin(w * (k + 0.5) * h)
        x = P @ x + VB[:, 0] * r
        err.append(r - (m.C[0] @ x))
    tail = np.abs(np.array(err[-3000:])).max()
    assert tail < 0.02 * np.abs(np.array(err[:3000])).max()


def test_step_metrics_on_hand_made_responses():
    from thinwall_cli.controllers.metrics import step_metrics

    t = np.linspace(0, 10, 1001)
    ramp = np.clip(t / 2, 0, 1)  # 10 % at 0.2 s, 90 % at 1.8 s, then exactly 1
    m = step_metrics(t, ramp)
    assert m["rise_time"] == pytest.approx(1.6, abs=1e-12) and m["overshoot"] == m["undershoot"] == m["ripple"] == 0
    assert m["settling_time"] == pytest.approx(1.96, abs=1e-12)  # 98 % of the ramp, interpolated
    # a dip to −0.3, a peak at 1.25, down to 0.9, then settled: each measured on its own
    y = np.interp(t, [0, 1, 3, 5, 7, 10], [0, -0.3, 1.25, 0.9, 1.0, 1.0])
    m = step_metrics(t, y)
    assert m["undershoot"] == pytest.approx(0.3) and m["overshoot"] == pytest.approx(0.25)
    assert m["ripple"] == pytest.approx(0.35 + 0.1)  # total variation after the first peak (t = 3 s)
    assert m["settling_time"] == pytest.approx(5 + 2 * (0.1 - 0.02) / 0.1)  # |y − 1| = 2 % at 6.6 s
    # the first peak is the first fall, even with the dip: the dip is undershoot, not ripple
    assert step_metrics(t, np.interp(t, [0, 1, 3, 10], [0, -0.3, 1.0, 1.0]))["ripple"] == 0
