"""Stabilisability of the lifted model by the PBH eigenvector test (ch. 4.1).

A discrete system (A, B) is stabilisable when every eigenvalue with |λ| ≥ 1 is controllable.
As in the dissertation: the left eigenvector w of each unstable eigenvalue must have a
non-zero product with B (Popov–Belevitch–Hautus). The measure reported per unstable
eigenvalue is ‖wᴴB‖ / (‖w‖ ‖B‖), invariant to the scaling of the inputs (the actuator
columns of B_rev are of order 1e-7 m/N against O(1) entries of A_rev, so the rank form
σ_min[λI − A, B] would be dominated by units). For a repeated unstable eigenvalue the
eigenvectors of its eigenspace are tested one by one, which is sufficient only when the
eigenvalue is not defective; none of the shipped cases has one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla


@dataclass(frozen=True)
class PBHResult:
    unstable_eigenvalues: np.ndarray
    controllability: np.ndarray  # ‖wᴴB‖ / (‖w‖ ‖B‖) per unstable eigenvalue
    tolerance: float

    @property
    def stabilizable(self) -> bool:
        return bool(np.all(self.controllability > self.tolerance))


def pbh_stabilizable(A: np.ndarray, B: np.ndarray, tolerance: float = 1e-8, margin: float = 0.0) -> PBHResult:
    """PBH test of the eigenvalues of A with |λ| ≥ 1 − margin against the input matrix B."""
    lam, W = sla.eig(A, left=True, right=False)
    sel = np.abs(lam) >= 1.0 - margin
    normB = np.linalg.norm(B, 2)
    w = W[:, sel]
    measure = (np.linalg.norm(w.conj().T @ B, axis=1) / (np.linalg.norm(w, axis=0) * normB)
               if normB > 0 else np.zeros(int(sel.sum())))
    return PBHResult(lam[sel], measure, tolerance)
