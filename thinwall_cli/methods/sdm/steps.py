"""Step maps of the semi-discretization (2.23–2.26) without inverting A_i.

Over one step the delayed term and the inputs are held constant, so
X_{i+1} = P_i X_i + V_i (Q_i X̄_delayed + B_i u_i) with P_i = e^{A_iΔt} and
V_i = ∫₀^Δt e^{A_i s} ds. The dissertation writes V_i = (e^{A_iΔt} − I) A_i⁻¹ (2.26), which
fails where A_i is singular (it is, at particular κ). Van Loan's block exponential

    expm([[A, G], [0, 0]] Δt) = [[P, V G], [0, I]]

gives P and V·G together for any A. Only V applied to the few columns G = [E_i, B_i] is
ever needed (Q_i = E_i F_iᵀ), so the exponential is (n + r + p)², not (2n)².
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thinwall_cli.methods.linalg import block_exponential
from thinwall_cli.plant.delay import PeriodicDelaySystem


@dataclass(frozen=True)
class StepMaps:
    """P_i (k, n, n), V_i E_i (k, n, r) and V_i B_i (k, n, p)."""

    P: np.ndarray
    VE: np.ndarray
    VB: np.ndarray


def step_maps(system: PeriodicDelaySystem) -> StepMaps:
    """Step maps of every step; the sub-steps of one segment share one exponential."""
    A, E, B = system.A, system.E, system.B
    G = np.concatenate([E, B], axis=2)
    segment = np.arange(len(A)) if system.segment is None else system.segment
    _, first, owner = np.unique(segment, return_index=True, return_inverse=True)
    P, VG = block_exponential(A[first], G[first], system.dt)
    r = E.shape[2]
    return StepMaps(P[owner], VG[owner][:, :, :r], VG[owner][:, :, r:])
