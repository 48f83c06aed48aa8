"""Monodromy over one period: the literal (2.25) form and the reduced-history form.

Both use the delayed-state approximation (2.22) X(t − T) ≈ w_a X_{i−k} + w_b X_{i−k+1}
(the dissertation takes w_a = w_b = ½).

Literal (reference). The state [X_i; X_{i−1}; …; X_{i−k}] of dimension (k+1)n and the step
matrix of (2.25): first block row [P_i, 0, …, 0, w_b V_iQ_i, w_a V_iQ_i], identity shift below.

Reduced (production). The past enters only through Q_i = E_i F_iᵀ, and F is k-periodic, so
step i reads X_{i−k} through F_i = F_{i−k} and X_{i−k+1} through F_i = F_{(i−k+1)−1}: every past
state is read through its own F_j and its predecessor's F_{j−1}. Keeping only
a_j = F_jᵀX_j and b_j = F_{j−1}ᵀX_j gives the state

    Z_i = [X_i; a_{i−1}, …, a_{i−k}; b_{i−1}, …, b_{i−k+1}]      (n + (2k − 1) r)

and the step X_{i+1} = P_i X_i + V_iE_i (w_a a_{i−k} + w_b b_{i−k+1}), then a, b shift in
a_i = F_iᵀX_i, b_i = F_{i−1}ᵀX_i. The literal state maps onto Z by a linear projection Π
that commutes with the steps (Z_{i+1} = R_i Π X̂_i = Π L_i X̂_i) and the literal step depends
on the history only through ΠX̂, so the two monodromies have the same non-zero eigenvalues.
For the tube 342 → 53 dimensions (n = 18, k = 18, r = 1).
"""
from __future__ import annotations

import numpy as np

from thinwall_cli.methods.sdm.steps import StepMaps, step_maps
from thinwall_cli.plant.delay import PeriodicDelaySystem


def literal_step_matrices(system: PeriodicDelaySystem, maps: StepMaps | None = None,
                          wa: float = 0.5, wb: float = 0.5) -> list[np.ndarray]:
    """The k dense step matrices 𝒜_i of (2.25), each ((k+1)n)²."""
    maps = maps or step_maps(system)
    k, n = system.steps, system.n
    N = (k + 1) * n
    out = []
    for i in range(k):
        S = maps.VE[i] @ system.F[i].T  # V_i Q_i
        M = np.zeros((N, N))
        M[:n, :n] = maps.P[i]
        M[:n, (k - 1) * n:k * n] += wb * S  # X_{i−k+1}
        M[:n, k * n:] += wa * S  # X_{i−k}
        M[n:, :k * n] = np.eye(k * n)
        out.append(M)
    return out


def literal_monodromy(system: PeriodicDelaySystem, wa: float = 0.5, wb: float = 0.5) -> np.ndarray:
    """Reference: product of the literal (2.25) step matrices over one period."""
    Phi = None
    for M in literal_step_matrices(system, wa=wa, wb=wb):
        Phi = M if Phi is None else M @ Phi
    return Phi


def reduced_layout(system: PeriodicDelaySystem) -> dict[str, slice]:
    """Row blocks of the reduced state: X, a (a_{i−1} … a_{i−k}), b (b_{i−1} … b_{i−k+1})."""
    n, k, r = system.n, system.steps, system.rank
    return {"X": slice(0, n), "a": slice(n, n + k * r), "b": slice(n + k * r, n + (2 * k - 1) * r)}


def reduced_step(system: PeriodicDelaySystem, maps: StepMaps, i: int, Z: np.ndarray,
                 wa: float = 0.5, wb: float = 0.5, u: np.ndarray | None = None) -> np.ndarray:
    """Apply step i of the reduced map to Z (D,) or to the columns of Z (D, c)."""
    n, k, r = system.n, system.steps, system.rank
    X = Z[:n]
    a = Z[n:n + k * r]
    b = Z[n + k * r:]
    delayed = wa * a[(k - 1) * r:] + wb * b[(k - 2) * r:]
    X_new = maps.P[i] @ X + maps.VE[i] @ delayed
    if u is not None:
        X_new = X_new + maps.VB[i] @ u
    a_i = system.F[i].T @ X
    b_i = system.F[i - 1].T @ X  # F is periodic: F_{−1} = F_{k−1}
    return np.concatenate([X_new, a_i, a[:(k - 1) * r], b_i, b[:(k - 2) * r]])


def reduced_monodromy(system: PeriodicDelaySystem, wa: float = 0.5, wb: float = 0.5,
                      maps: StepMaps | None = None) -> np.ndarray:
    """Production: the reduced-history monodromy, (n + (2k−1)r)², same non-zero spectrum."""
    maps = maps or step_maps(system)
    return reduced_monodromies(maps.P[None], maps.VE[None], system.F, wa, wb)[0]


def reduced_monodromies(P: np.ndarray, VE: np.ndarray, F: np.ndarray, wa: float = 0.5,
                        wb: float = 0.5) -> np.ndarray:
    """Reduced-history monodromies of a batch of systems sharing F: P (K, k, n, n),
    VE (K, k, n, r), F (k, n, r) → (K, D, D), D = n + (2k−1)r.

    Equal to the product of the `reduced_step` maps, assembled without forming them: since
    the delay is one period, every delayed value read during the period is an entry of the
    initial history Z_0 (a_{i−k} in a-slot k−1−i, b_{i−k+1} in b-slot k−2−i), except
    b_0 = F_{k−1}ᵀX_0 read by the last step. Only the X rows are propagated,
    X_{i+1} = P_i X_i + V_iE_i(delayed), and the history rows of the result are
    a_j = F_jᵀX_j, b_j = F_{j−1}ᵀX_j, collected as the X_j pass.
    """
    K, k, n, _ = P.shape
    r = F.shape[2]
    D = n + (2 * k - 1) * r
    a0, b0 = n, n + k * r
    X = np.zeros((K, n, D))
    X[:, :, :n] = np.eye(n)
    out = np.empty((K, D, D))
    b_last = F[k - 1].T @ X[0]  # b_0 = F_{k−1}ᵀ X_0 (X_0 is the same for the whole batch)
    for i in range(k):
        # a_i = F_iᵀ X_i fills a-slot k−1−i of the result; b_i = F_{i−1}ᵀ X_i b-slot k−1−i
        sa = a0 + (k - 1 - i) * r
        out[:, sa:sa + r] = np.einsum("nr,knd->krd", F[i], X)
        if i > 0:
            sb = b0 + (k - 1 - i) * r
            out[:, sb:sb + r] = np.einsum("nr,knd->krd", F[i - 1], X)
        X = P[:, i] @ X
        ca = a0 + (k - 1 - i) * r
        X[:, :, ca:ca + r] += wa * VE[:, i]
        if i < k - 1:
            cb = b0 + (k - 2 - i) * r
            X[:, :, cb:cb + r] += wb * VE[:, i]
        else:
            X += wb * VE[:, i] @ b_last
    out[:, :n] = X
    return out


def compact_monodromies(P: np.ndarray, VE: np.ndarray, F: np.ndarray, wa: float = 0.5,
                        wb: float = 0.5) -> np.ndarray:
    """The reduced-history monodromies with fewer history slots: the same non-zero
    spectrum, for eigenvalues only (`reduced_monodromies` keeps the layout of
    `reduced_layout`, which the lifted models use).

    b_j = F_{j−1}ᵀX_j equals a_j = F_jᵀX_j wherever F_{j−1} = F_j: inside an element pass of
    m sub-steps, and everywhere for a single-segment model (the 1-DOF reference). Only the
    b_j at the other steps j ∈ J are kept, so D = n + (k + |J|)r instead of n + (2k − 1)r
    (the 1-DOF at k = 144: 146 instead of 289; the tube at m = 4: 107 instead of 161); a
    read of b_{j−k} for j ∉ J reads a_{j−k}. The same projection argument as for the
    reduced form gives the same non-zero eigenvalues (tests/test_sdm.py)."""
    K, k, n, _ = P.shape
    r = F.shape[2]
    slot = {j: t for t, j in enumerate(j for j in range(1, k) if not np.array_equal(F[j - 1], F[j]))}
    D = n + (k + len(slot)) * r
    a0, b0 = n, n + k * r
    X = np.zeros((K, n, D))
    X[:, :, :n] = np.eye(n)
    out = np.empty((K, D, D))
    b_last = F[k - 1].T @ X[0]  # b_0 = F_{k−1}ᵀ X_0, read by the last step
    for i in range(k):
        sa = a0 + (k - 1 - i) * r  # a_i of the result; a_{i−k} read by step i
        out[:, sa:sa + r] = np.einsum("nr,knd->krd", F[i], X)
        if i in slot:
            sb = b0 + slot[i] * r
            out[:, sb:sb + r] = np.einsum("nr,knd->krd", F[i - 1], X)
        X = P[:, i] @ X
        X[:, :, sa:sa + r] += wa * VE[:, i]
        if i < k - 1:  # b_{j−k}, j = i + 1: its own slot, or a_{j−k}
            j = i + 1
            cb = b0 + slot[j] * r if j in slot else a0 + (k - 1 - j) * r
            X[:, :, cb:cb + r] += wb * VE[:, i]
        else:
            X += wb * VE[:, i] @ b_last
    out[:, :n] = X
    return out


def reduced_monodromy_stepwise(system: PeriodicDelaySystem, wa: float = 0.5, wb: float = 0.5) -> np.ndarray:
    """The same monodromy as the plain product of the `reduced_step` maps (for tests)."""
    maps = step_maps(system)
    D = system.n + (2 * system.steps - 1) * system.rank
    Phi = np.eye(D)
    for i in range(system.steps):
        Phi = reduced_step(system, maps, i, Phi, wa, wb)
    return Phi


def spectral_radius(M: np.ndarray) -> float:
    """Largest eigenvalue magnitude (dense eigenvalues; the matrices here are small)."""
    return float(np.max(np.abs(np.linalg.eigvals(M))))
