"""Lifting the periodic semi-discretized system to an LTI system over one revolution (3.4–3.6).

Over one period the reduced-history map (sdm.monodromy) is Z_{i+1} = R_i Z_i + G_i u_i, so

    Z_{i+k} = A_rev Z_i + B_rev [u_i; u_{i+1}; …; u_{i+k−1}],
    A_rev = R_{k−1}⋯R_0,   B_rev = [R_{k−1}⋯R_1 G_0, …, R_{k−1} G_{k−2}, G_{k−1}]   (3.4, 3.5)

and the outputs of the revolution just completed, y_j = F_jᵀ X_j (j = 0 … k−1; for the tube
the radial displacement under the tool as it passes each element, (3.6)), are the a-history
entries of Z_{i+k}: ỹ = C_rev Z_{i+k} with D = 0. The result is a discrete StateSpace with
dt = T whose state is the reduced state (n + (2k−1)r) instead of the (k+1)n of (3.5).
"""
from __future__ import annotations

import control
import numpy as np

from thinwall_cli.methods.sdm.monodromy import reduced_layout, reduced_step
from thinwall_cli.methods.sdm.steps import step_maps
from thinwall_cli.plant.delay import PeriodicDelaySystem


def lifted_matrices(system: PeriodicDelaySystem, wa: float = 0.5, wb: float = 0.5):
    """(A_rev, B_rev, C_rev) of the lifted system; B_rev has k·p columns, step-major."""
    maps = step_maps(system)
    k, n, r, p = system.steps, system.n, system.rank, system.B.shape[2]
    D = n + (2 * k - 1) * r
    A = np.eye(D)
    B = np.zeros((D, k * p))
    for i in range(k):
        A = reduced_step(system, maps, i, A, wa, wb)
        B = reduced_step(system, maps, i, B, wa, wb)
        B[:n, i * p:(i + 1) * p] += maps.VB[i]
    a = reduced_layout(system)["a"]
    C = np.zeros((k * r, D))
    for j in range(k):  # a-block holds a_{k−1} first … a_0 last
        C[j * r:(j + 1) * r, a.start + (k - 1 - j) * r: a.start + (k - j) * r] = np.eye(r)
    return A, B, C


def lifted_system(system: PeriodicDelaySystem, wa: float = 0.5, wb: float = 0.5) -> control.StateSpace:
    """The lifted LTI model as a discrete python-control StateSpace (dt = period)."""
    A, B, C = lifted_matrices(system, wa, wb)
    return control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])), dt=system.period)
