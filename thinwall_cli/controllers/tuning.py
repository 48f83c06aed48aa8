"""Output-derivative tuning of LQR and its Kalman dual (ch. 6), continuous or delta domain.

Unified notation (6.6): ρX = AX + Bu, y = CX, with ρ = d/dt (continuous) or the delta
operator δ = (q − 1)/Δ (discrete; a z-domain model maps by (7.15): A = (A_z − I)/Δ,
B = B_z/Δ, C = C_z).

**Regulator (6.8–6.24).** The inputs' derivatives u, ρu, …, ρ^{p−1}u become states and
v = ρ^p u the new input (6.9–6.11); the penalised output is ỹ = [y; ρy; …; ρ^N y] = C̃X̃ + D̃v
(6.12–6.14), where ρ^j y = CA^jX + Σ_l CA^{j−1−l}B ρ^l u; every term with l > p must vanish
(CA^{j−1−l}B = 0), otherwise ρ^j y would need input derivatives beyond v. The cost (6.16)

    J = S (X̃ᵀQ̃X̃ + vᵀR_p v + ỹᵀWỹ),    Q̃ = blkdiag(Q0, R_0, …, R_{p−1})

becomes a standard LQR by the change of variables (6.18–6.20): R_m = R_p + D̃ᵀWD̃,
k1 = R_m⁻¹D̃ᵀWC̃, v̂ = v + k1X̃, Q_m = Q̃ + k1ᵀR_p k1 + (C̃ − D̃k1)ᵀW(C̃ − D̃k1),
A_m = Ã − B̃k1; its gain K_lqr gives K̃ = K_lqr + k1 (6.21–6.24) with v = −K̃X̃.

**Delta-domain Riccati.** J = Δ Σ (xᵀQx + 2xᵀNu + uᵀRu) with δx = Ax + Bu is the z-domain
problem x⁺ = (I + ΔA)x + ΔBu with Q_z = ΔQ, R_z = ΔR, N_z = ΔN: the same P and the same
gain K. `delta_lqr` solves it so; as Δ → 0 the gain tends to the continuous one (tested).

**Estimator (6.29–6.82).** The Kalman filter is the dual LQR (table 6.1): state ξ, control a
(the filter's impulse response), system (Aᵀ, C2ᵀ, B1ᵀ, D21ᵀ), only the output g = B1ᵀξ + D21ᵀa
penalised by W. With a derivative weight the causal δg = (g(τ) − g(τ−1))/Δ adds the state
α(τ) = g(τ−1)/Δ (6.78–6.82), so the filter gains one state per noise channel. The result is
the predictor gain F (6.53, 6.76) and the filter gain M (6.69, 6.77).
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla


def _blkdiag(*blocks):
    blocks = [np.atleast_2d(np.asarray(b, dtype=float)) for b in blocks if np.size(b)]
    return sla.block_diag(*blocks) if blocks else np.zeros((0, 0))


def _sym(M):
    M = np.asarray(M, dtype=float)
    return 0.5 * (M + M.T)


def delta_from_z(A_z, B_z, dt):
    """(7.15): z-domain (A_z, B_z) → delta-domain (A, B) for sampling time Δ."""
    A_z = np.asarray(A_z, dtype=float)
    return (A_z - np.eye(A_z.shape[0])) / dt, np.asarray(B_z, dtype=float) / dt


def continuous_lqr(A, B, Q, R, N=None):
    """Continuous LQR gain K (u = −Kx) and Riccati solution P (python-control `lqr`)."""
    N = np.zeros((A.shape[0], B.shape[1])) if N is None else N
    K, P, _ = control.lqr(A, B, _sym(Q), _sym(R), N)  # bare matrices: the continuous ARE
    return np.asarray(K), np.asarray(P)


def delta_lqr(A, B, Q, R, dt, N=None):
    """Delta-domain LQR: the z-domain DARE with A_z = I + ΔA, B_z = ΔB, ΔQ, ΔR, ΔN.

    Returns (K, P) with the delta-domain control law δx = (A − BK)x.
    """
    n, m = B.shape
    N = np.zeros((n, m)) if N is None else N
    K, P, _ = control.dlqr(np.eye(n) + dt * A, dt * B, dt * _sym(Q), dt * _sym(R), dt * N)
    return np.asarray(K), np.asarray(P)


@dataclass(frozen=True)
class OutputDerivativeModel:
    """Extended system (6.9–6.14): ρX̃ = ÃX̃ + B̃v, ỹ = C̃X̃ + D̃v, X̃ = [X; u; …; ρ^{p−1}u]."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    n_plant: int
    n_inputs: int
    input_order: int
    output_order: int


def extend(A, B, C, output_order: int, input_order: int, tol: float = 1e-12) -> OutputDerivativeModel:
    """Build Ã, B̃, C̃, D̃ for ỹ = [y, ρy, …, ρ^N y] (N = ``output_order``) and v = ρ^p u."""
    A, B, C = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, C))
    n, m = B.shape
    q = C.shape[0]
    p = input_order
    if p < 1:
        raise ValueError("input_order must be at least 1 (v = ρ^p u)")
    N_ext = n + p * m
    At = np.zeros((N_ext, N_ext))
    At[:n, :n] = A
    At[:n, n:n + m] = B
    for l in range(p - 1):
        At[n + l * m:n + (l + 1) * m, n + (l + 1) * m:n + (l + 2) * m] = np.eye(m)
    Bt = np.zeros((N_ext, m))
    Bt[n + (p - 1) * m:, :] = np.eye(m)
    Ct = np.zeros(((output_order + 1) * q, N_ext))
    Dt = np.zeros(((output_order + 1) * q, m))
    scale = max(np.abs(C).max() * max(np.abs(B).max(), 1.0), 1e-300)
    powers = [np.eye(n)]
    for _ in range(output_order):
        powers.append(A @ powers[-1])
    for j in range(output_order + 1):
        rows = slice(j * q, (j + 1) * q)
        Ct[rows, :n] = C @ powers[j]
        for l in range(j):  # ρ^j y ∋ C A^{j−1−l} B ρ^l u
            coef = C @ powers[j - 1 - l] @ B
            if l < p:
                Ct[rows, n + l * m:n + (l + 1) * m] = coef
            elif l == p:
                Dt[rows] = coef
            elif np.abs(coef).max() > tol * scale * np.abs(powers[j - 1 - l]).max():
                raise ValueError(f"ρ^{j} y depends on ρ^{l} u (C A^{j - 1 - l} B ≠ 0) but v = ρ^{p} u: "
                                 "raise input_order or lower output_order")
    return OutputDerivativeModel(At, Bt, Ct, Dt, n, m, p, output_order)


@dataclass(frozen=True)
class TunedGain:
    """v = −K X̃ on the extended state: K = [K_x, K_0 … K_{p−1}] (6.24), the first n columns
    on the plant (and internal-model) states, the rest on u … ρ^{p−1}u."""

    K: np.ndarray
    P: np.ndarray
    model: OutputDerivativeModel
    k1: np.ndarray
    residual: float = float("nan")  # relative residual of the Riccati equation solved


def output_derivative_lqr(A, B, C, Q0, R_inputs, R_v, W, output_order: int, input_order: int = 1,
                          dt: float | None = None) -> TunedGain:
    """The output-derivative-weighted LQR of ch. 6.2 (continuous if ``dt`` is None, else delta).

    Parameters
    ----------
    A, B, C : plant in the unified domain (already delta-domain when ``dt`` is given);
        internal models (integrator, resonator) are part of A, B, C (see `with_integrator`).
    Q0 : (n, n) state weight.
    R_inputs : list of p weights (m × m or scalars) on u, ρu, …, ρ^{p−1}u.
    R_v : weight on v = ρ^p u (R_{n−1} of (6.16)).
    W : weights on y, ρy, …, ρ^N y: a vector of N+1 scalars (the same for every output) or
        the full diagonal ((N+1)·q,).
    """
    model = extend(A, B, C, output_order, input_order)
    m, q = model.n_inputs, np.atleast_2d(C).shape[0]
    if len(R_inputs) != input_order:
        raise ValueError(f"R_inputs needs {input_order} weights (u … ρ^{input_order - 1}u)")
    Rs = [np.eye(m) * r if np.ndim(r) == 0 else np.asarray(r) for r in R_inputs]
    Qt = _blkdiag(Q0, *Rs)
    Rp = np.eye(m) * R_v if np.ndim(R_v) == 0 else np.asarray(R_v, dtype=float)
    w = np.asarray(W, dtype=float).ravel()
    if w.size == output_order + 1:
        w = np.repeat(w, q)
    if w.size != (output_order + 1) * q:
        raise ValueError(f"W needs {output_order + 1} or {(output_order + 1) * q} values")
    Wm = np.diag(w)
    Ct, Dt = model.C, model.D
    Rm = Rp + Dt.T @ Wm @ Dt  # (6.18)
    k1 = np.linalg.solve(Rm, Dt.T @ Wm @ Ct)  # (6.19)
    Qm = Qt + k1.T @ Rp @ k1 + (Ct - Dt @ k1).T @ Wm @ (Ct - Dt @ k1)
    Am = model.A - model.B @ k1
    Bt = model.B
    if dt is None:
        K_lqr, P = continuous_lqr(Am, Bt, Qm, Rm)
        res = Am.T @ P + P @ Am - P @ Bt @ K_lqr + Qm
    else:
        K_lqr, P = delta_lqr(Am, Bt, Qm, Rm, dt)
        Az, Bz = np.eye(Am.shape[0]) + dt * Am, dt * Bt
        res = Az.T @ P @ Az - P - Az.T @ P @ Bz @ K_lqr + dt * Qm
    return TunedGain(K_lqr + k1, P, model, k1, float(np.abs(res).max() / max(np.abs(P).max(), 1e-300)))  # (6.23)


def with_integrator(A, B, C):
    """Augment ρx_i = −y (continuous or delta) for integral action: returns (A_a, B_a, C_a, B_r).

    In the delta domain x_i(k+1) = x_i(k) − Δ y(k) (the z-domain integrator of (7.13) with gain
    Δ, the same loop up to the weight q_i). B_r is the reference input (ρx_i = r − y).
    """
    A, B, C = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, C))
    n, m, q = A.shape[0], B.shape[1], C.shape[0]
    Aa = np.block([[A, np.zeros((n, q))], [-C, np.zeros((q, q))]])
    Ba = np.vstack([B, np.zeros((q, m))])
    Ca = np.hstack([C, np.zeros((q, q))])
    Br = np.vstack([np.zeros((n, q)), np.eye(q)])
    return Aa, Ba, Ca, Br


def with_resonator(A, B, C, omega: float):
    """Augment a resonator internal model per output: ρz1 = z2, ρz2 = −ω² z1 − y (6.2, end).

    Penalising z (through Q0) makes the regulator reject sinusoidal references or disturbances
    of frequency ω (rad/s) on y. Returns (A_a, B_a, C_a, B_r) like `with_integrator`.
    """
    A, B, C = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, C))
    n, m, q = A.shape[0], B.shape[1], C.shape[0]
    R = np.kron(np.eye(q), np.array([[0.0, 1.0], [-omega**2, 0.0]]))
    E = np.kron(np.eye(q), np.array([[0.0], [1.0]]))  # y enters the second resonator state
    Aa = np.block([[A, np.zeros((n, 2 * q))], [-E @ C, R]])
    Ba = np.vstack([B, np.zeros((2 * q, m))])
    Ca = np.hstack([C, np.zeros((q, 2 * q))])
    Br = np.vstack([np.zeros((n, q)), E])
    return Aa, Ba, Ca, Br


@dataclass(frozen=True)
class DualEstimator:
    """Kalman predictor/filter gains of the dual design (6.53, 6.69) for the (possibly
    extended) plant x⁺ = A x + B1 w, y = C2 x + D21 w."""

    F: np.ndarray
    M: np.ndarray
    P: np.ndarray
    A: np.ndarray
    B1: np.ndarray
    C2: np.ndarray
    D21: np.ndarray
    n_plant: int


def dual_estimator(A, B1, C2, D21, W, W_derivative=None, dt: float = 1.0) -> DualEstimator:
    """Discrete Kalman filter by the dual output-weighted LQR (6.44–6.77).

    Parameters
    ----------
    A, B1, C2, D21 : array_like
        z-domain model x⁺ = A x + B1 w, y = C2 x + D21 w (n states, nw noise channels).
    W : array_like
        Weights on the noise channels g (nw,).
    W_derivative : array_like, optional
        Weights on their δ-derivatives δg; adds one weighting-filter state per channel
        (6.78–6.82), making the estimator n + nw states.
    dt : float
        Sampling time (s) of the δ-derivative.

    Returns
    -------
    DualEstimator
        Predictor gain F (6.53), filter gain M (6.69) and the estimator's own matrices.
    """
    A, B1, C2, D21 = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B1, C2, D21))
    n, nw = B1.shape
    Wm = np.diag(np.asarray(W, dtype=float).ravel())
    if W_derivative is not None:
        # dual state ξ̃ = [ξ; α], α(τ+1) = g(τ)/Δ = (B1ᵀξ + D21ᵀa)/Δ; δg = (g − Δα)/Δ
        Ad = np.block([[A.T, np.zeros((n, nw))], [B1.T / dt, np.zeros((nw, nw))]])
        Bd = np.vstack([C2.T, D21.T / dt])
        Cd = np.block([[B1.T, np.zeros((nw, nw))], [B1.T / dt, -np.eye(nw)]])
        Dd = np.vstack([D21.T, D21.T / dt])
        Wm = _blkdiag(Wm, np.diag(np.asarray(W_derivative, dtype=float).ravel()))
        # the estimator's (primal) plant is the transpose of the dual
        A, C2, B1, D21 = Ad.T, Bd.T, Cd.T, Dd.T
    R = D21 @ Wm @ D21.T  # (6.48)
    K0 = np.linalg.solve(R, D21 @ Wm @ B1.T)  # (6.49)
    Q = (B1 - K0.T @ D21) @ Wm @ (B1 - K0.T @ D21).T  # (6.50)
    Ak = A - K0.T @ C2
    # (6.51) is the DARE of the dual LQR on (Akᵀ, C2ᵀ) with weights Q, R
    P = sla.solve_discrete_are(Ak.T, C2.T, _sym(Q), _sym(R))
    S = R + C2 @ P @ C2.T
    K1 = np.linalg.solve(S, C2 @ P @ Ak.T)  # (6.52)
    F = (K0 + K1).T  # (6.53)
    M = P @ C2.T @ np.linalg.inv(S)  # (6.69)
    return DualEstimator(F, M, P, A, B1, C2, D21, n)
