"""Matrix functions shared by the methods: a batched matrix exponential, the Van Loan
block exponential (no inverse of A) and polynomial evaluation."""
from __future__ import annotations

import numpy as np
from scipy.linalg import matrix_balance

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


def block_exponential(A: np.ndarray, G: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{AΔt}, ∫₀^Δt e^{As} ds · G) for stacked A (..., n, n) and G (..., n, q)."""
    n, q = A.shape[-1], G.shape[-1]
    M = np.zeros(A.shape[:-2] + (n + q, n + q), dtype=np.result_type(A, G, float))
    M[..., :n, :n] = A * dt
    M[..., :n, n:] = G * dt
    X = expm_batched(M)
    return X[..., :n, :n], X[..., :n, n:]


def polyval(c: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Σ_k c_k w^k for each w (one matrix product: Vandermonde × coefficients; real
    coefficients at complex points as two real products)."""
    V = np.vander(np.asarray(w), len(c), increasing=True)
    flat = c.reshape(len(c), -1)
    out = V.real @ flat + 1j * (V.imag @ flat) if np.isrealobj(flat) and np.iscomplexobj(V) else V @ flat
    return out.reshape(len(V), *c.shape[1:])
