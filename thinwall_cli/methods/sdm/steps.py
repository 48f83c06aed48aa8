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
from scipy.linalg import matrix_balance

from thinwall_cli.plant.delay import PeriodicDelaySystem

# Higham (2005), "The scaling and squaring method for the matrix exponential revisited":
# the [13/13] Padé coefficients and the 1-norm bound θ13 below which it needs no scaling
_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
           129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
           40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def expm_batched(A: np.ndarray) -> np.ndarray:
    """e^A for a stack (..., n, n) of real or complex matrices at once: shared diagonal balancing, Padé [13/13], squaring.

    scipy.linalg.expm treats a stack one matrix at a time; for the 18 small step matrices
    of a revolution that overhead dominates. The stack is balanced by one diagonal
    similarity D (from the element-wise largest entries; the plant's stiff arm rows make
    the raw 1-norm 10³–10⁴ times the spectral radius), exponentiated with the scaling each
    matrix needs, and scaled back: e^A = D e^{D⁻¹AD} D⁻¹. Tested against scipy.
    """
    A = np.asarray(A)
    A = A.astype(complex if np.iscomplexobj(A) else float, copy=False)
    if A.ndim == 2:
        return expm_batched(A[None])[0]
    _, (d, _) = matrix_balance(np.abs(A).reshape(-1, *A.shape[-2:]).max(axis=0), permute=False, separate=True)
    B = A / d[:, None] * d[None, :]
    norms = np.abs(B).sum(axis=-2).max(axis=-1)
    # one scaling per matrix: a stack mixing small and large κ would otherwise square all
    # of them as often as the largest needs
    s = np.where(norms > _THETA13, np.ceil(np.log2(np.maximum(norms, 1e-300) / _THETA13)), 0).astype(int)
    B = B / (2.0 ** s)[..., None, None]
    b = _PADE13
    eye = np.eye(B.shape[-1])
    B2 = B @ B
    B4 = B2 @ B2
    B6 = B4 @ B2
    U = B @ (B6 @ (b[13] * B6 + b[11] * B4 + b[9] * B2) + b[7] * B6 + b[5] * B4 + b[3] * B2 + b[1] * eye)
    V = B6 @ (b[12] * B6 + b[10] * B4 + b[8] * B2) + b[6] * B6 + b[4] * B4 + b[2] * B2 + b[0] * eye
    R = np.linalg.solve(V - U, V + U)
    flat, sf = R.reshape(-1, *R.shape[-2:]), s.reshape(-1)
    for j in range(int(sf.max()) if sf.size else 0):
        sel = sf > j
        flat[sel] = flat[sel] @ flat[sel]
    return flat.reshape(R.shape) * d[:, None] / d[None, :]


@dataclass(frozen=True)
class StepMaps:
    """P_i (k, n, n), V_i E_i (k, n, r) and V_i B_i (k, n, p)."""

    P: np.ndarray
    VE: np.ndarray
    VB: np.ndarray


def block_exponential(A: np.ndarray, G: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{AΔt}, ∫₀^Δt e^{As} ds · G) for stacked A (..., n, n) and G (..., n, q)."""
    n, q = A.shape[-1], G.shape[-1]
    M = np.zeros(A.shape[:-2] + (n + q, n + q), dtype=np.result_type(A, G, float))
    M[..., :n, :n] = A * dt
    M[..., :n, n:] = G * dt
    X = expm_batched(M)
    return X[..., :n, :n], X[..., :n, n:]


def step_maps(system: PeriodicDelaySystem) -> StepMaps:
    """Step maps of every step; the sub-steps of one segment share one exponential."""
    A, E, B = system.A, system.E, system.B
    G = np.concatenate([E, B], axis=2)
    segment = np.arange(len(A)) if system.segment is None else system.segment
    _, first, owner = np.unique(segment, return_index=True, return_inverse=True)
    P, VG = block_exponential(A[first], G[first], system.dt)
    r = E.shape[2]
    return StepMaps(P[owner], VG[owner][:, :, :r], VG[owner][:, :, r:])
