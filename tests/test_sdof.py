"""The 1-DOF reference (ch. 5.2): closed form = Nyquist; both discretizations converge to it."""
import numpy as np
import pytest
from scipy.optimize import brentq

from thinwall_cli.methods.boundary import KappaScan, boundary_at_speed
from thinwall_cli.methods.sdm.lobes import Isolated, SemiDiscretized
from thinwall_cli.methods.sdof import Sdof, closed_form_kappa, nyquist_kappa
from thinwall_cli.plant.periodic import sdof_plant

SD = Sdof(1.0, 1e5, 0.02)
PLANT = sdof_plant(1.0, 1e5, 0.02)
SPEEDS = [400.0, 1000.0, 2000.0, 3000.0]


def test_closed_form_matches_nyquist_construction():
    for rpm in np.linspace(300, 3000, 40):
        T = 60 / rpm
        assert nyquist_kappa(SD, T) == pytest.approx(closed_form_kappa(SD, T), rel=1e-8)


def test_closed_form_stops_at_the_last_lobe_that_can_be_lowest():
    """The closed form stops at the first lobe whose chatter frequency is past
    ω_n √(1 + 2ζ); the lowest of 200 lobes found one by one is the same κ, for light and
    heavy damping and speeds from 100 to 6000 rpm."""
    from thinwall_cli.methods.sdof import _lobe_phase, closed_form_boundary

    for zeta in (0.005, 0.02, 0.1):
        sd = Sdof(1.0, 1e5, zeta)
        wn = sd.omega_n
        for rpm in np.linspace(100, 6000, 25):
            T = 60.0 / rpm
            every = []
            for j in range(int(np.floor(wn * T / (2 * np.pi))), 200):
                h = lambda w: w * T - 2 * np.pi * j - _lobe_phase(sd, w)  # noqa: E731
                if h(wn * (1 + 1e-12)) < 0:
                    hi = 2 * wn
                    while h(hi) < 0:
                        hi *= 2
                    every.append(-1.0 / (2 * np.real(sd.frf(brentq(h, wn * (1 + 1e-12), hi, xtol=1e-14 * wn)))))
            assert closed_form_boundary(sd, T)[0] == pytest.approx(min(every), rel=1e-12), (zeta, rpm)


def test_minimum_of_the_lobes_is_2k_zeta_1_plus_zeta():
    kappas = [closed_form_kappa(SD, 60 / rpm) for rpm in np.linspace(1600, 1950, 400)]
    assert min(kappas) == pytest.approx(SD.minimum_kappa(), rel=1e-4)
    assert min(kappas) >= SD.minimum_kappa() * (1 - 1e-9)


def test_nyquist_handles_partial_overlap():
    # μ < 1 is more stable than full overlap at every speed
    for rpm in SPEEDS:
        assert nyquist_kappa(SD, 60 / rpm, overlap=0.5) > nyquist_kappa(SD, 60 / rpm)


def discretized_kappa(model, rpm, exact):
    """The method's crossing of the branch that is critical in the closed form: Brent on
    ρ − 1 around the exact value (these tests are about the discretization, not the search)."""
    speed = model.at_speed(rpm)
    g = lambda k: np.max(np.abs(speed.multipliers(np.array([k]))[0])) - 1  # noqa: E731
    return brentq(g, 0.6 * exact, 1.6 * exact, rtol=1e-10)


@pytest.mark.parametrize("rpm", SPEEDS)
def test_chapter2_discretization_converges_to_closed_form(rpm):
    exact = closed_form_kappa(SD, 60 / rpm)
    err = [discretized_kappa(SemiDiscretized(PLANT, 1.0, k // 2), rpm, exact) / exact - 1 for k in (36, 72, 288)]
    assert abs(err[0]) > abs(err[1]) > abs(err[2])
    assert abs(err[2]) < 0.005


@pytest.mark.parametrize("rpm", SPEEDS)
def test_kappa_isolated_discretization_converges_to_closed_form(rpm):
    """First order in Δt (λ is held from the start of each step, (5.7)): the error halves
    with k, and the Richardson limit 2κ(2k) − κ(k) lies within 0.5 % of the exact lobe."""
    exact = closed_form_kappa(SD, 60 / rpm)
    kap = [discretized_kappa(Isolated(PLANT, 1.0, k // 2), rpm, exact) for k in (144, 288, 576)]
    err = [k / exact - 1 for k in kap]
    assert abs(err[0]) > abs(err[1]) > abs(err[2])
    assert abs((2 * kap[2] - kap[1]) / exact - 1) < 0.005


def test_search_at_fixed_substeps_agrees_with_brent_on_the_critical_branch():
    """The certified search on a k = 72 SDM finds the same first crossing."""
    rpm = 1000
    exact = closed_form_kappa(SD, 60 / rpm)
    model = SemiDiscretized(PLANT, 1.0, 36)
    b = boundary_at_speed(model, rpm, KappaScan(3 * exact, 1e2, 24, 1e-8))
    assert b.kappa_crit == pytest.approx(discretized_kappa(model, rpm, exact), rel=1e-7)


def test_converged_substeps_meet_their_error_estimate():
    """`substeps: auto` = Richardson on m, 2m: the stored estimate bounds the actual error
    against the closed form (within a factor 2); a tolerance the sub-step cap cannot reach
    is reported as not certified, with the estimate, instead of passing silently."""
    from thinwall_cli.methods.boundary import Converged

    rpm = 1000
    exact = closed_form_kappa(SD, 60 / rpm)
    scan = KappaScan(3 * exact, 1e2, 24, 1e-7)
    b = boundary_at_speed(SemiDiscretized(PLANT, 1.0, Converged(5e-3)), rpm, scan)
    assert b.certified and b.error_estimate <= 5e-3
    assert abs(b.kappa_crit / exact - 1) <= 2 * b.error_estimate
    tight = boundary_at_speed(SemiDiscretized(PLANT, 1.0, Converged(1e-3, max_substeps=64)), rpm, scan)
    assert not tight.certified and tight.error_estimate > 1e-3 and tight.substeps == 64
