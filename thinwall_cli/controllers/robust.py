"""Robust chatter suppression by μ-synthesis (ch. 5): a controller for a whole κ range.

**Generalised plant (5.17, fig 5.2).** The κ-isolated lift of methods/sdm/isolated.py at one speed
(k = 18 samples per revolution): X⁺ = A_r X + B_1r F̃_a + B_2r f̃, ỹ = C_r X + D_1r F̃_a +
D_2r f̃, where f̃ is the cutting force of each pass. With κ = κ₀ + r δ, δ ∈ [−1, 1], the
nominal is folded into the plant and the uncertainty is the channel y_δ = r z̃ → u_δ = −δ y_δ,
z̃ = ỹ_i − μ ỹ_{i−1}, so f̃ = −κ z̃ + w_p (w_p: the performance input, a cutting-force
disturbance on every pass). Signals are scaled (forces in N, displacements in units of the
largest static tool compliance, controllers.lifted.output_scale), so κ enters as κ s_y.

* state [X; ỹ_{i−1}] (the readings of the revolution just completed);
* inputs [u_δ (k), w_p (k), w_n (k), F̃_a (k)]: w_n sensor noise (weight ``noise``) — the
  measurement must have full rank in the noise for H∞ synthesis;
* outputs [y_δ (k), e = (ỹ_i, 0.1 λ̃, 0.1 F̃_a) (3k), y_m = ỹ_{i−1} + noise·w_n (k)].

The controller reads the readings of the revolution just completed and returns the forces
of this one, the timing of controllers/lqg.py, so it closes on the ch. 2 lift
(controllers.lifted.lifted_control_model) unchanged: the converged-plant check.

**Discrete H∞ throughout.** SLICOT SB10DD (discrete, fixed γ) inside a bisection on γ;
every γ is verified (closed-loop spectral radius < 1, ‖·‖∞ ≤ γ by AB13DD), because SB10DD
can return a "controller" at an infeasible γ. Not python-control's `hinfsyn`: it is SB10AD,
continuous only, and does not check ``dt``. A bilinear transform to SB10AD was tried first
and rejected: the transformed plant has D22 ≠ 0 and SB10AD declared every γ inadmissible
on the 1-DOF plant, where SB10DD succeeds.

**μ and D-K.** The block structure is {δ I_k (repeated scalar), Δ_p (full complex, from the
3k performance outputs to the 2k disturbances w_p, w_n)}. The upper bound is inf over D of
σ̄(D_L M D_R⁻¹) with D_L = blkdiag(T, I_3k), D_R = blkdiag(T, I_2k), T invertible (it commutes with δ I_k;
the full block's scalar is
normalised to 1). Any T gives a valid upper bound; T is improved by a gradient method on
the smooth maximum of σ̄ (`mu_upper_bound`). D-K uses **constant** real scales T (the
frequency-wise optimum is not fitted by a rational D(z)): the K step is H∞ synthesis on
blkdiag(T, I) P blkdiag(T⁻¹, I), no order growth; the D step minimises the peak over the
frequency grid. The bound so obtained is an upper bound of μ for every frequency.
The bound treats δ as complex: conservative for a real κ; the certificate is the κ sweep.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg as sla

from thinwall_cli.controllers.lifted import output_scale
from thinwall_cli.errors import DesignFailed
from thinwall_cli.methods.monitored import OwnMonitor
from thinwall_cli.methods.sdm.isolated import isolated_lift, isolated_steps
from thinwall_cli.plant.periodic import PeriodicPlant


@dataclass(frozen=True)
class RobustWeights:
    """Performance weights (ch. 5.3: 0.1 on λ and F_a relative to ỹ; the overall level 0.01
    is ours, docs/assumptions.md) and the sensor-noise weight that makes the measurement
    regular (an assumption: the dissertation has none). Scaled signals."""

    y: float = 0.01
    lam: float = 0.001
    force: float = 0.001
    noise: float = 1e-2
    disturbance: float = 1.0


@dataclass(frozen=True)
class GeneralizedPlant:
    """The discrete generalised plant (module docstring) and its data: ``k`` measurements
    and controls (one per element pass), ``nd`` uncertainty channels (one per step of the
    design model: k × ``substeps``)."""

    P: control.StateSpace
    k: int
    kappa0: float
    radius: float
    output_scale: float
    plant_states: int
    nd: int = 0
    substeps: int = 1

    def __post_init__(self):
        if not self.nd:
            object.__setattr__(self, "nd", self.k)


def generalized_plant(plant: PeriodicPlant, rpm: float, kappa_lo: float, kappa_hi: float,
                      overlap: float = 1.0, weights: RobustWeights = RobustWeights(),
                      substeps: int = 1) -> GeneralizedPlant:
    """The generalised plant of the κ-isolated lift at ``rpm`` for κ ∈ [κ_lo, κ_hi] (N/m).

    ``substeps`` m > 1 resolves the plant m times finer with the controller's samples
    unchanged: the force held over the m steps of a pass, the sensor read at the start of
    each pass, the cutting force and the uncertainty on every step (nd = 18 m channels)."""
    if not np.any(plant.b_actuator):
        raise ValueError("robust control needs the robot arm's actuator (variant passive_arm)")
    T, m = 60.0 / rpm, int(substeps)
    rep = lambda x: np.repeat(x, m, axis=0)  # noqa: E731
    lift = isolated_lift(isolated_steps(rep(plant.A0), plant.b_actuator, rep(plant.e), rep(plant.f), T))
    sy = output_scale(plant)
    n, nd = lift.A_r.shape[0], lift.C_r.shape[0]
    k = nd // m
    k0, r = 0.5 * (kappa_lo + kappa_hi), 0.5 * (kappa_hi - kappa_lo)
    hold = np.kron(np.eye(k), np.ones((m, 1)))       # (nd, k): a pass's value on its m steps
    pick = np.kron(np.eye(k), np.eye(1, m))          # (k, nd): the first step of each pass
    I, Zd, Zk = np.eye(nd), np.zeros((nd, k)), np.zeros((k, k))
    # f = H (−κ0 C_r X + κ0 s_y μ p − κ0 D_1r F + u_δ + w_p), p the scaled previous readings
    H = sla.solve_triangular(I + k0 * lift.D_2r, I, lower=True)
    D1 = lift.D_1r @ hold
    fx = H @ np.hstack([-k0 * lift.C_r, k0 * sy * overlap * I])                       # on [X; p]
    fu = H @ np.hstack([I, weights.disturbance * hold, Zd, -k0 * D1])                  # on the inputs
    Bf = np.hstack([np.zeros((k, nd)), Zk, Zk, np.eye(k)])  # F_a among the inputs
    # ŷ_i = (C_r X + D_1r F + D_2r f) / s_y on every step
    yx = (np.hstack([lift.C_r, np.zeros((nd, nd))]) + lift.D_2r @ fx) / sy
    yu = (D1 @ Bf + lift.D_2r @ fu) / sy
    A = np.vstack([np.hstack([lift.A_r, np.zeros((n, nd))]) + lift.B_2r @ fx, yx])
    B = np.vstack([lift.B_1r @ hold @ Bf + lift.B_2r @ fu, yu])
    px = np.hstack([np.zeros((nd, n)), I])
    lam_u = fu - np.hstack([np.zeros((nd, nd)), weights.disturbance * hold, Zd, Zd])  # λ̃ = f − w_p
    C = np.vstack([r * sy * (yx - overlap * px),   # y_δ = r̂ ẑ, r̂ = r s_y
                   weights.y * pick @ yx, weights.lam * fx, np.zeros((k, n + nd)), pick @ px])
    D = np.vstack([r * sy * yu, weights.y * pick @ yu, weights.lam * lam_u, weights.force * Bf,
                   np.hstack([np.zeros((k, nd)), Zk, weights.noise * np.eye(k), Zk])])
    return GeneralizedPlant(control.ss(A, B, C, D, dt=T), k, k0, r, sy, n + nd, nd, m)


# -- H∞ synthesis ---------------------------------------------------------------------------

def lft(P: control.StateSpace, K: control.StateSpace, nmeas: int, ncon: int) -> control.StateSpace:
    """Lower LFT F_l(P, K): the last ``nmeas`` outputs of P feed K, whose ``ncon`` outputs
    are the last inputs of P."""
    A, B, C, D = (np.asarray(x, dtype=float) for x in (P.A, P.B, P.C, P.D))
    B1, B2 = B[:, :-ncon], B[:, -ncon:]
    C1, C2 = C[:-nmeas], C[-nmeas:]
    D11, D12, D21, D22 = D[:-nmeas, :-ncon], D[:-nmeas, -ncon:], D[-nmeas:, :-ncon], D[-nmeas:, -ncon:]
    Ak, Bk, Ck, Dk = (np.asarray(x, dtype=float) for x in (K.A, K.B, K.C, K.D))
    # u = Ck ξ + Dk y, y = C2 x + D21 w + D22 u  ⇒  u = Z (Ck ξ + Dk C2 x + Dk D21 w)
    Z = np.linalg.inv(np.eye(ncon) - Dk @ D22)
    ux, uk, uw = Z @ Dk @ C2, Z @ Ck, Z @ Dk @ D21
    yx, yk, yw = C2 + D22 @ ux, D22 @ uk, D21 + D22 @ uw
    Acl = np.block([[A + B2 @ ux, B2 @ uk], [Bk @ yx, Ak + Bk @ yk]])
    Bcl = np.vstack([B1 + B2 @ uw, Bk @ yw])
    Ccl = np.hstack([C1 + D12 @ ux, D12 @ uk])
    Dcl = D11 + D12 @ uw
    return control.ss(Acl, Bcl, Ccl, Dcl, dt=P.dt)


def frequency_grid(points: int = 200) -> np.ndarray:
    """θ ∈ (0, π): dense near 0 and π, where lifted responses change fastest."""
    u = np.linspace(0.0, 1.0, points)
    return np.pi * (0.5 - 0.5 * np.cos(np.pi * u)) * (1 - 2e-4) + np.pi * 1e-4


def responses(G: control.StateSpace, thetas: np.ndarray) -> np.ndarray:
    """G(e^{iθ}) for each θ → (len(θ), outputs, inputs), via a Hessenberg form."""
    A, B, C, D = (np.asarray(x, dtype=float) for x in (G.A, G.B, G.C, G.D))
    Hh, Q = sla.hessenberg(A, calc_q=True)
    Bq, Cq = Q.T @ B, C @ Q
    out = np.empty((len(thetas), C.shape[0], B.shape[1]), dtype=complex)
    n = A.shape[0]
    for i, th in enumerate(thetas):
        out[i] = D + Cq @ np.linalg.solve(np.exp(1j * th) * np.eye(n) - Hh, Bq)
    return out


def hinf_norm(G: control.StateSpace) -> float:
    """‖G‖∞ of a stable discrete system (SLICOT AB13DD through python-control's `norm`)."""
    return float(control.norm(G, p="inf"))


@dataclass(frozen=True)
class HinfResult:
    K: control.StateSpace      # discrete controller, dt = T
    gamma: float               # the lowest verified γ of the bisection
    achieved: float            # the closed loop's ‖·‖∞
    rho: float                 # closed-loop spectral radius
    steps: int                 # γ steps tried


def hinf_synthesis(P: control.StateSpace, nmeas: int, ncon: int, gamma_start: float = 10.0,
                   rtol: float = 1e-2, gamma_max: float = 1e7) -> HinfResult:
    """Discrete H∞ synthesis: bisection on γ with SLICOT SB10DD (discrete, fixed γ), every
    step verified — SB10DD can return a controller at an infeasible γ without an error, so
    a γ counts as achieved only when the closed loop is stable and its norm ≤ γ (1 + 1e-6).
    The states are balanced first (TB01ID). γ is raised ×10 from ``gamma_start`` until one
    is achieved, then bisected to ``rtol``.

    Raises
    ------
    DesignFailed
        If no γ up to ``gamma_max`` is achieved."""
    from slycot import sb10dd, tb01id

    _, A, B, C, _ = tb01id(P.nstates, P.ninputs, P.noutputs, 0.0, np.array(P.A), np.array(P.B),
                           np.array(P.C), job="A")
    Pb = control.ss(A, B, C, P.D, dt=P.dt)
    steps = 0

    def attempt(gamma):
        nonlocal steps
        steps += 1
        try:
            out = sb10dd(A.shape[0], B.shape[1], C.shape[0], ncon, nmeas, gamma, A, B, C, np.array(P.D))
        except Exception:  # slycot's own error classes: not admissible at this γ
            return None
        K = control.ss(*out[1:5], dt=P.dt)
        CL = lft(Pb, K, nmeas, ncon)
        rho = float(np.abs(np.linalg.eigvals(CL.A)).max())
        if rho >= 1.0:
            return None
        norm = hinf_norm(CL)
        return HinfResult(K, gamma, norm, rho, steps) if norm <= gamma * (1 + 1e-6) else None

    lo, best, gamma = 0.0, None, gamma_start
    while best is None:
        if gamma > gamma_max:
            raise DesignFailed(f"H-infinity synthesis: no stabilising controller with norm below {gamma_max:g}")
        best = attempt(gamma)
        if best is None:
            lo, gamma = gamma, 10 * gamma
    hi = gamma
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi) if lo > 0 else hi / 10
        r = attempt(mid)
        if r is None:
            lo = mid
        else:
            hi, best = mid, r
    return HinfResult(best.K, best.gamma, best.achieved, best.rho, steps)  # K fits P too: same I/O map


# -- the μ upper bound ----------------------------------------------------------------------

def _scaled_sigma(Ms: np.ndarray, T: np.ndarray, k: int, beta: float):
    """Smooth maximum over frequencies of σ̄(D_L M D_R⁻¹) and its gradient in T (complex:
    the derivative along the real and along the imaginary part of each entry)."""
    Ti = np.linalg.inv(T)
    sig, grads = [], []
    for M in Ms:
        Y = M.copy()
        Y[:k] = T @ Y[:k]
        Y[:, :k] = Y[:, :k] @ Ti
        U, s, Vh = np.linalg.svd(Y)
        u, v = U[:, 0], Vh[0].conj()
        # dσ = σ Re tr(E (u uᴴ − v vᴴ)) with dD = E D on the T block: E = dT T⁻¹
        X = Ti @ (np.outer(u[:k], u[:k].conj()) - np.outer(v[:k], v[:k].conj()))
        sig.append(s[0])
        grads.append(s[0] * (X.T.real - 1j * X.T.imag))
    sig = np.array(sig)
    top = sig.max()
    e = np.exp(beta * (sig / top - 1))
    value = top * (1 + np.log(e.sum()) / beta)
    return value, sum(wi * g for wi, g in zip(e / e.sum(), grads)), sig


def mu_upper_bound(Ms, k: int, T0: np.ndarray | None = None, iterations: int = 200,
                   beta: float = 200.0, complex_scales: bool | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """Upper bound of μ over {δ I_k, full block} for M (one matrix, or a stack over
    frequencies: then the bound with one constant T for all of them).

    Returns (bound, T, per-frequency σ̄ at T). The bound is max σ̄(D_L M D_R⁻¹), valid for
    any invertible T; T starts at ``T0`` (default I) and is improved by L-BFGS on a smooth
    maximum (``beta``). T is complex for a single matrix and real for a stack
    (``complex_scales`` overrides): for the frequency responses of a real system over
    θ ∈ (0, π) a real constant scale is optimal (the feasible set of X = TᴴT is convex and
    closed under conjugation, M(e^{−iθ}) = conj M(e^{iθ}))."""
    from scipy.optimize import minimize

    Ms = np.asarray(Ms, dtype=complex)
    Ms = Ms[None] if Ms.ndim == 2 else Ms
    cplx = (len(Ms) == 1) if complex_scales is None else complex_scales
    T = np.eye(k, dtype=complex) if T0 is None else np.asarray(T0, dtype=complex)
    scale = np.abs(Ms).max() or 1.0

    def unpack(x):
        return (x[:k * k] + 1j * x[k * k:]).reshape(k, k) if cplx else x.reshape(k, k).astype(complex)

    def f(x):
        val, g, _ = _scaled_sigma(Ms / scale, unpack(x), k, beta)
        grad = np.concatenate([g.real.ravel(), g.imag.ravel()]) if cplx else g.real.ravel()
        return val, grad

    x0 = np.concatenate([T.real.ravel(), T.imag.ravel()]) if cplx else T.real.ravel()
    T_best = T
    try:
        res = minimize(f, x0, jac=True, method="L-BFGS-B", options={"maxiter": iterations})
        cand = unpack(res.x)
        if np.linalg.cond(cand) < 1e12 and _peak(Ms, cand, k) <= _peak(Ms, T, k):
            T_best = cand
    except np.linalg.LinAlgError:
        pass
    sig = _sigmas(Ms, T_best, k)
    return float(sig.max()), (T_best if cplx else T_best.real), sig


def _sigmas(Ms, T, k):
    Ti = np.linalg.inv(T)
    out = []
    for M in Ms:
        Y = M.copy()
        Y[:k] = T @ Y[:k]
        Y[:, :k] = Y[:, :k] @ Ti
        out.append(np.linalg.norm(Y, 2))
    return np.array(out)


def _peak(Ms, T, k):
    return float(_sigmas(Ms, T, k).max())


def real_mu_of_uncertainty(CL: control.StateSpace, k: int, points: int = 2001) -> float:
    """μ of the repeated *real* scalar alone: the largest |λ| over real eigenvalues λ of
    M₁₁(e^{iθ}), θ ∈ [0, π] (det(I − δM₁₁) = 0 needs δ = 1/λ real). Between grid points an
    eigenvalue whose imaginary part changes sign crosses the real axis; its real part there
    is interpolated linearly (a grid estimate, converging with ``points``)."""
    M11 = responses(control.ss(CL.A, np.asarray(CL.B)[:, :k], np.asarray(CL.C)[:k], np.asarray(CL.D)[:k, :k],
                               dt=CL.dt), np.linspace(0.0, np.pi, points))
    lam = np.linalg.eigvals(M11)
    best = 0.0
    for end in (lam[0], lam[-1]):  # θ = 0, π: M₁₁ is real
        real = end[np.abs(end.imag) <= 1e-9 * max(1.0, np.abs(end).max())]
        best = max(best, float(np.abs(real.real).max(initial=0.0)))
    for a, b in zip(lam[:-1], lam[1:]):
        j = np.argmin(np.abs(a[:, None] - b[None, :]), axis=1)  # each eigenvalue's continuation
        bb = b[j]
        cross = np.sign(a.imag) * np.sign(bb.imag) < 0
        if cross.any():
            t = a.imag[cross] / (a.imag[cross] - bb.imag[cross])
            best = max(best, float(np.abs(a.real[cross] + t * (bb.real[cross] - a.real[cross])).max()))
    return best


# -- D-K iteration --------------------------------------------------------------------------

@dataclass
class DKResult:
    K: control.StateSpace
    mu: list = field(default_factory=list)        # peak μ upper bound per iteration
    gamma: list = field(default_factory=list)     # H∞ γ per iteration (scaled plant)
    mu_real_rs: float = float("nan")              # real μ of the uncertainty channel alone, final K
    mu_rs: float = float("nan")                   # its complex upper bound (δ complex)
    T: np.ndarray | None = None
    seconds: float = 0.0


def dk_iteration(gp: GeneralizedPlant, iterations: int = 4, thetas: np.ndarray | None = None,
                 progress=None) -> DKResult:
    """D-K with constant real scales T (module docstring). Keeps the controller of the
    lowest μ bound."""
    t0 = time.perf_counter()
    thetas = frequency_grid(120) if thetas is None else thetas
    k, P = gp.nd, gp.P
    ny = nu = gp.k
    T = np.eye(k)
    best, out = None, DKResult(None)
    for it in range(iterations):
        L = sla.block_diag(T, np.eye(P.noutputs - k))
        R = sla.block_diag(np.linalg.inv(T), np.eye(P.ninputs - k))
        Ps = control.ss(P.A, np.asarray(P.B) @ R, L @ np.asarray(P.C), L @ np.asarray(P.D) @ R, dt=P.dt)
        syn = hinf_synthesis(Ps, ny, nu)
        CL = lft(P, syn.K, ny, nu)
        mu, T_new, _ = mu_upper_bound(responses(CL, thetas), k, T0=T)  # the bound for this K, improved T
        out.mu.append(mu)
        out.gamma.append(syn.gamma)
        if progress:
            progress(it + 1, iterations, syn.gamma, mu)
        if best is None or mu < best[0]:
            best = (mu, syn.K, T_new)
        T = T_new / np.abs(np.linalg.det(T_new)) ** (1.0 / k)  # normalise: det T = 1
    out.K, out.T = best[1], best[2]
    CL = lft(P, out.K, ny, nu)
    out.mu_real_rs = real_mu_of_uncertainty(CL, k)
    out.mu_rs = mu_upper_bound(responses(CL, thetas)[:, :k, :k], k)[0]
    out.seconds = time.perf_counter() - t0
    return out


# -- certificate: the κ sweep of the closed loop -------------------------------------------

@dataclass(frozen=True)
class _IsolatedClosedLoop(OwnMonitor):
    """The κ-isolated plant (k = 18) with the controller in the loop as a `search.SpeedModel`:
    per κ the closed-loop revolution map of [X; ỹ_{i−1}; ξ], built by stepping through the
    passes (no (I + κD₂)⁻¹: its entries grow like (κ‖D‖)^k). The controller reads the scaled
    readings of the revolution just completed and sets the 18 forces of this one."""

    steps: object
    K: control.StateSpace
    output_scale: float
    overlap: float = 1.0
    substeps: int = 1

    def multipliers(self, kappas):
        P, L, sy, m = self.steps.P, self.steps.L, self.output_scale, self.substeps
        nd, n, _ = P.shape
        Ak, Bk, Ck, Dk = (np.asarray(x, dtype=float) for x in (self.K.A, self.K.B, self.K.C, self.K.D))
        nk = Ak.shape[0]
        N = n + nd + nk
        out = []
        for kappa in np.asarray(kappas, dtype=float):
            W = np.eye(N)
            X, p, xi = W[:n], W[n:n + nd], W[n + nd:]
            F = Ck @ xi + Dk @ p[::m]  # (k, N): the forces of this revolution, from the pass readings
            ys = np.empty((nd, N))
            for j in range(nd):
                ys[j] = L[j] @ X
                lam = -kappa * (ys[j] - self.overlap * sy * p[j])
                X = P[j] @ X + np.outer(self.steps.SB1[j], F[j // m]) + np.outer(self.steps.SB2[j], lam)
            M = np.vstack([X, ys / sy, Ak @ xi + Bk @ p[::m]])
            out.append(np.linalg.eigvals(M))
        return out


def _isolated_speed(plant: PeriodicPlant, rpm: float, K: control.StateSpace, overlap: float, substeps: int = 1):
    rep = lambda x: np.repeat(x, substeps, axis=0)  # noqa: E731
    steps = isolated_steps(rep(plant.A0), plant.b_actuator, rep(plant.e), rep(plant.f), 60.0 / rpm)
    return _IsolatedClosedLoop(steps, K, output_scale(plant), overlap, substeps)


def certified_interval(plant: PeriodicPlant, rpm: float, K: control.StateSpace, target: float, scan,
                       overlap: float = 1.0, substeps: int | str | None = None, design_substeps: int = 1):
    """The stable κ interval around ``target`` of the closed loop with controller K, by the
    certified search (controllers.lqg.stable_interval): on the κ-isolated design model with
    ``design_substeps`` (``substeps`` None), on the ch. 2 lift semi-discretized ``substeps`` times finer with
    the same 18 samples (the converged plant: controllers.lqg.kappa_range), or, with ``substeps="exact"``, on
    the exact closed loop of the plant (controllers.lqg.plant_range)."""
    from thinwall_cli.controllers.lifted import control_model
    from thinwall_cli.controllers.lqg import (
        Controller,
        kappa_range,
        plant_range,
        stable_interval,
    )

    if substeps is None:
        return stable_interval(_isolated_speed(plant, rpm, K, overlap, design_substeps), target, scan)
    ctrl = Controller(np.asarray(K.A), np.asarray(K.B), np.asarray(K.C), np.asarray(K.D), K.dt,
                      np.zeros((0, 0)), np.zeros((0, 0)), np.nan, np.nan,
                      control_model(plant, max(target, 1.0), overlap, rpm))
    if substeps == "exact":
        return plant_range(plant, ctrl, target, overlap, rpm, scan)
    return kappa_range(plant, ctrl, target, overlap, rpm, scan, substeps)


# -- order reduction ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Reduction:
    G: control.StateSpace
    states_before: int
    states_minimal: int
    states_after: int
    hankel: np.ndarray        # Hankel singular values of the stable part (descending)
    removed_stable: bool      # every removed mode was inside the unit circle
    response_error: float     # max over a grid of ‖G − G_r‖ / max ‖G‖


def reduce(G: control.StateSpace, tol: float = 1e-8, order: int | None = None) -> Reduction:
    """Minimal realisation (controllers.lifted.minimal_realisation) and discrete balanced
    truncation of the stable part (ordered real Schur form, the unstable part kept whole):
    the stable states whose Hankel singular value is below ``tol`` × the largest go, or the
    stable part is cut to leave ``order`` states in all."""
    from thinwall_cli.controllers.lifted import minimal_realisation

    n0 = G.nstates
    M = minimal_realisation(G, 1e-10)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (M.A, M.B, M.C, M.D))
    T_, Z, ns = sla.schur(A, output="real", sort="iuc")  # stable block first
    nu = A.shape[0] - ns
    B, C = Z.T @ B, C @ Z
    A11, A12, A22 = T_[:ns, :ns], T_[:ns, ns:], T_[ns:, ns:]
    # decouple with [[I, X], [0, I]]: A11 X − X A22 + A12 = 0
    X = sla.solve_sylvester(A11, -A22, -A12) if ns and nu else np.zeros((ns, nu))
    B1, B2 = B[:ns] - X @ B[ns:], B[ns:]
    C1, C2 = C[:, :ns], C[:, :ns] @ X + C[:, ns:]
    hsv = np.zeros(0)
    if ns:
        Lc = _psd_factor(sla.solve_discrete_lyapunov(A11, B1 @ B1.T))
        Lo = _psd_factor(sla.solve_discrete_lyapunov(A11.T, C1.T @ C1))
        U, hsv, Vt = np.linalg.svd(Lo.T @ Lc)
        keep = int(np.sum(hsv > tol * hsv[0])) if order is None else max(0, min(ns, order - nu))
        S = np.diag(hsv[:keep] ** -0.5)
        Tl, Tr = S @ U[:, :keep].T @ Lo.T, Lc @ Vt[:keep].T @ S  # square-root balancing
        A11, B1, C1 = Tl @ A11 @ Tr, Tl @ B1, C1 @ Tr
    R = control.ss(sla.block_diag(A11, A22), np.vstack([B1, B2]), np.hstack([C1, C2]), D, dt=G.dt)
    thetas = frequency_grid(64)
    a, b = responses(G, thetas), responses(R, thetas)
    err = max(np.linalg.norm(x - y, 2) for x, y in zip(a, b)) / max(max(np.linalg.norm(x, 2) for x in a), 1e-300)
    unstable_before = int(np.sum(np.abs(np.linalg.eigvals(np.asarray(G.A))) >= 1))
    return Reduction(R, n0, M.nstates, R.nstates, hsv, unstable_before <= nu, float(err))


def _psd_factor(W):
    """L with L Lᵀ = W for a symmetric positive semi-definite W (eigen-decomposition)."""
    w, V = np.linalg.eigh(0.5 * (W + W.T))
    return V * np.sqrt(np.clip(w, 0.0, None))
