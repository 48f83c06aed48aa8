"""LQG in the lifted domain (ch. 4): gains against python-control, the closed loop at the
design κ, the κ range by the certified search, and a controller the design model flatters."""
import control
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.cli import main
from thinwall_cli.controllers.lifted import lifted_control_model
from thinwall_cli.controllers.lqg import (
    Weights,
    closed_loop,
    cut_surface,
    design_lqg,
    kappa_range,
)
from thinwall_cli.methods.search import KappaScan

from .conftest import CONFIGS
from .test_tube_dde import growth, rk4_revolutions

SCAN = KappaScan(6e5, 1e2, 40, 1e-3)


@pytest.fixture(scope="module")
def set1():
    from thinwall_cli.part.build import build_workpiece
    from thinwall_cli.part.files import load_case
    from thinwall_cli.plant.adapters import arm_of, plant_variant

    case = load_case(CONFIGS / "paper" / "fig_4_1.yaml").case
    return plant_variant(build_workpiece(case), "passive_arm", arm_of(case))


@pytest.fixture(scope="module")
def ctrl(set1):
    return design_lqg(set1, 7e4, 1.0, 1450)


def test_gains_equal_python_control_and_the_loop_is_stable_at_the_design_kappa(ctrl):
    w = Weights()
    M = ctrl.model.minimal
    A, B, C = (np.asarray(x) for x in (M.A, M.B, M.C))
    n = A.shape[0]
    K, _, _ = control.dlqr(A, B, w.q_y * C.T @ C + w.q_x * np.eye(n), w.r * np.eye(B.shape[1]))
    assert np.allclose(ctrl.K, K, rtol=1e-7, atol=1e-9 * np.abs(K).max())
    G = np.hstack([B, np.eye(n)])  # process noise: w on the inputs, q_x on every state
    QN = np.diag(np.r_[np.full(B.shape[1], w.w), np.full(n, w.q_x)])
    L, _, _ = control.dlqe(A, G, C, QN, w.v * np.eye(C.shape[0]))  # the predictor gain A M
    assert np.allclose(A @ ctrl.M, L, rtol=1e-7, atol=1e-9 * np.abs(L).max())
    assert np.abs(np.linalg.eigvals(A)).max() > 1 > ctrl.design_rho  # unstable plant, stable loop


def test_kappa_range_edges_are_where_the_closed_loop_multipliers_cross(set1, ctrl):
    r = kappa_range(set1, ctrl, 7e4, 1.0, 1450, SCAN)
    assert r.stable_at_target and r.low == 0.0 and 7e4 < r.high < 6e5

    def rho(kappa):
        G = lifted_control_model(set1, kappa, 1.0, 1450, y_scale=ctrl.model.output_scale)
        return np.abs(np.linalg.eigvals(closed_loop(G, ctrl))).max()

    assert rho(r.high * 0.995) < 1 < rho(r.high * 1.005)
    assert all(rho(k) < 1 for k in np.linspace(0, r.high * 0.99, 12))


def test_a_controller_the_k18_model_flatters_is_reported_on_the_converged_plant(set1, ctrl):
    """1450 rpm, arm set 1: designed on the k = 18 model for 7e4 N/m, stable there; on the
    plant semi-discretized twice as finely (same 18 samples per revolution) it loses
    stability below the target — reported, with the range where it does work."""
    fine = kappa_range(set1, ctrl, 7e4, 1.0, 1450, SCAN, substeps=2)
    assert not fine.stable_at_target and fine.low == 0.0 and 4e4 < fine.high < 7e4


def test_design_cli_writes_controllers_and_controlled_ranges(tmp_path):
    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_1.yaml").read_text())
    data.pop("lobes")
    data["design"] = {"target_kappa": 7e4, "speeds": [2000], "check_modes": 10, "check_substeps": 2,
                      "kappa": {"max": 3e5, "rtol": 1e-3}}
    case = tmp_path / "d.yaml"
    case.write_text(yaml.safe_dump(data))
    run = CliRunner().invoke(main, ["design", str(case), "--out", str(tmp_path / "o"), "--no-plots"])
    assert run.exit_code == 0, run.output
    assert "design 2000 rpm" in run.output and "52 minimal" in run.output
    # per speed: the uncontrolled limit first, then the ranges on the plants, the design model's last
    start = next(line for line in run.output.splitlines() if "without control (passive arm, exact) kappa_crit" in line)
    done = next(line for line in run.output.splitlines() if "controlled, stable for kappa in" in line)
    assert run.output.index(start) < run.output.index(done)
    assert done.index("converged plant") < done.index("10-mode plant") < done.index("design model")
    import h5py

    # design_substeps auto (the default): the published design and the resolved one, both on the exact plant
    resolved = next(line for line in run.output.splitlines() if "resolved design (design model" in line)
    assert "on the plant (exact closed loop)" in resolved and "holds the target 70000 N/m on the plant" in run.output
    with h5py.File(tmp_path / "o" / "fig_4_1.h5") as f:
        g = f["design/2000"]
        r = g["resolved"]
        m = r.attrs["design_substeps"]
        assert r["A"].shape[0] == r.attrs["controller_states"] and m in (1, 2, 4, 8)
        assert f["lobes/controlled/design_substeps"][0] == m and g.attrs["design_substeps"] == 1
        assert f["lobes/controlled/kappa_high_resolved_plant"][0] == r["range_plant/high"][()]
        assert r["trials"][-1, 0] == m or not r.attrs["agreed"]
        assert g["A"].shape[0] == g["B"].shape[0] == g.attrs["controller_states"] and g.attrs["dt"] == pytest.approx(0.03)
        assert f["lobes/controlled/kappa_high_design"].shape == (1,)
        assert f["lobes/controlled/kappa_high_design"][0] > 7e4
        free = g.attrs["uncontrolled_kappa_crit"]
        assert f["lobes/controlled/uncontrolled_kappa_crit"][0] == free and 1e3 < free < 3e5
        assert f"kappa_crit {free:.4g} N/m" in start


def test_a_fine_design_model_gets_an_accurate_riccati_solution(set1):
    """The lifted model resolved 8 steps per pass (177 states): the Schur-method DARE alone
    left a Kalman residual of 5.5e-5 at 900 rpm (the design was refused); the Newton (Hewer)
    steps bring both residuals below 1e-10, and the LQR gain still equals python-control's
    dlqr where that is accurate."""
    ctrl = design_lqg(set1, 7e4, 1.0, 900, substeps=8)
    assert ctrl.riccati_residual < 1e-10 and ctrl.design_rho < 1
    w = Weights()
    M = ctrl.model.minimal
    A, B, C = (np.asarray(x) for x in (M.A, M.B, M.C))
    K, _, _ = control.dlqr(A, B, w.q_y * C.T @ C + w.q_x * np.eye(A.shape[0]), w.r * np.eye(B.shape[1]))
    assert np.allclose(ctrl.K, K, rtol=1e-6, atol=1e-8 * np.abs(K).max())


def simulated_closed_loop_growth(plant, ctrl, kappa, rpm, per_segment=40, revolutions=120, skip=60):
    return simulated_closed_loop(plant, ctrl, kappa, rpm, 0.0, per_segment, revolutions, skip)[0]


def simulated_closed_loop(plant, ctrl, kappa, rpm, static_force=0.0, per_segment=40, revolutions=120, skip=60):
    """RK4 of the DDE of tube + LQG loop (no semi-discretization, `rk4_revolutions` of
    tests/test_tube_dde.py), the controller in the loop as a sampled-data system: the tool
    displacement read at the start of every element pass, at the end of a revolution the 18
    readings go to the controller, whose 18 forces are held over the passes of the next. With
    ``static_force`` F_c0 (N) on the workpiece through the cutting input. Returns the growth
    per revolution (fit over revolutions ``skip`` … end) and the last revolution's readings (m)."""
    P, N = plant.positions, plant.positions * per_segment
    ys, fs = ctrl.model.output_scale, ctrl.model.force_scale
    history = (0.0 if static_force else 1e-6) * np.random.default_rng(1).normal(size=(N + 1, plant.n))
    xi, u = np.zeros(ctrl.states), np.zeros(P)
    held = plant.e * static_force
    sim = rk4_revolutions(plant, kappa, 60.0 / rpm, history, per_segment, held)
    norms = []
    for _ in range(revolutions):
        buf, readings = next(sim)
        y = readings / ys
        u = ctrl.C @ xi + ctrl.D @ y  # the forces of the next revolution
        xi = ctrl.A @ xi + ctrl.B @ y
        held[:] = plant.e * static_force + np.outer(fs * u, plant.b_actuator)
        norms.append(np.sqrt(sum(float(v @ v) for v in buf) / ys ** 2 + float(xi @ xi)))
    return growth(norms, skip), y * ys


def test_rk4_closed_loop_confirms_the_exact_plant_range_not_the_design_models(set1):
    """1500 rpm, arm set 1, designed for 7e4 N/m: on the k = 18 design model the loop is
    stable to 8.1e4, on the converged plant (m = 4) to 7.16e4, on the exact closed loop of
    the plant (methods/exact/closed_loop.py) to 7.089e4. The RK4 simulation of the DDE with the
    sampled controller decays 1 % inside the exact edge and grows 1 % outside it (measured:
    0.9942 and 1.0016 per revolution) — so it grows well inside the design model's range,
    and the m = 4 check errs on the unsafe side."""
    from thinwall_cli.controllers.lqg import plant_range

    ctrl = design_lqg(set1, 7e4, 1.0, 1500)
    edge = plant_range(set1, ctrl, 7e4, 1.0, 1500, SCAN).high
    design_edge = kappa_range(set1, ctrl, 7e4, 1.0, 1500, SCAN).high
    assert edge < 0.95 * design_edge
    assert kappa_range(set1, ctrl, 7e4, 1.0, 1500, SCAN, substeps=4).high > edge
    inside, outside = (simulated_closed_loop_growth(set1, ctrl, f * edge, 1500) for f in (0.99, 1.01))
    assert inside < 1 < outside, (edge, inside, outside)


def test_integral_action_removes_the_steady_cut_surface_offset_and_rk4_agrees(set1):
    """Fig 4.4 at 900 rpm, the controller designed for 7e4 N/m, F_c0 = 49 N.
    - Without integral action, the wall stays pushed away from the tool by a non-uniform
      0.3–0.5 mm (three-fold, like the clamp).
    - With integral action in the lifted domain, the offset is zero.
    - The fig's own κ = 7e4 is outside the converged plant's range at 900 rpm, so there is no
      steady cut there. At 4e4 the RK4 simulation with the sampled controller settles to
      the offsets of the finely resolved lift (m = 8) within 2e-3, those of k = 18 within 5 %."""
    plain = design_lqg(set1, 7e4, 1.0, 900)
    integ = design_lqg(set1, 7e4, 1.0, 900, integral=True)
    s0, s1 = (cut_surface(set1, c, 7e4, 1.0, 900, 49.0) for c in (plain, integ))
    assert 1e-4 < s0.min() and s0.max() > 1.2 * s0.min()
    assert np.abs(s1).max() < 1e-9 * s0.max()
    with pytest.raises(ArithmeticError, match="no steady cut"):
        cut_surface(set1, plain, 7e4, 1.0, 900, 49.0, substeps=4)
    _, readings = simulated_closed_loop(set1, plain, 4e4, 900, static_force=49.0, revolutions=100)
    assert np.allclose(readings, cut_surface(set1, plain, 4e4, 1.0, 900, 49.0, substeps=8), rtol=2e-3)
    assert np.allclose(readings, cut_surface(set1, plain, 4e4, 1.0, 900, 49.0), rtol=5e-2)


def test_the_plant_response_is_resolved_until_it_stops_changing_and_rk4_agrees(set1):
    """`plant_response` (fig 4.5's responses on the plant): the LQG for 7e4 at 900 rpm
    under F_c0 = 49 N at κ = 4e4 from rest, resolved from m = 4 sub-steps per pass until the
    readings change by < 1 %; after 100 revolutions they equal the RK4 simulation of the
    DDE with the sampled controller (no semi-discretization) to 0.5 %. At the fig's own
    κ = 7e4 the loop is unstable on the plant: the response never stops changing."""
    from thinwall_cli.controllers.lqg import plant_response

    plain = design_lqg(set1, 7e4, 1.0, 900)
    y, u, m, change = plant_response(set1, plain, 4e4, 1.0, 900, 49.0, 100)
    assert change < 0.01 and m in (8, 16) and y.shape == (101, 18) and u.shape == (100, 18)
    _, readings = simulated_closed_loop(set1, plain, 4e4, 900, static_force=49.0, revolutions=100)
    assert np.allclose(y[-1], readings, rtol=5e-3)
    _, _, m, change = plant_response(set1, plain, 7e4, 1.0, 900, 49.0, 100)
    assert m == 16 and change > 0.1  # measured 0.37


@pytest.fixture(scope="module")
def settling(set1):
    from thinwall_cli.controllers.lqg import design_settling
    return design_settling(set1, 7e4, 1.0, 900)


def _extended_closed_loop(ctrl):
    """I + Δ(Ã − B̃K̃) of the state-feedback design: state [x; x_i; u]."""
    model = ctrl.model.minimal
    A, B, C, dt = np.asarray(model.A), np.asarray(model.B), np.asarray(model.C), model.dt
    n, m, q = A.shape[0], B.shape[1], C.shape[0]
    Az = np.block([[A, np.zeros((n, q)), B], [-dt * C, np.eye(q), np.zeros((q, m))],
                   [np.zeros((m, n + q)), np.eye(m)]])
    Bz = np.vstack([np.zeros((n + q, m)), dt * np.eye(m)])
    return Az, Bz


def test_settling_gain_equals_a_direct_dare_with_the_cost_4_6_written_out(settling):
    """Cost (4.6) per revolution, written out on z = [x; x_i; u] and v = (u⁺ − u)/Δ with
    the delta-domain derivatives ρy = C(A_δx + B_δu), ρ²y = C A_δ(A_δx + B_δu) + C B_δ v,
    solved by scipy's DARE with a cross term: the same gain as the change of variables of
    tuning.output_derivative_lqr (6.18–6.23)."""
    import scipy.linalg as sla

    from thinwall_cli.controllers.lqg import SettlingWeights

    w, cm = SettlingWeights(), settling.model
    M = cm.minimal
    A, B, C, dt = np.asarray(M.A), np.asarray(M.B), np.asarray(M.C), M.dt
    n, m, q = A.shape[0], B.shape[1], C.shape[0]
    sy, su = cm.output_scale, cm.force_scale
    Ad, Bd = (A - np.eye(n)) / dt, B / dt
    zero = np.zeros((q, q))
    y = np.hstack([C, zero, np.zeros((q, m))])                       # (rows on z), no v
    dy = np.hstack([C @ Ad, zero, C @ Bd])
    d2y = np.hstack([C @ Ad @ Ad, zero, C @ Ad @ Bd]), C @ Bd       # z part, v part
    u = np.hstack([np.zeros((m, n + q)), np.eye(m)])
    xi = np.hstack([np.zeros((q, n)), np.eye(q), np.zeros((q, m))])
    W1, W2, W3 = (x * sy**2 for x in (w.W1, w.W2, w.W3))
    Q = W1 * y.T @ y + W2 * dy.T @ dy + W3 * d2y[0].T @ d2y[0] + w.R * su**2 * u.T @ u + w.q_i * sy**2 * xi.T @ xi
    N = W3 * d2y[0].T @ d2y[1]
    R = w.R_d * su**2 * np.eye(m) + W3 * d2y[1].T @ d2y[1]
    Az, Bz = _extended_closed_loop(settling)
    P = sla.solve_discrete_are(Az, Bz, dt * Q, dt * R, s=dt * N)
    K = np.linalg.solve(dt * R + Bz.T @ P @ Bz, Bz.T @ P @ Az + dt * N.T)
    assert np.allclose(settling.K, K, rtol=1e-6, atol=1e-8 * np.abs(K).max())


def test_settling_controller_realises_feedback_and_filter_and_its_weights_are_for_physical_signals(set1, settling):
    """The closed loop of the realised controller on the design model has the eigenvalues of
    the state feedback and of the Kalman filter (separation), and the same design with the
    forces in units of 10 N has the same state-feedback eigenvalues (the table 4.1 weights
    are mapped to the scaled model exactly)."""
    from thinwall_cli.controllers.lqg import design_settling

    M = settling.model.minimal
    A, C = np.asarray(M.A), np.asarray(M.C)
    Az, Bz = _extended_closed_loop(settling)
    feedback = np.linalg.eigvals(Az - Bz @ settling.K)
    expected = np.concatenate([feedback, np.linalg.eigvals(A - A @ settling.M @ C)])
    got = np.linalg.eigvals(closed_loop(M, settling))
    # near-degenerate pairs (the tube's repeated modes) are known to about √ε
    assert max(np.min(np.abs(got - z)) for z in expected) < 1e-6
    assert max(np.min(np.abs(expected - z)) for z in got) < 1e-6
    assert settling.design_rho < 1 and settling.D.any() == False  # noqa: E712 (u is a state of (4.6))
    scaled = design_settling(set1, 7e4, 1.0, 900, force_scale=10.0)
    Az10, Bz10 = _extended_closed_loop(scaled)
    other = np.sort_complex(np.linalg.eigvals(Az10 - Bz10 @ scaled.K))
    assert np.allclose(np.sort(np.abs(other)), np.sort(np.abs(feedback)), atol=1e-9)


def test_settling_response_ends_at_the_steady_state_and_integral_action_zeroes_it(set1, settling):
    """The simulated response from rest (`response`) converges to the lifted steady state
    (`cut_surface`): for the LQG without integral action the non-zero offsets, for the
    settling controller zero; `settling_time` reads a decaying record."""
    from thinwall_cli.controllers.lqg import response, settling_time

    lqg = design_lqg(set1, 7e4, 1.0, 900)
    y, u = response(set1, lqg, 7e4, 1.0, 900, 49.0, 400)
    assert y.shape == (401, 18) and u.shape == (400, 18) and not y[0].any()
    steady = cut_surface(set1, lqg, 7e4, 1.0, 900, 49.0)
    assert np.allclose(y[-1], steady, rtol=1e-6) and steady.min() > 3e-4
    ys, _ = response(set1, settling, 7e4, 1.0, 900, 49.0, 4000)
    assert np.abs(cut_surface(set1, settling, 7e4, 1.0, 900, 49.0)).max() < 1e-12
    assert np.abs(ys[-1]).max() < 0.02 * np.abs(ys).max()
    t = np.arange(4001) * 60 / 900
    ts = settling_time(t, ys)
    assert 0 < ts < t[-1] and settling_time(t[:600], ys[:600]) == np.inf


def test_rk4_closed_loop_confirms_a_lower_edge_of_the_range():
    """Arm set 2 at 1800 rpm, designed for 2e5 N/m: the converged plant (m = 4) is stable on
    [3.9e4, 2.2e5]. The RK4 simulation of the DDE with the sampled controller decays 3 %
    above the lower edge and grows 3 % below it (the triangles of fig 4.2). Over 300
    revolutions, the growth fitted on the last 100: a controller mode at |z| = 0.998, nearly
    independent of κ and excited far more by the initial history, hides the crossing pair
    (|z| = 1.0047 at 0.97 of the edge) for the first hundred."""
    from thinwall_cli.part.build import build_workpiece
    from thinwall_cli.part.files import load_case
    from thinwall_cli.plant.adapters import arm_of, plant_variant

    case = load_case(CONFIGS / "paper" / "fig_4_2.yaml").case
    set2 = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
    ctrl = design_lqg(set2, 2e5, 1.0, 1800)
    r = kappa_range(set2, ctrl, 2e5, 1.0, 1800, SCAN, substeps=4)
    assert r.stable_at_target and 3e4 < r.low < 5e4
    above, below = (simulated_closed_loop_growth(set2, ctrl, f * r.low, 1800, revolutions=300, skip=200)
                    for f in (1.03, 0.97))
    assert above < 1 < below, (r.low, above, below)


def test_the_controlled_limit_flushes_and_resumes_its_finished_speeds(tmp_path):
    """`thinwall design` with target_kappa: max stores a status per speed; a rerun keeps the
    speeds stored from the same inputs and computes only the rest (here: one speed marked
    unfinished in the file, as an interrupted run leaves it), with the same numbers."""
    import h5py

    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_3_limit.yaml").read_text())
    data.pop("lobes")
    data["design"].update(speeds=[1500, 2400], limit_r=[], limit_rtol=0.2)
    case = tmp_path / "lim.yaml"
    case.write_text(yaml.safe_dump(data, sort_keys=False))
    args = ["design", str(case), "--out", str(tmp_path / "o"), "--no-plots"]
    first = CliRunner().invoke(main, args)
    assert first.exit_code == 0, first.output
    out = tmp_path / "o" / "fig_4_3_limit.h5"
    with h5py.File(out, "a") as f:
        t = f["lobes/controlled_limit"]
        assert list(t["status"][()]) == [1, 1] and t.attrs["complete"]
        kappa = t["kappa_limit"][()].copy()
        tried = f["design/limit/1500/tried"][()].copy()
        t["status"][1] = -1  # as a run stopped before 2400 rpm finished leaves it
        del f["design/limit/2400"]
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 0, again.output
    assert "resuming the controlled limit: 1 of 2 speeds done" in again.output
    assert "controlled limit 2400 rpm" in again.output and "controlled limit 1500 rpm" not in again.output
    with h5py.File(out) as f:
        assert np.array_equal(f["lobes/controlled_limit/kappa_limit"][()], kappa)
        assert np.array_equal(f["design/limit/1500/tried"][()], tried) and "design/limit/2400/A" in f


def test_settling_is_tuned_until_the_plant_settles_in_time(set1):
    """`tune_settling` (settling.target_s) at fig 4.5's 900 rpm and 7e4 N/m on the design
    model resolved 4 steps per pass (table 4.1's weights do not settle in 40 s there): the
    knobs are tried in the order R, R_d, W1-W3 and it stops once the plant settles within
    15 s; the returned weights, designed again and simulated on a plant resolved to < 1 %
    change (m up to 16, not the tuning's m = 8), settle within 15 s too."""
    from thinwall_cli.controllers.lqg import (
        SettlingWeights,
        design_settling,
        plant_response,
        settling_time,
        tune_settling,
    )

    revs = 600  # 40 s at 900 rpm
    res = tune_settling(set1, 7e4, 1.0, 900, SettlingWeights(), Weights(), 15.0, 49.0, revs, 0.02, substeps=4)
    assert res.met and res.settling_s <= 15.0
    knobs = res.trials[:, 0]
    assert np.all(np.diff(knobs) >= 0) and np.isfinite(res.trials[-1, 2]) and res.trials[-1, 2] == res.settling_s
    c = design_settling(set1, 7e4, 1.0, 900, res.weights, Weights(), substeps=4)
    y, _, m, change = plant_response(set1, c, 7e4, 1.0, 900, 49.0, revs)
    assert change < 0.01 and settling_time(np.arange(revs + 1) * 60 / 900, y, 0.02) <= 15.0


def test_the_controlled_limit_on_a_resolved_design_model_is_its_own_curve(tmp_path):
    """``design.limit_substeps``: the case's weights also on a design model resolved 4 steps
    per pass, a row of its own (``design_substeps`` per row) in the envelope. At 300 rpm
    the k = 18 design model is already stable at the targets tried, so its LQG does nothing
    (the limit is the uncontrolled κ_crit); on the resolved model it holds about 3× deeper."""
    import h5py

    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_3_limit.yaml").read_text())
    data.pop("lobes")
    data["design"].update(speeds=[300], limit_r=[], limit_substeps=[4], limit_rtol=0.05)
    case = tmp_path / "lim.yaml"
    case.write_text(yaml.safe_dump(data, sort_keys=False))
    res = CliRunner().invoke(main, ["design", str(case), "--out", str(tmp_path / "o"), "--no-plots"])
    assert res.exit_code == 0, res.output
    assert "r = 0.01, m = 4:" in res.output and "envelope over r = 0.01, m = 1; r = 0.01, m = 4" in res.output
    with h5py.File(tmp_path / "o" / "fig_4_3_limit.h5") as f:
        t = f["lobes/controlled_limit"]
        assert list(t.attrs["design_substeps"]) == [1, 4] and list(t.attrs["r_weights"]) == [1e-2, 1e-2]
        (free,), ((k1,), (k4,)) = t["uncontrolled_kappa_crit"][()], t["kappa_limit"][()]
        assert k1 == pytest.approx(free, rel=0.01) and k4 > 2.5 * k1
        assert t["envelope_kappa"][0] == k4
        row = f["design/limit/300/curve_1"]  # every row of the envelope stores its controller
        assert row.attrs["kappa_limit"] == k4 and row.attrs["design_substeps"] == 4
        assert row["A"].shape[0] == row["B"].shape[0] == row["C"].shape[1] == row.attrs["controller_states"]


def test_the_lqg_design_is_the_same_on_any_blas_thread_count(tmp_path):
    """The design study pins every BLAS library it uses to one thread: the controller, its
    ranges and the cut surface are bit for bit the same in a process whose BLAS runs 1 or 2
    threads."""
    from .test_robust import differences, study_at_blas_threads

    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_1.yaml").read_text())
    data.pop("lobes")
    data["design"] = {"target_kappa": 7e4, "speeds": [2000], "check_modes": 10, "check_substeps": 2,
                      "design_substeps": 1, "kappa": {"max": 3e5, "rtol": 1e-3}}
    case = tmp_path / "d.yaml"
    case.write_text(yaml.safe_dump(data))
    runs = study_at_blas_threads(case, "design", "design_tree", (1, 2), tmp_path)
    assert "/design/2000/A" in runs[0] and not differences(runs)
