"""The semi-discretization engine against published numbers and its own reference forms."""
import numpy as np
import pytest
from scipy.linalg import expm

from thinwall_cli.methods.linalg import block_exponential
from thinwall_cli.methods.sdm.isolated import (
    closed_loop_map,
    isolated_lift,
    isolated_monodromy,
    isolated_steps,
)
from thinwall_cli.methods.sdm.lifting import lifted_system
from thinwall_cli.methods.sdm.monodromy import (
    literal_monodromy,
    literal_step_matrices,
    reduced_monodromy,
    spectral_radius,
)
from thinwall_cli.methods.sdm.steps import step_maps
from thinwall_cli.plant.adapters import plant_variant
from thinwall_cli.plant.arm import ArmParameters
from thinwall_cli.plant.delay import PeriodicDelaySystem
from thinwall_cli.plant.periodic import delay_system

MATHIEU_RHO = 0.6129923199095035  # ẍ + ẋ + (1 + 0.1 cos πt) x = 0.5 x(t − 2), Insperger & Stépán
ARM = ArmParameters(20.0, 0.5, 3e4, 1e6, 5e6, 1.0, 89.44, 31.62, 1e-3)


def mathieu(k):
    T = 2.0
    t = (np.arange(k) + 0.5) * T / k  # (2.21): matrices at the middle of each step
    A = np.zeros((k, 2, 2))
    A[:, 0, 1] = 1.0
    A[:, 1, 0] = -(1 + 0.1 * np.cos(np.pi * t))
    A[:, 1, 1] = -1.0
    E = np.tile([[0.0], [0.5]], (k, 1, 1))
    F = np.tile([[1.0], [0.0]], (k, 1, 1))
    return PeriodicDelaySystem(A, E, F, np.zeros((k, 2, 0)), T)


def test_delayed_mathieu_converges_to_published_multiplier():
    ks = [20, 40, 80, 160]
    err = [abs(spectral_radius(reduced_monodromy(mathieu(k))) - MATHIEU_RHO) for k in ks]
    assert all(b < a for a, b in zip(err, err[1:]))
    assert err[-1] < 1e-6
    assert 3.5 < err[-2] / err[-1] < 4.5  # second order in Δt


def test_reduced_and_literal_monodromy_agree_on_mathieu():
    s = mathieu(30)
    assert spectral_radius(reduced_monodromy(s)) == pytest.approx(spectral_radius(literal_monodromy(s)), abs=1e-12)


def test_batched_exponential_matches_scipy():
    from thinwall_cli.methods.linalg import expm_batched

    rng = np.random.default_rng(3)
    stack = rng.normal(size=(6, 9, 9)) * np.array([0.01, 0.3, 1, 3, 5, 8])[:, None, None]
    d = np.geomspace(1, 1e4, 9)  # badly scaled states (positions vs velocities of a stiff arm)
    stack = stack * d[:, None] / d[None, :]
    ref = np.array([expm(a) for a in stack])
    got = expm_batched(stack)
    # compare in the balanced coordinates, where both are well conditioned
    err = (got - ref) / d[:, None] * d[None, :]
    scale = np.abs(ref / d[:, None] * d[None, :]).max(axis=(1, 2))
    assert np.all(np.abs(err).max(axis=(1, 2)) <= 1e-11 * scale)


def test_assembled_reduced_monodromy_equals_the_product_of_its_steps(tube_plants):
    from thinwall_cli.methods.sdm.monodromy import reduced_monodromy_stepwise

    for s in (mathieu(12), delay_system(tube_plants["passive_arm"], 4e4, 1.0, 60 / 900, 2)):
        a, b = reduced_monodromy(s, 0.3, 0.7), reduced_monodromy_stepwise(s, 0.3, 0.7)
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_compact_monodromy_has_the_reduced_ones_nonzero_spectrum(tube_plants):
    """Fewer history slots where b_j = a_j (inside an element pass; everywhere for the 1-DOF
    model): the same non-zero eigenvalues as the reduced form, on the tube at m = 1 (no slot
    saved) and m = 3, and on the 1-DOF at k = 72."""
    from thinwall_cli.methods.sdm.monodromy import (
        compact_monodromies,
        reduced_monodromies,
    )
    from thinwall_cli.methods.sdm.steps import step_maps
    from thinwall_cli.plant.periodic import sdof_plant

    cases = [(delay_system(tube_plants["passive_arm"], 4e4, 1.0, 60 / 900, m), 18 + 18 * m + 17)
             for m in (1, 3)]
    cases.append((delay_system(sdof_plant(1.0, 1e5, 0.02), 2e4, 1.0, 60 / 700, 36), 2 + 72))
    for s, dim in cases:
        maps = step_maps(s)
        full = reduced_monodromies(maps.P[None], maps.VE[None], s.F, 0.5, 0.5)[0]
        small = compact_monodromies(maps.P[None], maps.VE[None], s.F, 0.5, 0.5)[0]
        assert small.shape == (dim, dim)
        za, zb = np.linalg.eigvals(full), np.linalg.eigvals(small)
        big = np.abs(za).max()
        za, zb = za[np.abs(za) > 1e-8 * big], zb[np.abs(zb) > 1e-8 * big]
        assert len(za) == len(zb)
        assert np.abs(zb[:, None] - za[None, :]).min(axis=1).max() < 1e-9 * big


def test_block_exponential_matches_closed_form_and_survives_singular_A():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(4, 4))
    G = rng.normal(size=(4, 2))
    P, VG = block_exponential(A, G, 0.3)
    assert np.allclose(P, expm(0.3 * A))
    assert np.allclose(VG, (expm(0.3 * A) - np.eye(4)) @ np.linalg.solve(A, G))  # (2.26)
    S = np.array([[0.0, 1.0], [0.0, 0.0]])  # singular: V = ∫ e^{Ss} ds = [[Δt, Δt²/2], [0, Δt]]
    _, V = block_exponential(S, np.eye(2), 0.5)
    assert np.allclose(V, [[0.5, 0.125], [0.0, 0.5]])


@pytest.fixture(scope="module")
def tube_plants(paper_work):
    return {v: plant_variant(paper_work, v, ARM) for v in ("no_arm", "passive_arm")}


@pytest.mark.parametrize("variant", ["no_arm", "passive_arm"])
@pytest.mark.parametrize("kappa,rpm,substeps", [(2e4, 900, 1), (8e4, 1450, 1), (3e4, 600, 2)])
def test_reduced_map_has_the_literal_spectral_radius_on_the_tube(tube_plants, variant, kappa, rpm, substeps):
    s = delay_system(tube_plants[variant], kappa, 1.0, 60 / rpm, substeps)
    red = reduced_monodromy(s)
    assert red.shape[0] == s.n + 2 * s.steps - 1  # 53 for n = 18, k = 18
    assert abs(spectral_radius(red) - spectral_radius(literal_monodromy(s))) < 1e-10


def test_lifted_lti_reproduces_stepwise_simulation(tube_plants):
    """Simulate (2.25)/(3.3) step by step from a random history with random inputs and compare
    with the lifted LTI model over three revolutions."""
    s = delay_system(tube_plants["passive_arm"], 3e4, 1.0, 60 / 900, 1)
    k, n = s.steps, s.n
    rng = np.random.default_rng(7)
    hist = rng.normal(size=(k + 1, n)) * 1e-5  # X_0, X_{−1}, …, X_{−k}
    u = rng.normal(size=(3, k, 3))  # F_a, F_c0, pre-load per step
    steps = literal_step_matrices(s)
    maps = step_maps(s)
    Xhat = hist.ravel()
    y_step = []
    for rev in range(3):
        for i in range(k):
            Xhat = steps[i] @ Xhat
            Xhat[:n] += maps.VB[i] @ u[rev, i]
            y_step.append(s.F[(i + 1) % k, :, 0] @ Xhat[:n])
    # lifted: Z_0 = Π X̂_0
    X = hist
    a = [s.F[-j % k, :, 0] @ X[j] for j in range(1, k + 1)]
    b = [s.F[(-j - 1) % k, :, 0] @ X[j] for j in range(1, k)]
    Z = np.concatenate([X[0], a, b])
    sys = lifted_system(s)
    assert sys.dt == pytest.approx(60 / 900) and sys.nstates == n + 2 * k - 1
    ys = []
    for rev in range(3):
        Z = sys.A @ Z + sys.B @ u[rev].ravel()
        ys.append(sys.C @ Z)
    assert np.allclose(Z[:n], Xhat[:n], rtol=1e-10, atol=1e-12 * np.abs(Xhat[:n]).max())
    # the lifted output is the revolution's tool displacements y_0 … y_{k−1}; the stepwise
    # y_step[j] is y at the start of step j+1
    stepwise = np.concatenate([[s.F[0, :, 0] @ hist[0]], y_step])[: 3 * k].reshape(3, k)
    assert np.allclose(np.array(ys), stepwise, rtol=1e-9, atol=1e-12 * np.abs(stepwise).max())


def test_kappa_isolated_lft_reproduces_its_stepwise_monodromy(tube_plants):
    p = tube_plants["passive_arm"]
    steps = isolated_steps(p.A0, p.b_actuator, p.e, p.f, 60 / 1450)
    lift = isolated_lift(steps)
    for kappa in (1e4, 5e4):
        a = np.sort(np.abs(np.linalg.eigvals(closed_loop_map(lift, kappa))))
        b = np.sort(np.abs(np.linalg.eigvals(isolated_monodromy(steps, kappa))))
        assert np.allclose(a, b, atol=1e-10)
    # the LFT (5.17) as a StateSpace, closed with λ = −κ z (μ = 1), gives the same map
    G = lift.plant()
    k = lift.C_r.shape[0]
    kappa = 2e4
    A, B, C, D = G.A, G.B, G.C, G.D
    Bl, Cz, Dzl = B[:, :k], C[:k], D[:k, :k]
    closed = A + Bl @ np.linalg.solve(np.eye(k) + kappa * Dzl, -kappa * Cz)
    assert np.allclose(np.sort(np.abs(np.linalg.eigvals(closed))),
                       np.sort(np.abs(np.linalg.eigvals(closed_loop_map(lift, kappa)))), atol=1e-10)
    # with no cutting the κ-isolated map is the plain revolution map of the plant
    assert spectral_radius(isolated_monodromy(steps, 0.0)) == pytest.approx(
        spectral_radius(reduced_monodromy(delay_system(p, 0.0, 1.0, 60 / 1450, 1))), abs=1e-10)


def test_pbh_lifted_tube_is_stabilizable_through_the_actuator(tube_plants):
    """Ch. 4.1: at an unstable κ the unstable modes of the lifted passive-arm model are
    controllable from the actuator force; a minimal realisation keeps them."""
    import control

    from thinwall_cli.methods.pbh import pbh_stabilizable

    s = delay_system(tube_plants["passive_arm"], 2e5, 1.0, 60 / 900, 1)
    G = lifted_system(s)
    k = s.steps
    Ba = G.B[:, 0::3]  # F_a of every step (inputs are F_a, F_c0, pre-load per step)
    res = pbh_stabilizable(G.A, Ba)
    assert res.unstable_eigenvalues.size > 0 and res.stabilizable
    assert not pbh_stabilizable(G.A, np.zeros_like(Ba)).stabilizable
    # PBH measure vanishes for a mode that B cannot reach: a decoupled unstable extra state
    A2 = np.block([[G.A, np.zeros((G.nstates, 1))], [np.zeros((1, G.nstates)), 1.5 * np.eye(1)]])
    assert not pbh_stabilizable(A2, np.vstack([Ba, np.zeros((1, k))])).stabilizable
    M = control.minreal(control.ss(G.A, Ba, G.C, 0, dt=G.dt), verbose=False)
    assert M.nstates <= G.nstates
    big = lambda a: np.sort(np.abs(np.linalg.eigvals(a)))[::-1][: res.unstable_eigenvalues.size]  # noqa: E731
    assert np.allclose(big(M.A), np.abs(res.unstable_eigenvalues[np.argsort(-np.abs(res.unstable_eigenvalues))]), rtol=1e-6)


def test_arm_static_stiffness_matches_series_springs(paper_work):
    """Steady state of (2.18) under a constant tool force F: the arm acts on the wall as the
    springs K2, K4, K3 in series to ground; check against the modal static compliances."""
    from thinwall_cli.plant.periodic import tube_plant

    km = paper_work.modes.truncate(paper_work.keep)  # the FE modes (phi), not the part at the contacts
    i = 3
    tool = np.array([c.tool_row() @ km.phi for c in paper_work.contacts])
    arm = np.array([c.arm_row() @ km.phi for c in paper_work.contacts])
    p = tube_plant(km, tool, arm, ARM)
    x = np.linalg.solve(p.A0[i], -p.e[i] * 8.0)  # steady state: 0 = A0 X + e F
    g = lambda a, b: np.sum(a * b / km.omega2)  # noqa: E731  modal static compliance between points
    k_arm = 1.0 / (1 / ARM.K2 + 1 / ARM.K4 + 1 / ARM.K3)
    # y_t = g_tt F − g_ta k y_a,  y_a = g_at F − g_aa k y_a
    y_a = g(arm[i], tool[i]) * 8.0 / (1 + g(arm[i], arm[i]) * k_arm)
    y_t = g(tool[i], tool[i]) * 8.0 - g(tool[i], arm[i]) * k_arm * y_a
    m = km.n_modes
    assert p.f[i] @ x == pytest.approx(y_t, rel=1e-10)
    assert arm[i] @ x[:m] == pytest.approx(y_a, rel=1e-10)
    # the arm frame x2 and actuator x3 carry the same force through K3 and K4
    assert ARM.K3 * x[2 * m] == pytest.approx(ARM.K4 * (x[2 * m + 2] - x[2 * m]), rel=1e-10)


def test_detached_arm_changes_nothing(paper_work):
    """K2 = C2 = 0: the arm is decoupled, so the monodromy's spectrum is the tube's plus the
    arm's own free decay over one revolution, ρ = max(ρ_tube, ρ(e^{A_arm T}))."""
    from dataclasses import replace

    free = replace(ARM, K2=0.0, C2=0.0)
    T = 60 / 900
    m = paper_work.kept_modes.n_modes
    for kappa in (1e4, 6e4):
        ra = spectral_radius(reduced_monodromy(delay_system(plant_variant(paper_work, "no_arm", None), kappa, 1.0, T, 1)))
        plant = plant_variant(paper_work, "passive_arm", free)
        rb = spectral_radius(reduced_monodromy(delay_system(plant, kappa, 1.0, T, 1)))
        r_arm = spectral_radius(expm(plant.A0[0][2 * m:, 2 * m:] * T))
        assert rb == pytest.approx(max(ra, r_arm), rel=1e-9)


@pytest.mark.parametrize("substeps", [1, 3])
def test_vectorised_scan_equals_one_kappa_at_a_time(tube_plants, substeps):
    """The batched, chunked monitor equals the monodromy of `delay_system` one κ at a time."""
    from dataclasses import replace

    from thinwall_cli.methods.sdm.lobes import SemiDiscretized

    plant = tube_plants["passive_arm"]
    speed = SemiDiscretized(plant, 1.0, substeps).at_speed(1200)
    speed = replace(speed, max_elements=3 * (18 + 2 * 18 * substeps - 1) ** 2)  # in chunks
    kappas = np.array([0.0, 3e3, 2e4, 7e4, 3e5])
    one = np.array([spectral_radius(reduced_monodromy(delay_system(plant, k, 1.0, 60 / 1200, substeps, inputs=False)))
                    for k in kappas])
    many = np.array([np.max(np.abs(z)) for z in speed.multipliers(kappas)])
    assert np.allclose(many, one, rtol=1e-12, atol=0)


def test_vectorised_isolated_scan_equals_one_kappa_at_a_time(tube_plants):
    from dataclasses import replace

    from thinwall_cli.methods.sdm.lobes import Isolated

    p = tube_plants["passive_arm"]
    speed = replace(Isolated(p, 1.0, 2).at_speed(1450), max_elements=2 * (18 + 36) ** 2)
    steps = isolated_steps(np.repeat(p.A0, 2, axis=0), p.b_actuator, np.repeat(p.e, 2, axis=0),
                           np.repeat(p.f, 2, axis=0), 60 / 1450)
    kappas = np.array([0.0, 3e3, 2e4, 7e4])
    one = np.array([spectral_radius(isolated_monodromy(steps, k)) for k in kappas])
    many = np.array([np.max(np.abs(z)) for z in speed.multipliers(kappas)])
    assert np.allclose(many, one, rtol=1e-12, atol=0)


def test_pbh_tests_the_whole_eigenspace_of_a_repeated_eigenvalue():
    from thinwall_cli.methods.pbh import pbh_stabilizable

    one_input = np.array([[1.0], [1.0]])
    repeated = pbh_stabilizable(np.diag([1.3, 1.3]), one_input)
    assert not repeated.stabilizable and list(repeated.dimensions) == [2]
    assert pbh_stabilizable(np.diag([1.3, 1.3]), np.eye(2)).stabilizable
    assert pbh_stabilizable(np.diag([1.3, 1.2]), one_input).stabilizable  # distinct: one input suffices
    # a rotated repeated eigenvalue (not diagonal in the coordinates) is caught too
    Q = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    A = Q @ np.diag([1.5, 1.5, 0.5]) @ Q.T
    assert not pbh_stabilizable(A, Q[:, :1] + Q[:, 1:2]).stabilizable
    assert pbh_stabilizable(A, Q[:, :2]).stabilizable


# --- the time-invariant plant: counts on the step characteristic (methods/sdm/invariant.py) -------

def _one_step_roots(kind, kappa, k, rpm):
    """The step roots λ of the 1-DOF semi-discretizations, from the dense one-step maps
    (independent of the characteristic polynomial): ch. 2 the literal (2.25) step matrix,
    ch. 5 the κ-isolated step on [X_i; y_{i−1} … y_{i−k}] written out here."""
    from thinwall_cli.plant.periodic import sdof_plant

    p = sdof_plant(1.0, 1e5, 0.02)
    T = 60 / rpm
    if kind == "sdm":
        return np.linalg.eigvals(literal_step_matrices(delay_system(p, kappa, 1.0, T, k // 2, inputs=False))[0])
    n = 2
    P, SB = block_exponential(p.A0[:1], p.e[:1, :, None], T / k)
    P, SB = P[0], SB[0, :, 0]
    G = np.zeros((n + k, n + k))
    G[:n, :n] = P - kappa * np.outer(SB, p.f[0])
    G[:n, n + k - 1] = kappa * SB  # μ = 1: + κμ S B_2 y_{i−k}
    G[n, :n] = p.f[0]
    G[n + 1:, n:n + k - 1] = np.eye(k - 1)
    return np.linalg.eigvals(G)


@pytest.mark.parametrize("kind", ["sdm", "isolated"])
@pytest.mark.parametrize("k,rpm", [(18, 300), (18, 2000), (144, 300), (144, 1500)])
def test_invariant_counts_equal_the_one_step_eigenvalues(kind, k, rpm):
    """The argument principle on u = A − λ^{−k}B counts the step roots outside |λ| = 1 and
    outside |λ| = 0.8^{−1/k} (|z| > 1.25) as the dense one-step eigenvalues do, from below
    the first crossing to 2e6 N/m (up to 68 of 146 roots unstable)."""
    from thinwall_cli.methods.sdm.invariant import InvariantProblem
    from thinwall_cli.plant.periodic import sdof_plant

    p = sdof_plant(1.0, 1e5, 0.02)
    make = InvariantProblem.sdm if kind == "sdm" else InvariantProblem.isolated
    args = (p.A0[0], p.e[0], p.f[0], 1.0, 60 / rpm / k, k) + (((0.5, 0.5),) if kind == "sdm" else ())
    prob = make(*args)
    for kappa in np.geomspace(1e3, 2e6, 12):
        lam = _one_step_roots(kind, kappa, k, rpm)
        assert prob.unstable_count(kappa).count == np.sum(np.abs(lam) > 1.0)
        assert prob.unstable_count(kappa, radius=0.8).count == np.sum(np.abs(lam) ** k > 1.25)


def test_invariant_step_roots_are_the_compact_monodromy_multipliers():
    """z = λ^k: the k-th powers of the one-step roots are the production (compact) monodromy's
    multipliers at moderate κ (where the dense product is well conditioned)."""
    from thinwall_cli.methods.sdm.lobes import SemiDiscretized
    from thinwall_cli.plant.periodic import sdof_plant

    p = sdof_plant(1.0, 1e5, 0.02)
    k, rpm, kappa = 36, 900, 2e4
    z = SemiDiscretized(p, 1.0, k // 2).at_speed(rpm).multipliers(np.array([kappa]))[0]
    lam = _one_step_roots("sdm", kappa, k, rpm)
    big = np.sort_complex(lam[np.abs(lam) > 0.9] ** k)
    zz = np.sort_complex(z[np.abs(z) > 0.9 ** k])
    assert len(big) == len(zz) and np.allclose(big, zz, atol=1e-9)


@pytest.mark.parametrize("kind", ["sdm", "isolated"])
def test_invariant_search_equals_the_monitored_search(kind):
    """The count search on the characteristic and the dense-multiplier monitor find the same
    first loss of stability (rtol 1e-6) and multiplier angle, k = 18 and 36."""
    from thinwall_cli.methods.sdm.lobes import Isolated, SemiDiscretized
    from thinwall_cli.methods.search import KappaScan
    from thinwall_cli.plant.periodic import sdof_plant

    p = sdof_plant(1.0, 1e5, 0.02)
    scan = KappaScan(2e6, 1e2, 60, 1e-6, crossings="first")
    Model = SemiDiscretized if kind == "sdm" else Isolated
    for k in (18, 36):
        for rpm in (300, 820, 1760, 2900):
            speed = Model(p, 1.0, k // 2).at_speed(rpm)
            assert speed.invariant is not None
            a, b = speed.search(scan), speed.monitored_search(scan)
            assert a.kappa_crit == pytest.approx(b.kappa_crit, rel=2e-6)
            assert a.theta_crit == pytest.approx(b.theta_crit, abs=1e-4)


def test_invariant_stable_set_and_count_function_agree_with_one_step_counts():
    """``crossings: edges`` and ``all`` at k = 72, 500 rpm: between consecutive reported
    crossings the one-step eigenvalues count what the search says."""
    from thinwall_cli.methods.sdm.lobes import SemiDiscretized
    from thinwall_cli.methods.search import KappaScan
    from thinwall_cli.plant.periodic import sdof_plant

    p = sdof_plant(1.0, 1e5, 0.02)
    k, rpm = 72, 500
    speed = SemiDiscretized(p, 1.0, k // 2).at_speed(rpm)
    for mode in ("edges", "all"):
        res = speed.search(KappaScan(5e5, 1e2, 40, 1e-6, crossings=mode))
        assert res.certified and len(res.crossings) >= 1
        edges = np.concatenate([[0.0], res.crossings, [5e5]])
        counts = np.concatenate([[res.count_at_zero], res.counts_after])
        for lo, hi, n in zip(edges[:-1], edges[1:], counts):
            mid = np.sqrt(max(lo, 1.0) * hi)
            got = int(np.sum(np.abs(_one_step_roots("sdm", mid, k, rpm)) > 1.0))
            if mode == "all":
                assert got == n
            else:
                assert (got == 0) == (n == 0)


def test_complex_step_kappa_derivative_of_the_sdm_characteristic():
    from thinwall_cli.methods.sdm.invariant import InvariantProblem
    from thinwall_cli.plant.periodic import sdof_plant

    p = sdof_plant(1.0, 1e5, 0.02)
    prob = InvariantProblem.sdm(p.A0[0], p.e[0], p.f[0], 1.0, 60 / 1000 / 72, 72, (0.5, 0.5))
    lam = np.exp(1j * np.linspace(0.1, 3.0, 7))
    kappa, h = 3e4, 1e-3
    _, _, uk = prob.evaluate(kappa, lam)
    up, um = (prob.evaluate(kappa + s * h, lam)[0] for s in (1, -1))
    assert np.allclose(uk, (up - um) / (2 * h), rtol=1e-6)


def test_the_stable_set_among_many_multipliers_near_the_circle_is_certified():
    """1-DOF (2 kg, 3e5 N/m, ζ = 0.03), the ch. 2 SDM at k = 36, 300 rpm, the stable set to
    2e6 N/m: at high κ many step multipliers lie near the circle, so the rate is high
    throughout long intervals; split only from their faster end, those took more than the
    search's 200 rounds and the speed was left uncertified (found on such a variant of
    configs/paper/fig_5_6.yaml). Certified, with the first-crossing search's κ_crit."""
    from dataclasses import replace

    from thinwall_cli.methods.boundary import Fixed, speed_result
    from thinwall_cli.methods.sdm.lobes import SemiDiscretized
    from thinwall_cli.methods.search import KappaScan
    from thinwall_cli.plant.periodic import sdof_plant

    model = SemiDiscretized(sdof_plant(2.0, 3e5, 0.03), 1.0, Fixed(18), weights=(0.5, 0.5))
    scan = KappaScan(2e6, 1e2, 60, 1e-6)
    edges, first = speed_result(model, 300.0, scan), speed_result(model, 300.0, replace(scan, crossings="first"))
    assert edges.certified and first.certified and edges.checked_to == 2e6
    assert edges.kappa_crit == pytest.approx(first.kappa_crit, rel=1e-9)
