"""LQG in the lifted domain (ch. 4): gains against python-control, the closed loop at the
design κ, the κ range by the certified search, and a controller the design model flatters."""
import control
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.cli import main
from thinwall_cli.design.lifted import lifted_control_model
from thinwall_cli.design.lqg import Weights, closed_loop, cut_surface, design_lqg, kappa_range
from thinwall_cli.stability.search import KappaScan

from .conftest import CONFIGS
from .test_tube_dde import growth, rk4_revolutions

SCAN = KappaScan(6e5, 1e2, 40, 1e-3)


@pytest.fixture(scope="module")
def set1():
    from thinwall_cli.case import load_case
    from thinwall_cli.machining import arm_of, plant_variant
    from thinwall_cli.workpiece import build_workpiece

    case = load_case(CONFIGS / "fig_4_1.yaml").case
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
    data = yaml.safe_load((CONFIGS / "fig_4_1.yaml").read_text())
    data.pop("lobes")
    data["design"] = {"target_kappa": 7e4, "speeds": [2000], "check_modes": 10, "check_substeps": 2,
                      "kappa": {"max": 3e5, "rtol": 1e-3}}
    case = tmp_path / "d.yaml"
    case.write_text(yaml.safe_dump(data))
    run = CliRunner().invoke(main, ["design", str(case), "--out", str(tmp_path / "o"), "--no-plots"])
    assert run.exit_code == 0, run.output
    assert "design 2000 rpm" in run.output and "52 minimal" in run.output
    import h5py

    with h5py.File(tmp_path / "o" / "fig_4_1.h5") as f:
        g = f["design/2000"]
        assert g["A"].shape[0] == g["B"].shape[0] == g.attrs["controller_states"] and g.attrs["dt"] == pytest.approx(0.03)
        assert f["lobes/controlled/kappa_high_design"].shape == (1,)
        assert f["lobes/controlled/kappa_high_design"][0] > 7e4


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


def test_rk4_closed_loop_confirms_the_converged_range_not_the_design_models(set1):
    """1500 rpm, arm set 1, designed for 7e4 N/m: on the k = 18 design model the loop is
    stable to 8.1e4, on the converged plant (m = 4) to 7.2e4. The RK4 simulation of the DDE
    with the sampled controller decays 3 % inside the converged edge and grows 3 % outside
    it — so it grows well inside the design model's range."""
    ctrl = design_lqg(set1, 7e4, 1.0, 1500)
    edge = kappa_range(set1, ctrl, 7e4, 1.0, 1500, SCAN, substeps=4).high
    design_edge = kappa_range(set1, ctrl, 7e4, 1.0, 1500, SCAN).high
    assert edge < 0.95 * design_edge
    inside, outside = (simulated_closed_loop_growth(set1, ctrl, f * edge, 1500) for f in (0.97, 1.03))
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
