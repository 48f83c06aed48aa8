"""Stabilisability of the lifted model by the Popov–Belevitch–Hautus test (ch. 4.1).

A discrete system (A, B) is stabilisable when rank[λI − A, B] = n for every eigenvalue with
|λ| ≥ 1; equivalently, for each such λ with left eigenspace W (wᴴA = λwᴴ for w ∈ W), the
matrix WᴴB has full row rank dim W. Testing one left eigenvector at a time is not enough
for a repeated eigenvalue: diag(1.3, 1.3) with one input has wᴴB ≠ 0 for each coordinate
eigenvector but cannot be stabilised.

Per unstable eigenvalue the eigenspace is the numerical null space of (A − λI)ᴴ: singular
values below ``rank_tol`` · ‖A‖ (default √ε, the accuracy of a computed double eigenvalue)
count as zero, so an exactly repeated eigenvalue perturbed by rounding is one 2-D
eigenspace, while the tube's near-degenerate pairs (split far above √ε) are two 1-D ones.
The measure is the dim W-th singular value of WᴴB (W orthonormal) over ‖B‖: invariant to the
scaling of the inputs (the actuator columns of B_rev are ~1e-7 m/N against O(1) entries of
A_rev, so σ_min[λI − A, B] would be dominated by units).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PBHResult:
    unstable_eigenvalues: np.ndarray   # one per eigenspace
    dimensions: np.ndarray             # dim W of each
    controllability: np.ndarray        # σ_dimW(WᴴB) / ‖B‖ per eigenspace
    tolerance: float

    @property
    def stabilizable(self) -> bool:
        return bool(np.all(self.controllability > self.tolerance))


def pbh_stabilizable(A: np.ndarray, B: np.ndarray, tolerance: float = 1e-8, margin: float = 0.0,
                     rank_tol: float = np.sqrt(np.finfo(float).eps)) -> PBHResult:
    """PBH test of every eigenspace of a discrete-time A with |λ| ≥ 1 − margin against B.

    Parameters
    ----------
    A : (n, n) array
        State matrix (discrete time: unstable means |λ| ≥ 1).
    B : (n, m) array
        Inputs.
    tolerance : float
        Relative σ_min(WᴴB)/‖B‖ below which an eigenspace counts as not reachable.
    margin : float
        Also test eigenvalues with 1 − margin ≤ |λ| < 1.
    rank_tol : float
        Relative tolerance (to ‖A‖) of the null space of (A − λI)ᴴ that spans W.

    Returns
    -------
    PBHResult
        Per tested eigenvalue (one per eigenspace): its dimension and the reachability
        measure σ_dimW(WᴴB)/‖B‖.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n = A.shape[0]
    lam = np.linalg.eigvals(A)
    normA = max(np.linalg.norm(A, 2), 1e-300)
    normB = np.linalg.norm(B, 2)
    seen, dims, measure = [], [], []
    for l in lam[np.abs(lam) >= 1.0 - margin]:
        if any(abs(l - s) <= rank_tol * normA for s in seen):
            continue
        _, sv, Vh = np.linalg.svd((A - l * np.eye(n)).conj().T)
        W = Vh.conj().T[:, sv <= rank_tol * normA]  # orthonormal left eigenspace (n, d)
        d = max(W.shape[1], 1)
        if W.shape[1] == 0:
            W = Vh.conj().T[:, -1:]
        s = np.linalg.svd(W.conj().T @ B, compute_uv=False) if normB > 0 else np.zeros(0)
        measure.append(float(s[d - 1] / normB) if s.size >= d else 0.0)
        seen.append(l)
        dims.append(d)
    return PBHResult(np.array(seen), np.array(dims, dtype=int), np.array(measure), tolerance)
