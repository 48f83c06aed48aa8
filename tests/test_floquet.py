"""Exact Floquet stability (delay = period) against published numbers, closed forms, the
semi-discretization's converged limit and an independent time simulation."""

import numpy as np
import pytest
from scipy.optimize import brentq

from thinwall_cli.methods.boundary import KappaScan, boundary_at_speed, speed_result
from thinwall_cli.methods.exact.problem import (
    FloquetProblem,
    multiplier_near,
    smooth_psi,
)
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.methods.sdm.lobes import SemiDiscretized
from thinwall_cli.methods.sdof import Sdof, closed_form_boundary
from thinwall_cli.part.build import build_workpiece
from thinwall_cli.part.files import load_case
from thinwall_cli.plant.adapters import arm_of, plant_variant
from thinwall_cli.plant.periodic import sdof_plant

from .conftest import CONFIGS
from .test_sdm import MATHIEU_RHO
from .test_tube_dde import simulated_growth

SD = Sdof(1.0, 1e5, 0.02)


@pytest.fixture(scope="module")
def fig41():
    case = load_case(CONFIGS / "paper" / "fig_4_1.yaml").case
    work = build_workpiece(case)
    return {v: plant_variant(work, v, arm_of(case)) for v in ("no_arm", "passive_arm")}


def test_delayed_mathieu_multiplier_to_published_digits():
    """ẍ + ẋ + (1 + 0.1 cos πt)x = 0.5 x(t − 2): smooth A(t), Ψ(z) by DOP853, secant on z."""
    A = lambda t: np.array([[0.0, 1.0], [-(1 + 0.1 * np.cos(np.pi * t)), -1.0]])  # noqa: E731
    B = lambda t: np.array([[0.0, 0.0], [0.5, 0.0]])  # noqa: E731
    z = multiplier_near(lambda z: smooth_psi(A, B, 2.0, z), 0.6)
    assert abs(abs(z) - MATHIEU_RHO) < 1e-9


@pytest.mark.parametrize("rpm", [400, 1000, 2200, 3000])
def test_sdof_exact_boundary_and_chatter_frequency_equal_closed_form(rpm):
    kappa, omega = closed_form_boundary(SD, 60 / rpm)
    b = boundary_at_speed(Exact(sdof_plant(1.0, 1e5, 0.02)), rpm, KappaScan(3 * kappa, 1e2, 24, 1e-6))
    assert b.certified
    assert b.kappa_crit == pytest.approx(kappa, rel=1e-8)
    assert b.chatter_hz == pytest.approx(omega / (2 * np.pi), rel=1e-8)


def test_argument_principle_counts_are_the_closed_form_ones():
    """1-DOF at 1000 rpm: no unstable multiplier at κ = 0 or just below κ_crit, a complex pair
    just above it, and the count equals the closed-form lobes crossed (each adds a pair)."""
    T = 60 / 1000
    fp = FloquetProblem.from_plant(sdof_plant(1.0, 1e5, 0.02), T, 1.0)
    kappa, _ = closed_form_boundary(SD, T)
    assert fp.unstable_count(0.0).count == 0
    assert fp.unstable_count(kappa * (1 - 1e-6)).count == 0
    assert fp.unstable_count(kappa * (1 + 1e-6)).count == 2


def test_count_equals_fine_semi_discretization_on_random_kappa(fig41):
    rng = np.random.default_rng(3)
    plant = fig41["passive_arm"]
    for rpm, kappa in zip((700, 1450, 2300, 1100), 10 ** rng.uniform(3.5, 5.5, 4)):
        fp = FloquetProblem.from_plant(plant, 60 / rpm, 1.0)
        z = SemiDiscretized(plant, 1.0, 16).at_speed(rpm).multipliers(np.array([kappa]))[0]
        assert np.min(np.abs(np.abs(z) - 1)) > 1e-2  # the fine SDM count is unambiguous here
        assert fp.unstable_count(kappa).count == int(np.sum(np.abs(z) > 1)), (rpm, kappa)


def _sdm_kappa_crit(plant, rpm, m, guess):
    speed = SemiDiscretized(plant, 1.0, m).at_speed(rpm)
    rho = lambda k: np.max(np.abs(speed.multipliers(np.array([k]))[0])) - 1  # noqa: E731
    return brentq(rho, 0.97 * guess, 1.03 * guess, rtol=1e-10)


@pytest.mark.parametrize("rpm", [1450, 2000, 2700])
def test_exact_equals_richardson_limit_of_semi_discretization(fig41, rpm):
    plant = fig41["no_arm"]
    exact = boundary_at_speed(Exact(plant), rpm, KappaScan(5e5, 1e2, 24, 1e-8)).kappa_crit
    k8, k16 = (_sdm_kappa_crit(plant, rpm, m, exact) for m in (8, 16))
    assert abs(k16 / exact - 1) > 2e-5  # SDM at m = 16 is still visibly off ...
    assert (k16 + (k16 - k8) / 3) / exact - 1 == pytest.approx(0, abs=1e-4)  # ... its limit is not


@pytest.mark.parametrize("variant,rpm", [("no_arm", 600), ("passive_arm", 900), ("passive_arm", 2100)])
def test_exact_boundary_separates_decay_from_growth_in_time_simulation(fig41, variant, rpm):
    """Independent RK4 of the DDE (no semi-discretization) 1 % either side of κ_crit (the
    growth rate is fitted over revolutions 80–160, after the faster-decaying modes faded)."""
    plant = fig41[variant]
    kc = boundary_at_speed(Exact(plant), rpm, KappaScan(5e5, 1e2, 24, 1e-6)).kappa_crit
    below, above = (simulated_growth(plant, f * kc, 60 / rpm, per_segment=40, revolutions=160, skip=80)
                    for f in (0.99, 1.01))
    assert below < 1 < above, (kc, below, above)


def test_exact_counts_find_the_boundary_a_coarse_semi_discretization_ranks_wrong(fig41):
    """Passive arm, 800 rpm: the k = 18 SDM puts its first crossing at 5.3e4 N/m, on a branch
    whose exact crossing is not the first (a search led by such a predictor would
    place crossings there). The count monitor needs no predictor: its κ_crit is certified by exact
    counts just below and above it, and agrees with the multipliers there."""
    plant, scan = fig41["passive_arm"], KappaScan(3e5, 1e2, 24, 1e-6, crossings="first")
    first_predicted = boundary_at_speed(SemiDiscretized(plant, 1.0, 1), 800, scan).kappa_crit
    good = boundary_at_speed(Exact(plant), 800, scan)
    assert good.certified and first_predicted > 1.2 * good.kappa_crit
    fp = FloquetProblem.from_plant(plant, 60 / 800, 1.0)
    kc = good.kappa_crit
    assert fp.unstable_count(kc * (1 - 1e-5)).count == 0 < fp.unstable_count(kc * (1 + 1e-5)).count


def test_taylor_patches_of_psi_equal_the_direct_product(fig41):
    """Counts and Newton evaluate Ψ from a few Taylor patches per speed; on the unit circle
    and just off it they equal the product of matrix exponentials to 1e-10 of its size, at
    random κ up to 6e5 — also at 400 rpm, where the coarse patches are too ill-conditioned
    at high κ and the guard must pick finer ones (without it: errors up to 1e3)."""
    rng = np.random.default_rng(3)
    for rpm in (400, 1000):
        fp = FloquetProblem.from_plant(fig41["passive_arm"], 60 / rpm, 1.0)
        for kappa in np.exp(rng.uniform(np.log(1e3), np.log(6e5), 12)):
            z = np.exp(1j * rng.uniform(0, 2 * np.pi, 4)) * np.array([1.0, 1.0, 1.0005, 0.9995])
            series, direct = fp.psi_series(kappa, z), fp.psi(kappa, z)
            assert np.abs(series - direct).max() < 1e-10 * np.abs(direct).max(), (rpm, kappa)


def test_every_crossing_to_kappa_max_agrees_with_a_dense_exact_count(fig41):
    """Passive arm, 1500 rpm, κ to 6e5: the k = 18-like predictor puts the tube's
    near-degenerate crossing pairs into single brackets, 7–20 % high, and Newton from them
    alone misses half of the crossings (2 of 7, and two above κ_max). At 40 κ spread over
    the range, the exact count equals the count at κ = 0 plus the stored crossings below it,
    each with its direction and multiplicity."""
    r = speed_result(Exact(fig41["passive_arm"]), 1500, KappaScan(6e5, 1e2, 40, 1e-4, crossings="all"))
    assert r.certified and r.checked_to == 6e5 and len(r.crossings) >= 7 and r.count_at_zero == 0
    fp = FloquetProblem.from_plant(fig41["passive_arm"], 60 / 1500, 1.0)
    for kappa in np.geomspace(1e4, 6e5, 40):
        below = np.flatnonzero(r.crossings < kappa)
        expected = int(r.counts_after[below[-1]]) if below.size else 0
        assert fp.unstable_count(kappa).count == expected, kappa


def test_crossings_are_checked_as_high_as_double_precision_resolves_the_count(fig41):
    """No arm, 300 rpm: at κ = 6e5 the revolution is long enough that the multipliers span
    more than double precision and the count is unresolvable; the crossings are checked to
    3e5 (stored as checked_to), κ_crit far below that stays certified."""
    fp = FloquetProblem.from_plant(fig41["no_arm"], 60 / 300, 1.0)
    with pytest.raises(ArithmeticError):
        fp.unstable_count(6e5)
    r = speed_result(Exact(fig41["no_arm"]), 300, KappaScan(6e5, 1e2, 40, 1e-4))
    assert 1e5 < r.checked_to < 6e5 and r.certified and r.kappa_crit < 3e4
    fp.unstable_count(r.checked_to)  # resolvable
    assert fp.unstable_count(r.kappa_crit * 0.999).count == 0 < fp.unstable_count(r.kappa_crit * 1.001).count


def _rotations(pairs, T=1.0):
    """A FloquetProblem without cutting whose multipliers are the pairs r e^{±iα}."""
    n = 2 * len(pairs)
    A = np.zeros((n, n))
    for i, (r, a) in enumerate(pairs):
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = np.array([[np.log(r), -a], [a, np.log(r)]]) / T
    return FloquetProblem(A[None], np.zeros((1, n)), np.zeros((1, n)), np.array([T]), 0.0)


@pytest.mark.parametrize("pairs, naive_fails", [([(1.0001, 1.0), (1.0001, 1.0 + 1e-5)], True),
                                                ([(1.0001, 1.0), (0.9999, 1.0 + 1e-5)], False),
                                                ([(1 + 1e-6, 2.0), (1 + 1e-6, 2.0 + 1e-7), (0.5, 0.3)], True)])
def test_count_resolves_multipliers_clustered_at_the_circle(pairs, naive_fails):
    """Multipliers 1e-4 … 1e-6 from the circle, 1e-5 … 1e-7 apart in angle: the count's
    log-derivative sampling closes in on them. A fixed 25-sample count reads two pairs just
    outside as none (their phase sweeps add to 2π inside one step); a pair on either side
    cancels and fools neither."""
    fp = _rotations(pairs)
    expected = 2 * sum(r > 1 for r, _ in pairs)
    assert fp.unstable_count(1.0).count == expected
    w = np.exp(1j * np.linspace(0, np.pi, 25))
    h = np.linalg.det(np.eye(fp.n) - w[:, None, None] * fp.psi(1.0, 1 / w))
    assert (round(np.sum(np.angle(h[1:] / h[:-1])) / np.pi) != expected) == naive_fails


def test_two_missed_crossings_whose_counts_cancel_are_found(fig41):
    """No arm, 2430 rpm, κ to 6e5: 7 crossings, one of them a gain of stability (−1). An
    earlier version kept 5: a loss and a gain it missed in one interval left that
    interval's end counts explained. The counts between consecutive crossings catch it;
    at 30 κ over the range the exact count equals the one the crossings imply."""
    r = speed_result(Exact(fig41["no_arm"]), 2430, KappaScan(6e5, 1e2, 40, 1e-4, crossings="all"))
    assert r.certified and r.checked_to == 6e5
    assert list(r.directions) == [1, 1, 1, 1, -1, 1, 1] and list(r.counts_after) == [2, 4, 6, 8, 6, 8, 10]
    fp = FloquetProblem.from_plant(fig41["no_arm"], 60 / 2430, 1.0)
    for kappa in np.geomspace(2e4, 6e5, 30):
        if np.min(np.abs(r.crossings / kappa - 1)) > 1e-3:
            before = np.flatnonzero(r.crossings < kappa)
            assert fp.unstable_count(kappa).count == (r.counts_after[before[-1]] if before.size else 0), kappa


def test_semi_discretized_search_keeps_a_narrow_window_in_a_later_bracket(fig41):
    """k = 18 SDM without the arm, 600 rpm: a window of 1 % (5.679e5 gain, 5.737e5 loss of
    stability, counts 8 → 10 → 8) lies in the monitor's last bracket. With brackets left
    25 % wide its Brent-and-count refinement lost it; narrowed to 5 % they are kept."""
    r = speed_result(SemiDiscretized(fig41["no_arm"], 1.0, 1), 600, KappaScan(6e5, 1e2, 40, 1e-4, crossings="all"))
    assert len(r.crossings) == 10 and list(r.directions[-3:]) == [1, 1, -1]
    assert r.crossings[-2] == pytest.approx(5.679e5, rel=1e-3) and r.crossings[-1] == pytest.approx(5.737e5, rel=1e-3)


def test_count_on_a_smaller_circle_counts_the_multipliers_beyond_its_radius():
    """`unstable_count(radius=ρ)` counts the multipliers with |z| > 1/ρ: on rotation pairs of
    known moduli 1.3, 2.5 and 0.7 it gives 4 beyond 1.25 (ρ = 0.8), 2 beyond 2 and 0
    beyond 4."""
    fp = _rotations([(1.3, 0.4), (2.5, 2.0), (0.7, 1.1)])
    assert [fp.unstable_count(1.0, radius=r).count for r in (1.0, 0.8, 0.5, 0.25)] == [4, 4, 2, 0]


def test_stable_set_to_twenty_times_the_stiffness_is_certified_on_the_1dof_model():
    """The 1-DOF model of configs/paper/fig_5_6.yaml, κ to 2e6 = 20 k: above κ_crit up to 20
    multipliers are unstable. The stable-set search needs only that the count cannot return
    to 0 there (counts on smaller circles, or Newton's unstable multipliers); with Newton
    alone it runs out of evaluations and leaves the speed uncertified.
    Its one edge equals the closed form."""
    scan = KappaScan(2e6, 1e2, 60, 1e-6)
    for rpm in (300, 1500):
        kappa, _ = closed_form_boundary(SD, 60 / rpm)
        r = speed_result(Exact(sdof_plant(1.0, 1e5, 0.02)), rpm, scan)
        assert r.certified and r.checked_to > 1e5 and len(r.crossings) == 1  # 300 rpm: counts resolve to 1.6e5
        assert r.crossings[0] == pytest.approx(kappa, rel=1e-8)


def test_segment_series_of_a_stiff_part_stop_at_the_rounding_floor_and_keep_its_accuracy():
    """The aluminium tube at 500 rpm (ρ(M_jT_j) ≈ 275): the segment series stop where the
    coefficients reach the exponentials' rounding noise (at most 32 terms; waiting for 1e-14
    took 128), and on the patch's circle they still give the segment exponentials to within
    a few times that floor of the largest entry."""
    from thinwall_cli.methods.exact.problem import rounding_floor
    from thinwall_cli.methods.linalg import expm_batched

    case = load_case(CONFIGS / "examples" / "alu_tube.yaml").case
    plant = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
    fp = FloquetProblem.from_plant(plant, 60 / 500, 1.0)
    for kb in (256.0, 65536.0):
        fp.segment_series(kb)
        C, _ = fp.__dict__["_segments"][kb]
        floor = rounding_floor(fp.exponents(np.full(2, kb), np.array([1.0, -1.0]), overlap=1.0))
        assert len(C) <= 32 and floor.max() > 1e-14
        v = np.exp(1j * np.linspace(0.0, np.pi, 7))
        direct = expm_batched(fp.exponents(np.full(len(v), kb), v, overlap=1.0))
        series = fp.segment_series(kb)(v)
        err = np.abs(series - direct).max(axis=(0, 2, 3)) / np.abs(direct).max(axis=(0, 2, 3))
        assert np.all(err < 10 * floor)


def test_multiplier_search_gives_up_inside_the_floor_only_after_its_first_steps():
    """z = λ(Ψ(z)) for Ψ(z) = 0.5 + 0.6 tanh(3(z − 0.5)): roots 0.5 (stable) and 1.0596. From
    0.6 the secant takes 7 evaluations to 0.5; with ``floor`` = 0.9 it is given up after 4. From
    0.7 and 0.8, inside the floor at the start, it still reaches the unstable root."""
    calls = []

    def psi(z):
        calls.append(z)
        return np.array([[0.5 + 0.6 * np.tanh(3 * (z - 0.5))]])

    assert abs(multiplier_near(psi, 0.6) - 0.5) < 1e-12 and len(calls) == 7
    calls.clear()
    assert np.isnan(multiplier_near(psi, 0.6, floor=0.9)) and len(calls) == 4
    for guess in (0.7, 0.8):
        z = multiplier_near(psi, guess, floor=0.9)
        assert abs(z - 1.0596305433176567) < 1e-12


def test_a_stalled_multiplier_search_returns_nan_not_its_last_iterate():
    """λ(z) = 0.05 + 1e17 (z − 1.5): from 1.5 the secant goes to 0.05, where g is −1.45e17, and
    back to 1.5 to the last bit, where g = −1.45 again: it stalls with its last iterate the
    guess itself. Taken as a multiplier of modulus 1.5 that held a count of unstable
    multipliers (a 1-DOF stable set at 1100 rpm did, with speed 0 from the same stall a step
    on). It, and a search that runs out of steps, must give NaN."""
    steep = lambda z: np.array([[0.05 + 1e17 * (z - 1.5)]], dtype=complex)  # noqa: E731
    assert np.isnan(multiplier_near(steep, 1.5))
    tanh = lambda z: np.array([[0.5 + 0.6 * np.tanh(3 * (z - 0.5))]])  # noqa: E731
    assert np.isnan(multiplier_near(tanh, 0.6, maxiter=3))
    assert abs(multiplier_near(tanh, 0.6) - 0.5) < 1e-12


def test_a_count_estimates_the_zeros_it_counts_from_its_own_samples():
    """h(w) = e^{2w} Π (1 − w/w_i) with zeros 0.5 e^{±i}, −0.3 and 0.9 inside the unit circle
    (one 0.1 from it) and 1.6 outside: the count's adaptive samples give the four inside to
    2 % (`zeros_inside`: moments of d log h, then Newton's identities), the one outside not."""
    from thinwall_cli.methods.counting import winding_samples

    inside = np.array([0.5 * np.exp(1j), 0.5 * np.exp(-1j), -0.3, 0.9])
    roots = np.concatenate([inside, [1.6]])

    def circle(phi):
        w = np.exp(1j * phi)
        logh = 2 * w + np.sum(np.log(1 - w[:, None] / roots), axis=1)
        rate = 1j * w * (2 + np.sum(1 / (w[:, None] - roots), axis=1))  # d log h/dφ
        return np.exp(1j * logh.imag), logh.real, rate, np.zeros(len(w))

    phi, count, _, _, _, zeros = winding_samples(circle, 12, 40, 4000, 1.0, estimate=8)
    assert count == 4 and len(zeros) == 4
    for w in inside:
        assert np.min(np.abs(np.array(zeros) - w)) < 0.02 * abs(w), (w, zeros)
    assert winding_samples(circle, 12, 40, 4000, 1.0, estimate=3)[5] == ()  # more than asked for: none


def test_a_patch_expected_to_need_too_many_terms_is_not_attempted(monkeypatch):
    """The same tube and speed: once the search's counts at 8e5 and 1e6 N/m have made the
    4^10 patch (256 terms), κ = 1.26e6 N/m expects 4 × 256 terms at 4^11, more than the
    1024 a speculative patch may have, so 4^11 is not tried; on a fresh problem it is tried
    (and fails). A climb's Newton (``build`` False) with no patch made is NaN at once: no
    secant on products of exponentials."""
    case = load_case(CONFIGS / "examples" / "alu_tube.yaml").case
    plant = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
    fresh, fp = (FloquetProblem.from_plant(plant, 60 / 500, 1.0) for _ in range(2))
    calls = []
    monkeypatch.setattr(FloquetProblem, "psi", lambda self, *a: calls.append(a) or np.eye(self.n)[None])
    assert np.isnan(fresh.multiplier(1.1e6, 1.05 + 0.3j, build=False)) and calls == []
    monkeypatch.undo()
    fp._ladder(7.97e5)
    assert fp._ladder(1.0037e6)[0] == 4.0 ** 10 and len(fp.patch(4.0 ** 10)) == 256
    fp._ladder(1.264e6)
    assert 4.0 ** 11 not in fp._patches
    fresh._ladder(1.264e6)
    assert isinstance(fresh._patches[4.0 ** 11], tuple)


def test_a_patch_that_fails_is_not_built_again(monkeypatch):
    """The aluminium tube with the arm at 500 rpm, κ = 1.26e6 N/m: the power of 4 above
    (4^11 ≈ 4.2e6) needs more Taylor terms than a speculative patch may have (1024). The
    failure is kept: asked again for the same terms it raises at once, for more it is
    tried again (2048 terms, stopped on its values' noise: Ψ there is ~1e97-1e113, which
    `_ladder` does not take for κ's circle)."""
    case = load_case(CONFIGS / "examples" / "alu_tube.yaml").case
    plant = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
    fp = FloquetProblem.from_plant(plant, 60 / 500, 1.0)
    fp._ladder(1.264e6)
    built, segments = [], FloquetProblem.segment_series
    monkeypatch.setattr(FloquetProblem, "segment_series", lambda self, *a, **k: built.append(a) or segments(self, *a, **k))
    for _ in range(2):
        with pytest.raises(ArithmeticError, match="1024 Taylor terms"):
            fp.patch(4.0 ** 11, max_terms=1024)
    assert built == []
    assert len(fp.patch(4.0 ** 11)) == 2048 and fp._noise[4.0 ** 11] > 0
    assert len(built) == 1
    ladder = fp._ladder(1.264e6)
    assert ladder is None or ladder[0] != 4.0 ** 11


def test_taylor_stops_at_the_rounding_noise_of_its_values():
    """e^{2w} I with noise of 4e-14 of its largest coefficient on every value: the tail never
    falls below 1e-14, but stops falling, so the coefficients are returned (to the noise),
    not an error after 4096 terms; without the noise the same 1e-14 is reached as before."""
    from math import factorial

    from thinwall_cli.methods.exact.problem import taylor

    rng = np.random.default_rng(1)
    exact = np.array([2.0 ** k / factorial(k) for k in range(64)])

    def f(w, noise):
        v = np.exp(2 * w)[:, None, None] * np.eye(3)
        return v + noise * 7.39 * (rng.standard_normal(v.shape) + 1j * rng.standard_normal(v.shape))

    C = taylor(lambda w: f(w, 4e-14))
    assert len(C) <= 64
    assert np.abs(C[:, 0, 0] - exact[:len(C)]).max() < 1e-12 * exact.max()
    with pytest.raises(ArithmeticError):
        taylor(lambda w: f(w, 4e-14), plateau=0.0)
    clean = taylor(lambda w: f(w, 0.0))
    assert np.abs(clean[:, 0, 0] - exact[:len(clean)]).max() < 1e-15 * exact.max()


def test_stiff_tube_speed_whose_revolution_is_noisy_is_certified():
    """The aluminium tube with the arm at 1055 rpm: its segments' norms multiply to 5e62
    against |Ψ| = 2.2, so Ψ's Taylor coefficients carry noise of 4e-14 at every N and every
    count there failed (not certified: nothing reported). Now certified, and its κ_crit is
    where a count on products of exponentials (no patch; the circle's samples refined until
    no phase step exceeds 1 rad) goes from 0 to 2."""
    case = load_case(CONFIGS / "examples" / "alu_tube.yaml").case
    plant = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
    res = speed_result(Exact(plant, 1.0), 1055.0, KappaScan(4e6, 1e3, 40, 1e-4, crossings="first"))
    assert res.certified and 5e5 < res.kappa_crit < 1e6
    fp = FloquetProblem.from_plant(plant, 60 / 1055, 1.0)
    assert direct_count(fp, res.kappa_crit * (1 - 1e-4)) == 0
    assert direct_count(fp, res.kappa_crit * (1 + 1e-4)) == 2


def direct_count(fp: FloquetProblem, kappa: float) -> int:
    """Unstable multipliers by the winding of h(w) = det(I − wΨ(1/w)) on products of
    exponentials (no Taylor patch), the circle's samples refined until no phase step
    exceeds 1 rad: an independent count."""
    def h(phi):
        w = np.exp(1j * phi)
        return np.linalg.det(np.eye(fp.n) - w[:, None, None] * fp.psi(np.full(len(w), kappa), 1.0 / w))

    phi = np.linspace(0, np.pi, 401)
    vals = h(phi)
    for _ in range(6):
        big = np.flatnonzero(np.abs(np.angle(vals[1:] / vals[:-1])) > 1.0)
        if not len(big):
            break
        new = (phi[big, None] + (phi[big + 1] - phi[big])[:, None] * np.arange(1, 8) / 8).ravel()
        order = np.argsort(np.concatenate([phi, new]))
        phi, vals = np.concatenate([phi, new])[order], np.concatenate([vals, h(new)])[order]
    steps = np.angle(vals[1:] / vals[:-1])
    assert np.abs(steps).max() <= 1.0
    return round(steps.sum() / np.pi)


def test_a_pair_straddling_minus_one_is_not_taken_for_rounding_noise():
    """Fig 4.2's passive arm at 1942.3 rpm, κ = 57 326.5 N/m: a conjugate pair near −1
    (θ ≈ 3.05) sits beside the last sample interval, [2.88, π], whose end rates (the rate at
    π is the pair's real part only) put every zero two steps away, and the trapezoid missed
    log h by 0.57: the count was taken for rounding noise, nothing above it was reported
    and the speed was not certified. Halving that interval once resolves it (0, as the
    products of exponentials say), and the speed's search is certified, its κ_crit where
    the independent count goes from 0 to 2."""
    case = load_case(CONFIGS / "paper" / "fig_4_2.yaml").case
    plant = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
    fp = FloquetProblem.from_plant(plant, 60 / 1942.3, 1.0)
    assert fp.unstable_count(57326.5).count == 0 == direct_count(fp, 57326.5)
    res = speed_result(Exact(plant, 1.0), 1942.3, KappaScan(6e5, 1e2, 40, 1e-4, crossings="first"))
    assert res.certified
    assert direct_count(fp, res.kappa_crit * (1 - 1e-4)) == 0
    assert direct_count(fp, res.kappa_crit * (1 + 1e-4)) == 2


def test_every_crossing_stops_below_a_bracket_double_precision_cannot_count():
    """The 1-DOF of fig 5.6 at 900 rpm, every crossing to 2e6 N/m: a count inside a bracket
    near 1e6 N/m is rounding noise. The search does not raise out of the speed: it
    reports the crossings below that bracket (counts 2, 4, 6, …), κ_crit the closed form's,
    and ``checked_to`` the bracket's lower end, below κ_max."""
    plant = sdof_plant(SD.mass, SD.stiffness, SD.damping_ratio)
    res = speed_result(Exact(plant, 1.0), 900.0, KappaScan(2e6, 1e2, 60, 1e-6, crossings="all"))
    assert res.certified
    assert res.kappa_crit == pytest.approx(closed_form_boundary(SD, 60 / 900)[0], rel=1e-10)
    assert res.crossings[-1] < res.checked_to < 2e6
    assert list(res.counts_after) == list(range(2, 2 * len(res.crossings) + 1, 2))


def test_classify_falls_back_to_counts_where_newton_loses_the_multiplier(monkeypatch, fig41):
    """Fig 4.1 without the arm at 1950 rpm, every crossing to 6e4 N/m (an unstable island:
    +1, −1, then +1), classified as usual and with every multiplier solve returning NaN (not
    taken as −1): the same directions, from the counts at κ(1 ± 1e-5)."""
    from thinwall_cli.methods.counting import Crossing

    res = speed_result(Exact(fig41["no_arm"], 1.0), 1950.0, KappaScan(6e4, 1e2, 40, 1e-8, crossings="all"))
    fp = FloquetProblem.from_plant(fig41["no_arm"], 60 / 1950, 1.0)
    cs = [Crossing(float(k), float(th), 0, 0) for k, th in zip(res.crossings, res.thetas)]
    assert [fp.classify(c).direction for c in cs] == list(res.directions)
    assert list(res.directions[:3]) == [1, -1, 1]
    monkeypatch.setattr(FloquetProblem, "multiplier", lambda self, *a, **k: complex(np.nan))
    assert [fp.classify(c).direction for c in cs] == list(res.directions)
