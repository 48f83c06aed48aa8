"""Robust control (ch. 5): the μ upper bound against exact values, discrete H∞ synthesis
against a published optimum, and D-K on a small lifted cutting model certified by the κ
sweep."""
import control
import numpy as np
import pytest

from thinwall_cli.controllers.robust import (
    generalized_plant,
    hinf_norm,
    hinf_synthesis,
    lft,
    mu_upper_bound,
    reduce,
)


def _random(rng, n, m=None):
    m = n if m is None else m
    return rng.normal(size=(n, m)) + 1j * rng.normal(size=(n, m))


def test_mu_bound_of_a_repeated_scalar_alone_is_the_spectral_radius():
    """δ I_k alone: μ = ρ(M). The bound is never below it and, optimised over T, within 3 %."""
    rng = np.random.default_rng(0)
    for _ in range(5):
        M = _random(rng, 6)
        bound, T, _ = mu_upper_bound(M, 6)
        rho = np.abs(np.linalg.eigvals(M)).max()
        assert rho * (1 - 1e-9) <= bound <= 1.03 * rho
        assert np.linalg.norm(T @ M @ np.linalg.inv(T), 2) == pytest.approx(bound)


def test_mu_bound_of_a_full_block_is_the_largest_singular_value():
    """With the repeated block decoupled (M = [[0, 0], [M21, M22]]) μ = σ̄(M22), the full block's
    value; the bound reaches it within 3 % by scaling the coupling away, and is valid
    (≥ max(ρ(M11), σ̄(M22)), ≤ σ̄(M)) on coupled random matrices."""
    rng = np.random.default_rng(1)
    M = np.zeros((7, 5), dtype=complex)
    M[3:, :3], M[3:, 3:] = _random(rng, 4, 3), _random(rng, 4, 2)
    bound, _, _ = mu_upper_bound(M, 3)
    s22 = np.linalg.norm(M[3:, 3:], 2)
    assert s22 * (1 - 1e-9) <= bound <= 1.03 * s22
    for _ in range(5):
        M = _random(rng, 7, 5)
        bound, _, _ = mu_upper_bound(M, 3)
        lower = max(np.abs(np.linalg.eigvals(M[:3, :3])).max(), np.linalg.norm(M[3:, 3:], 2))
        assert lower * (1 - 1e-9) <= bound <= np.linalg.norm(M, 2) * (1 + 1e-9)


def test_discrete_hinf_synthesis_reaches_the_published_optimum_of_an_unstable_plant():
    """P11 = 0, P12 = P21 = 1, P22 = G = 1/(s − a): min ‖K(1 − GK)⁻¹‖∞ = 1/σ_H(1/(s + a)) = 2a
    (Glover 1986; Zhou, Doyle & Glover, ch. 17). Mapped to discrete time by the bilinear
    substitution s = (z − 1)/(z + 1), which keeps every H∞ norm, the optimum is the same;
    the returned controller's closed loop is stable and its norm does not exceed γ."""
    a = 0.5
    # continuous P: state x' = a x + u; z = u; y = x + w
    Ac, Bc, Cc, Dc = np.array([[a]]), np.array([[0.0, 1.0]]), np.array([[0.0], [1.0]]), np.array([[0.0, 1.0], [1.0, 0.0]])
    Ii = np.linalg.inv(np.eye(1) - Ac)  # z = (1 + s)/(1 − s)
    P = control.ss(Ii @ (np.eye(1) + Ac), np.sqrt(2) * Ii @ Bc, np.sqrt(2) * Cc @ Ii, Dc + Cc @ Ii @ Bc, dt=0.1)
    res = hinf_synthesis(P, 1, 1, rtol=1e-4)
    assert res.gamma == pytest.approx(2 * a, rel=2e-3)
    CL = lft(P, res.K, 1, 1)
    assert np.abs(np.linalg.eigvals(CL.A)).max() < 1
    assert hinf_norm(CL) <= res.gamma * (1 + 1e-6)


def test_balanced_truncation_keeps_unstable_modes_and_bounds_the_error():
    """Discrete balanced truncation of the stable part: the unstable modes stay, the error
    is below twice the sum of the discarded Hankel singular values (relative to ‖G‖∞)."""
    rng = np.random.default_rng(3)
    # 11 stable modes of decaying weight (some surely below 1e-3 of the largest Hankel
    # value), mixed by a random similarity, plus one unstable mode
    Q = np.linalg.qr(rng.normal(size=(11, 11)))[0]
    weight = np.logspace(0, -4, 11)[:, None]
    As = Q @ np.diag(rng.uniform(-0.9, 0.9, 11)) @ Q.T
    A = np.zeros((12, 12))
    A[0, 0], A[1:, 1:] = 1.3, As
    B = np.vstack([rng.normal(size=(1, 2)), Q @ (weight * rng.normal(size=(11, 2)))])
    C = np.hstack([rng.normal(size=(2, 1)), (rng.normal(size=(2, 11)) * weight.T) @ Q.T])
    G = control.ss(A, B, C, rng.normal(size=(2, 2)), dt=1.0)
    red = reduce(G, tol=1e-3)
    assert red.removed_stable and red.states_after < red.states_minimal
    assert np.isclose(np.abs(np.linalg.eigvals(np.asarray(red.G.A))), 1.3).any()
    discarded = red.hankel[red.hankel <= 1e-3 * red.hankel[0]].sum()
    peak = max(np.linalg.norm(G(np.exp(1j * t)), 2) for t in np.linspace(0.01, np.pi, 64))
    assert red.response_error <= 2 * discarded / peak * 1.01 + 1e-12


@pytest.fixture(scope="module")
def sdof_arm():
    """The 1-DOF cutting model of ch. 5.2 (m = 1 kg, k = 1e5 N/m, ζ = 0.02) with an actuator
    force on the mass, six passes per revolution."""
    from thinwall_cli.plant.periodic import PeriodicPlant

    m, kst, zeta, P = 1.0, 1e5, 0.02, 6
    A0 = np.array([[0.0, 1.0], [-kst / m, -2 * zeta * np.sqrt(kst * m) / m]])
    e, f = np.array([0.0, 1 / m]), np.array([1.0, 0.0])
    return PeriodicPlant(np.stack([A0] * P), np.stack([e] * P), np.stack([f] * P), e.copy(), np.zeros((P, 2)))


@pytest.mark.parametrize("m", [1, 2])
def test_generalized_plant_closed_at_delta_is_the_kappa_isolated_loop(sdof_arm, m):
    """u_δ = −δ y_δ gives κ = κ0 + rδ: the state matrix equals the κ-isolated closed loop of
    sdm.isolated.closed_loop_map at that κ (same spectrum), and the κ-sweep model of the
    certificate, with a zero controller, has the multipliers of the isolated lobes' monodromy
    — with one step per pass and with the design model resolved m = 2 times finer."""
    from thinwall_cli.controllers.robust import _isolated_speed
    from thinwall_cli.methods.sdm.isolated import (
        closed_loop_map,
        isolated_lift,
        isolated_monodromy,
        isolated_steps,
    )

    gp = generalized_plant(sdof_arm, 400, 2e4, 6e4, substeps=m)
    k = gp.nd
    assert gp.k == 6 and k == 6 * m
    A, B, C, D = (np.asarray(x) for x in (gp.P.A, gp.P.B, gp.P.C, gp.P.D))
    rep = lambda x: np.repeat(x, m, axis=0)  # noqa: E731
    steps = isolated_steps(rep(sdof_arm.A0), sdof_arm.b_actuator, rep(sdof_arm.e), rep(sdof_arm.f), 60 / 400)
    lift = isolated_lift(steps)
    for delta in (-0.5, 0.7):
        Acl = A - delta * B[:, :k] @ np.linalg.solve(np.eye(k) + delta * D[:k, :k], C[:k])
        ref = np.linalg.eigvals(closed_loop_map(lift, gp.kappa0 + gp.radius * delta))
        got = np.linalg.eigvals(Acl)
        assert max(np.min(np.abs(got - z)) for z in ref) < 1e-8 * np.abs(ref).max()
    zero = control.ss(np.zeros((1, 1)), np.zeros((1, 6)), np.zeros((6, 1)), np.zeros((6, 6)), dt=60 / 400)
    speed = _isolated_speed(sdof_arm, 400, zero, 1.0, m)
    z = speed.multipliers([3e4])[0]
    ref = np.linalg.eigvals(isolated_monodromy(steps, 3e4))
    top = np.sort(np.abs(z))[::-1][:4]
    assert np.allclose(top, np.sort(np.abs(ref))[::-1][:4], rtol=1e-9)


def test_dk_on_the_1dof_model_covers_a_range_the_lqg_does_not_and_the_sweep_confirms_it(sdof_arm):
    """400 rpm, κ ∈ [0, 4e4] N/m: D-K reaches μ < 1; the κ sweep of the closed loop (design
    model) covers the range; the real μ of the uncertainty channel predicts the edge
    κ0 + r/μ_R where the sweep finds it; the LQG designed at the range's centre does not
    cover the range (its own design model, the ch. 2 lift)."""
    from thinwall_cli.controllers.lqg import design_lqg, kappa_range
    from thinwall_cli.controllers.robust import certified_interval, dk_iteration
    from thinwall_cli.methods.search import KappaScan

    scan = KappaScan(2e6, 1e2, 40, 1e-3)
    gp = generalized_plant(sdof_arm, 400, 0.0, 4e4)
    dk = dk_iteration(gp, 2)
    assert min(dk.mu) < 1 and dk.mu_rs < 1
    iv = certified_interval(sdof_arm, 400, dk.K, gp.kappa0, scan)
    assert iv.stable_at_target and iv.low == 0.0 and iv.high > 4e4
    assert gp.kappa0 + gp.radius / dk.mu_real_rs == pytest.approx(iv.high, rel=1e-2)
    lqg = design_lqg(sdof_arm, gp.kappa0, 1.0, 400)
    r = kappa_range(sdof_arm, lqg, gp.kappa0, 1.0, 400, scan)
    assert r.stable_at_target and r.high < 4e4


@pytest.fixture(scope="module")
def robust_run(tmp_path_factory):
    """`thinwall robust` on fig 5.9's [0, 4e4] N/m at 1450 rpm, one D-K iteration, design
    model at k = 18, converged plant at m = 2: (the CLI result, the result file)."""
    from click.testing import CliRunner

    from thinwall_cli.cli import main

    tmp = tmp_path_factory.mktemp("robust")
    case = _small_robust_case(tmp, design_substeps=1)
    run = CliRunner().invoke(main, ["robust", str(case), "--out", str(tmp / "o"), "--no-plots"])
    return run, tmp / "o" / "fig_5_9.h5"


def _small_robust_case(tmp, lobes: dict | None = None, **robust):
    """fig 5.9's case with ``lobes`` instead of its lobe section (none by default), one range
    [0, 4e4] N/m, one D-K iteration, the converged plant at m = 2, κ to 2e5; ``robust``
    overrides: the case file's path."""
    import yaml

    from .conftest import CONFIGS

    data = yaml.safe_load((CONFIGS / "paper" / "fig_5_9.yaml").read_text())
    data.pop("lobes")
    if lobes:
        data["lobes"] = lobes
    data["robust"].update({"ranges": [[0.0, 4.0e4]], "iterations": 1, "check_substeps": 2,
                           "kappa": {"max": 2.0e5, "rtol": 1.0e-3}, **robust})
    case = tmp / "r.yaml"
    case.write_text(yaml.safe_dump(data))
    return case


def test_robust_cli_writes_the_controller_mu_history_and_certified_intervals(robust_run):
    import h5py

    run, path = robust_run
    assert run.exit_code == 0, run.output
    assert "range [0, 40000] N/m" in run.output and "covers the range" in run.output
    with h5py.File(path) as f:
        g = f["robust/1450/range_0"]
        assert g["mu"].shape == (1,) and g["A"].shape[0] == g.attrs["controller_states"]
        assert g["interval_design"]["low"][()] == 0.0 and g["interval_design"]["high"][()] > 4e4
        assert g["interval_design"].attrs["covers_range"]
        assert np.isfinite(g.attrs["converged_error_estimate"])
        assert "lqg" in f["robust/1450"]


def test_rk4_closed_loop_confirms_the_robust_controllers_converged_edge(robust_run):
    """Fig 5.9's [0, 4e4] N/m at 1450 rpm (arm set 1), the controller `thinwall robust`
    stored after one D-K step: in an RK4 simulation of the DDE (tests/test_tube_dde.py),
    sampled as on the machine, the response decays 3 % inside the converged plant's upper
    edge (m = 8) and grows 3 % outside it."""
    import control
    import h5py

    from thinwall_cli.controllers.lifted import control_model
    from thinwall_cli.controllers.lqg import Controller
    from thinwall_cli.controllers.robust import certified_interval
    from thinwall_cli.methods.search import KappaScan
    from thinwall_cli.part.build import build_workpiece
    from thinwall_cli.part.files import load_case
    from thinwall_cli.plant.adapters import arm_of, plant_variant

    from .conftest import CONFIGS
    from .test_lqg import simulated_closed_loop_growth

    case = load_case(CONFIGS / "paper" / "fig_5_9.yaml").case
    plant = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
    with h5py.File(robust_run[1]) as f:
        g = f["robust/1450/range_0"]
        K = control.ss(g["A"][()], g["B"][()], g["C"][()], g["D"][()], g.attrs["dt"])
        kappa0 = float(g.attrs["kappa0"])
    r = certified_interval(plant, 1450, K, kappa0, KappaScan(3e5, 1e2, 40, 1e-3), substeps=8)
    assert r.stable_at_target and r.low == 0.0 and r.high > 4e4
    ctrl = Controller(np.asarray(K.A), np.asarray(K.B), np.asarray(K.C), np.asarray(K.D), K.dt, np.zeros((0, 0)),
                      np.zeros((0, 0)), np.nan, np.nan, control_model(plant, kappa0, 1.0, 1450))
    inside, outside = (simulated_closed_loop_growth(plant, ctrl, f * r.high, 1450) for f in (0.97, 1.03))
    assert inside < 1 < outside, (r.high, inside, outside)


def test_robust_published_design_beside_the_resolved_one(tmp_path):
    """``robust.published`` with design_substeps 2: the k = 18 design of the range is stored
    beside the resolved one with its controller and its intervals on the exact plant and on
    its own (k = 18) design model, printed, and drawn in the lobe figure's markers; with
    design_substeps 1 nothing is added; without the exact plant the case is refused."""
    import h5py
    from click.testing import CliRunner
    from matplotlib.figure import Figure

    from thinwall_cli.cli import main
    from thinwall_cli.plots import figures_for
    from thinwall_cli.plots.lobes import _robust_markers
    from thinwall_cli.results.store import read_result

    from .test_figures import layout_problems

    lobes = {"variants": ["passive_arm"], "methods": ["isolated"], "crossings": "first",
             "speed": {"start": 1400, "stop": 1500, "count": 3}, "kappa": {"max": 6.0e5, "min": 1.0e2}}
    case = _small_robust_case(tmp_path, lobes, design_substeps=2, published=True)
    assert CliRunner().invoke(main, ["lobes", str(case), "--out", str(tmp_path / "o"), "--no-plots"]).exit_code == 0
    run = CliRunner().invoke(main, ["robust", str(case), "--out", str(tmp_path / "o"), "--no-plots"])
    assert run.exit_code == 0, run.output
    assert "as published (design model 1 step per pass, k = 18)" in run.output
    with h5py.File(tmp_path / "o" / "fig_5_9.h5") as f:
        g = f["robust/1450/range_0"]
        p = g["published"]
        assert g.attrs["design_substeps"] == 2 and p.attrs["design_substeps"] == 1
        assert p["A"].shape[0] == p.attrs["controller_states"] and not np.array_equal(p["A"][()], g["A"][()])
        for key in ("interval_plant", "interval_design"):
            assert p[key]["low"][()] == 0.0 and p[key]["high"][()] > 4e4  # both designs hold [0, 4e4]
    result = read_result(tmp_path / "o" / "fig_5_9.h5")
    ax = Figure().subplots()
    _robust_markers(ax, result["robust"], 1e2)
    labels = [line.get_label() for line in ax.get_lines()]
    assert any(lab.startswith("  k = 18 design (as published), exact plant: [0") for lab in labels)
    assert any("2 step(s)/pass design, exact plant" in lab for lab in labels)
    fig = figures_for(result)["lobes"]  # the markers in the lobe figure: no legend or text cut
    assert layout_problems(fig) == []

    bad = CliRunner().invoke(main, ["validate", str(_small_robust_case(tmp_path, published=True, exact_plant=False))])
    assert bad.exit_code == 2 and "published" in bad.output and "exact_plant" in bad.output


def _leaves(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out |= _leaves(value, f"{prefix}/{key}")
        else:
            out[f"{prefix}/{key}"] = value
    return out


def _identical(a, b) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


STUDY_IN_A_FRESH_PROCESS = """
import pickle, sys
from thinwall_cli import load_case
from thinwall_cli.part.build import build_workpiece
from thinwall_cli.studies.{module} import {function} as study
case = load_case(sys.argv[1]).case
with open(sys.argv[2], "wb") as f:
    pickle.dump(study(case, build_workpiece(case)), f)
"""


def study_at_blas_threads(case, module: str, function: str, runs, tmp_path) -> list[dict]:
    """The result tree of ``studies.<module>.<function>(case, part)`` computed in a fresh
    process per entry of ``runs`` (the BLAS thread count of its environment, as a user's
    machine sets it), two at a time; the trees' leaves by path."""
    import os
    import pickle
    import subprocess
    import sys

    code = STUDY_IN_A_FRESH_PROCESS.format(module=module, function=function)
    trees = []
    for pair in (runs[i:i + 2] for i in range(0, len(runs), 2)):
        procs = []
        for threads in pair:
            out = tmp_path / f"tree_{len(trees) + len(procs)}_{threads}.pkl"
            env = {**os.environ, "OPENBLAS_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads),
                   "MKL_NUM_THREADS": str(threads)}
            procs.append((subprocess.Popen([sys.executable, "-c", code, str(case), str(out)], env=env), out))
        for proc, out in procs:
            assert proc.wait() == 0
            with open(out, "rb") as f:
                trees.append(_leaves(pickle.load(f)))
    return trees


def differences(runs: list[dict]) -> list[str]:
    """The leaves that differ between the first run and any other (design times aside)."""
    out = []
    for other in runs[1:]:
        assert set(other) == set(runs[0])
        out += [k for k in runs[0] if not k.endswith("design_time_s") and not _identical(runs[0][k], other[k])]
    return out


def test_the_robust_design_is_the_same_on_any_blas_thread_count_and_rerun(tmp_path):
    """The D-K iteration amplifies rounding: the study pins every BLAS library it uses to
    one thread (slycot's own OpenBLAS included), so the controller, its μ history and every
    certified interval are bit for bit the same in a process whose BLAS runs 1 or 2
    threads, and on a rerun."""
    case = _small_robust_case(tmp_path, published=False, lqg_target=None, exact_plant=False, check_substeps=2)
    runs = study_at_blas_threads(case, "robust", "robust_tree", (1, 2, 1), tmp_path)
    assert "/robust/1450/range_0/A" in runs[0] and "/robust/1450/range_0/interval_converged/high" in runs[0]
    assert not differences(runs)
