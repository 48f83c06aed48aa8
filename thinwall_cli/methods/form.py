"""The form a cut leaves: the periodic steady deflection of the wall under the tool.

Once the transients have died out, a stable cut under the constant force F_c0 repeats every
revolution: X(t + T) = X(t), so the delayed displacement equals the present one and the
cutting law F = F_c0 − κ(y − μ y(t − T)) becomes F = F_c0 − κ(1 − μ) y. On segment j the
state obeys Ẋ = (A0_j − κ(1 − μ) e_j f_jᵀ) X + e_j F_c0: with the augmented exponential
exp([[A_j, e_j F_c0], [0, 0]] τ) the segment maps are X ↦ Φ_j X + γ_j, the revolution's
X_0 = Φ X_0 + Γ gives X_0 = (I − Φ)⁻¹ Γ, and the form at position j is y = f_jᵀ X at the
middle of segment j (the tool at that position's angle; ``at`` = 0: where the lifted
controller's sensor reads it, at the start of the pass, as fig 4.4's cut surface). Exact: no discretization beyond
the matrix exponential. At low speed each segment settles to its static equilibrium and the
form tends to the static deflection F_c0 f_jᵀ(−A_j⁻¹)e_j (tests/test_pass.py).
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from thinwall_cli.plant.periodic import PeriodicPlant


def periodic_form(plant: PeriodicPlant, kappa: float, overlap: float, period: float, static_force: float,
                  at: float = 0.5) -> np.ndarray:
    """The steady form (m, positive: the wall pushed away from the tool, material left) at
    each of the plant's P positions, at κ (N/m), μ = ``overlap``, revolution ``period`` (s)
    and F_c0 = ``static_force`` (N), read at the fraction ``at`` of each segment (0.5: its
    middle; 0: its start)."""
    if not 0.0 <= at <= 1.0:
        raise ValueError(f"at must be in [0, 1], got {at}")
    P, n = plant.positions, plant.n
    tau = period / P
    half, full = [], []
    for j in range(P):
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = plant.A0[j] - kappa * (1.0 - overlap) * np.outer(plant.e[j], plant.f[j])
        M[:n, n] = plant.e[j] * static_force
        if at == 0.5:
            h = expm(M * tau / 2)
            half.append(h)
            full.append(h @ h)
        else:
            half.append(expm(M * tau * at))
            full.append(expm(M * tau))
    Phi, Gamma = np.eye(n), np.zeros(n)
    for S in full:
        Phi, Gamma = S[:n, :n] @ Phi, S[:n, :n] @ Gamma + S[:n, n]
    X = np.linalg.solve(np.eye(n) - Phi, Gamma)
    out = np.empty(P)
    for j in range(P):
        mid = half[j][:n, :n] @ X + half[j][:n, n]
        out[j] = plant.f[j] @ mid
        X = full[j][:n, :n] @ X + full[j][:n, n]
    return out
