"""An independent check of the tube's periodic DDE and its semi-discretization: a direct
time simulation (RK4, method of steps on a fine grid, no semi-discretization) of
Ẋ = A_i(κ)X + Q_i X(t − T) with the contact switching every T/18, whose growth per
revolution must match the spectral radius of the converged monodromy."""
import numpy as np
import pytest

from thinwall_cli.methods.sdm.monodromy import reduced_monodromy, spectral_radius
from thinwall_cli.part.files import load_case
from thinwall_cli.plant.adapters import arm_of, plant_variant
from thinwall_cli.plant.periodic import delay_system

from .conftest import CONFIGS


def rk4_revolutions(plant, kappa, period, history, per_segment, held):
    """RK4 of Ẋ = A_p(κ)X + Q_p X(t − T) + held[p] on the fine grid (method of steps, μ = 1),
    ``history`` the N + 1 grid values of the first period; yields after every revolution the
    last period's states and the readings f_pᵀX at the start of each pass p. The caller may
    change ``held`` (P, n), the input held over each pass, between revolutions."""
    P = plant.positions
    h = period / (P * per_segment)
    N = P * per_segment
    ef = np.einsum("pi,pj->pij", plant.e, plant.f)
    A, Q = plant.A0 - kappa * ef, kappa * ef  # F = F_c0 − κ(y − y(t−T)), μ = 1
    buf = list(history)
    x = buf[-1].copy()
    while True:
        readings = np.empty(P)
        for j in range(N):
            p = j // per_segment
            if j % per_segment == 0:
                readings[p] = plant.f[p] @ x
            Ai, Qi, u = A[p], Q[p], held[p]
            d0, d1 = buf[-1 - N], buf[-N]  # X(t − T), X(t + h − T): on the grid
            dm = 0.5 * (d0 + d1)
            k1 = Ai @ x + Qi @ d0 + u
            k2 = Ai @ (x + 0.5 * h * k1) + Qi @ dm + u
            k3 = Ai @ (x + 0.5 * h * k2) + Qi @ dm + u
            k4 = Ai @ (x + h * k3) + Qi @ d1 + u
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            buf.append(x)
        buf = buf[-(N + 1):]
        yield buf, readings


def growth(norms, skip):
    """Growth per revolution: exp of the slope of log‖·‖ over revolutions ``skip`` … end."""
    return float(np.exp(np.polyfit(np.arange(skip, len(norms)), np.log(norms[skip:]), 1)[0]))


def simulated_growth(plant, kappa, period, per_segment=100, revolutions=80, skip=30):
    """Growth per revolution of the DDE state (the last period of X) from RK4: the slope of
    log‖state‖ over revolutions ``skip`` … end (the dominant multipliers come in pairs of
    nearly equal magnitude, so single-revolution ratios beat; the fit averages that out)."""
    N = plant.positions * per_segment
    history = np.random.default_rng(0).normal(size=(N + 1, plant.n))
    sim = rk4_revolutions(plant, kappa, period, history, per_segment, np.zeros((plant.positions, plant.n)))
    norms = [np.sqrt(sum(float(v @ v) for v in next(sim)[0])) for _ in range(revolutions)]
    return growth(norms, skip)


@pytest.fixture(scope="module")
def plant():
    case = load_case(CONFIGS / "paper" / "fig_4_1.yaml").case
    from thinwall_cli.part.build import build_workpiece

    return plant_variant(build_workpiece(case), "passive_arm", arm_of(case))


@pytest.mark.parametrize("kappa", [3e4, 5e4])
def test_time_simulation_matches_converged_semi_discretization(plant, kappa):
    T = 60 / 1450
    rho = spectral_radius(reduced_monodromy(delay_system(plant, kappa, 1.0, T, 32, inputs=False)))
    sim = simulated_growth(plant, kappa, T)
    assert sim == pytest.approx(rho, rel=3e-3)
    assert (sim > 1) == (rho > 1)
