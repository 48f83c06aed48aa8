"""Exact stability of the cutting DDE under a sampled lifted controller (issue 18).

The controller of ch. 4/5 reads the tool sensor once per element pass, at the start of pass
j, y_j = f_jᵀX, and holds the actuator force u_j over the pass. It is an LTI system over
revolutions in the design model's indexing (design/lifted.py, sdm/lifting.py): the lifted
plant's output at revolution r is the readings of revolution r − 1, so

    ξ_{r+1} = A_c ξ_r + B_c ỹ_r,   u_r = C_c ξ_r + D_c ỹ_r,   ỹ_r = readings of revolution r − 1,

in scaled signals (ỹ = y / y_scale, u in units of force_scale).

A Floquet solution of the closed loop multiplies everything by z per revolution: X(t − T) =
wX(t) with w = 1/z, ξ_{r+1} = zξ_r, u_{r+1} = zu_r, ỹ_r = w Y_r with Y_r the readings of
revolution r. On pass j of revolution 0, Ẋ = M_j(w)X + b u_j, M_j = A0_j − κ(1 − μw)e_jf_jᵀ,
so X_{j+1} = E_jX_j + g_j u_j with [[E_j, g_j], [0, 1]] = exp([[M_j, b], [0, 0]]T_j).
Propagating X_0 and the 18 forces over the passes gives X_P = Φ(w)X_0 + Γ(w)u and the
readings Y = C_Y(w)X_0 + D_Y(w)u (D_Y strictly lower triangular). With X_P = zX_0 and the
controller's equations the unknowns (X_0, ξ, u) solve H(w)(X_0, ξ, u) = 0,

    H(w) = [[I − wΦ,            0,          −wΓ s_u         ],
            [−w²B_c C_Y / s_y,  I − wA_c,   −w²B_c D_Y s_u/s_y],
            [−w D_c C_Y / s_y,  −C_c,       I − wD_c D_Y s_u/s_y]]

whose entries are entire in w (no poles: ξ and u stay unknowns). h(w) = det H(w) is entire,
h(0) = 1, real coefficients; its zeros in |w| < 1 are the closed-loop multipliers with
|z| > 1, an unstable A_c eigenvalue included (with no coupling h = det(I − wΦ) det(I − wA_c)).
A zero controller gives h = det(I − wΦ), the open-loop exact characteristic.

The count is the argument principle on |w| = ρ as in floquet/exact.py. The pass
exponentials come from Taylor series in c (about κ_b, the power of 4 above κ, as the open
loop's segments), d log h/dw and ∂ log h/∂κ from tr(H⁻¹ dH) with dH from the series'
derivative, and H is balanced by one diagonal similarity (`_balance`). A count costs about
20 open-loop counts on the tube (H is n + n_c + P = 88 wide for a 52-state LQG). The object
offers the interface `stability.lobes.count_search` needs (unstable_count, multiplier,
crossing, classify), so the closed loop gets the same certified search (`_ExactSpeed`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sdm.steps import expm_batched
from .exact import Count, Crossing, FloquetProblem, _finite, _polyval, taylor, winding_samples


@dataclass(frozen=True)
class ClosedLoopProblem:
    """The plant of a `PeriodicPlant` (segments of T/P, actuator b) under a lifted controller
    (A_c, B_c, C_c, D_c in scaled signals; y_scale in m, force_scale in N)."""

    A0: np.ndarray
    e: np.ndarray
    f: np.ndarray
    b: np.ndarray
    durations: np.ndarray
    overlap: float
    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    y_scale: float = 1.0
    force_scale: float = 1.0

    @classmethod
    def from_plant(cls, plant, period: float, overlap: float, ctrl) -> "ClosedLoopProblem":
        """``ctrl``: a `design.lqg.Controller` (its ``model`` gives the scales) or anything
        with A, B, C, D and ``y_scale``/``force_scale`` attributes."""
        P = plant.positions
        ys = getattr(ctrl, "y_scale", None) or ctrl.model.output_scale
        fs = getattr(ctrl, "force_scale", None) or ctrl.model.force_scale
        return cls(plant.A0, plant.e, plant.f, np.asarray(plant.b_actuator, dtype=float), np.full(P, period / P),
                   float(overlap), *(np.atleast_2d(np.asarray(x, dtype=float)) for x in (ctrl.A, ctrl.B, ctrl.C, ctrl.D)),
                   float(ys), float(fs))

    @property
    def n(self) -> int:
        return self.A0.shape[1]

    @property
    def size(self) -> int:
        return self.n + self.Ac.shape[0] + len(self.durations)

    @property
    def _augmented(self) -> FloquetProblem:
        """The pass exponentials with the held force as a constant state: exp([[M_j, b], [0, 0]]T_j)
        = [[E_j, g_j], [0, 1]], as the segments of a `FloquetProblem` (its Taylor series in c)."""
        if "_aug" not in self.__dict__:
            P, n = self.A0.shape[:2]
            A = np.zeros((P, n + 1, n + 1))
            A[:, :n, :n], A[:, :n, n] = self.A0, self.b
            pad = lambda x: np.concatenate([x, np.zeros((P, 1))], axis=1)  # noqa: E731
            object.__setattr__(self, "_aug", FloquetProblem(A, pad(self.e), pad(self.f), self.durations, self.overlap))
        return self.__dict__["_aug"]

    def _series(self, kb: float, tol: float = 1e-14):
        """Taylor coefficients in v of the pass exponentials at c = κ_b(1 − v) and of their
        v-derivative, (N, 2, P, n + 1, n + 1), cached."""
        cache = self.__dict__.setdefault("_series_cache", {})
        if kb not in cache:
            aug = self._augmented
            with np.errstate(over="ignore", invalid="ignore"):
                C = taylor(lambda v: _finite(expm_batched(aug.exponents(np.full(len(v), kb), v, overlap=1.0)), kb),
                           tol, 8)
            dC = np.concatenate([C[1:] * np.arange(1, len(C))[:, None, None, None], np.zeros_like(C[:1])])
            cache[kb] = np.stack([C, dC], axis=1)
        return cache[kb]

    def passes(self, kappa, w) -> tuple[np.ndarray, np.ndarray]:
        """The pass exponentials [[E_j, g_j], [0, 1]] and their derivative in c, each
        (K, P, n + 1, n + 1), at arrays κ, w of length K. They depend on κ and w through
        c = κ(1 − μw) only: from the Taylor series about κ_b (the power of 4 above the
        largest κ) where every point lies in its disk |v| ≤ 1, else by matrix exponentials
        (the derivative by a central difference)."""
        kappa, w = np.broadcast_arrays(np.atleast_1d(np.asarray(kappa, dtype=float)),
                                       np.atleast_1d(np.asarray(w, dtype=complex)))
        c = kappa * (1.0 - self.overlap * w)
        top = float(kappa.max())
        if top > 0 and np.all(np.isfinite(c)):
            kb = 4.0 ** int(np.ceil(np.log(top * 1.001) / np.log(4.0) - 1e-9))
            v = 1.0 - c / kb
            if np.abs(v).max() <= 1.0:
                try:
                    X, dX = np.moveaxis(_polyval(self._series(kb), v), 1, 0)
                    return X, -dX / kb
                except ArithmeticError:
                    pass
        d = 1e-6 * max(top, 1.0)
        X, up, down = (self._exponentials(c + s) for s in (0.0, d, -d))
        return X, (up - down) / (2 * d)

    def _exponentials(self, c: np.ndarray) -> np.ndarray:
        aug = self._augmented
        ef = np.einsum("pi,pj->pij", aug.e, aug.f)
        M = (aug.A0[None] - np.asarray(c)[:, None, None, None] * ef[None]) * self.durations[None, :, None, None]
        with np.errstate(over="ignore", invalid="ignore"):
            return expm_batched(M)

    def matrix(self, kappa, w, derivatives: bool = False):
        """H(w) (module docstring) at arrays κ, w of length K → (K, N, N); with
        ``derivatives`` also dH/dw along c = κ(1 − μw) (dc/dw = −κμ) and ∂H/∂κ at fixed w."""
        kappa, w = np.broadcast_arrays(np.atleast_1d(np.asarray(kappa, dtype=float)),
                                       np.atleast_1d(np.asarray(w, dtype=complex)))
        X, dX = self.passes(kappa, w)
        K, P, n = X.shape[0], X.shape[1], self.n
        E, g, dE, dg = X[:, :, :n, :n], X[:, :, :n, n], dX[:, :, :n, :n], dX[:, :, :n, n]
        # [S_j | G_j]: X_j = S_j X_0 + G_j u; the reading at the start of pass j is f_jᵀ X_j
        SG = np.zeros((K, n, n + P), dtype=complex)
        SG[:, :, :n] = np.eye(n)
        dSG = np.zeros_like(SG)
        R, dR = np.empty((K, P, n + P), dtype=complex), np.empty((K, P, n + P), dtype=complex)
        for j in range(P):
            R[:, j] = self.f[j] @ SG
            if derivatives:
                dR[:, j] = self.f[j] @ dSG
                dSG = dE[:, j] @ SG + E[:, j] @ dSG
                dSG[:, :, n + j] += dg[:, j]
            SG = E[:, j] @ SG
            SG[:, :, n + j] += g[:, j]
        S, G, CY, DY = SG[:, :, :n], SG[:, :, n:], R[:, :, :n], R[:, :, n:]
        dS, dG, dCY, dDY = dSG[:, :, :n], dSG[:, :, n:], dR[:, :, :n], dR[:, :, n:]
        W = w[:, None, None]
        one = np.ones_like(W)
        s = self._balance
        H = self._assemble(S, G, CY, DY, one, W, W ** 2, W, True) * s
        if not derivatives:
            return H
        zero = np.zeros_like(W)
        Hw = self._assemble(S, G, CY, DY, zero, one, 2 * W, one, False)  # the explicit w
        Hc = self._assemble(dS, dG, dCY, dDY, zero, W, W ** 2, zero, False)  # through c (A_c, C_c: not)
        return H, (Hw - (kappa * self.overlap)[:, None, None] * Hc) * s, (1.0 - self.overlap * W) * Hc * s

    @property
    def _balance(self) -> np.ndarray:
        """A diagonal similarity D⁻¹HD (entries × d_j/d_i), which leaves det H and its
        derivatives' traces unchanged: the plant's modal states, the controller's and the
        scaled forces differ by many decades in size, and the LU of the unbalanced H loses
        up to 1e-4 of d log h (measured on an LQG loop). From scipy's balancing of H at
        κ = 0, w = 1, once per problem."""
        if "_bal" not in self.__dict__:
            from scipy.linalg import matrix_balance

            object.__setattr__(self, "_bal", np.ones(self.size))  # the assembly below is unscaled
            H0 = np.abs(self.matrix(np.zeros(1), np.ones(1))[0])
            _, (d, _) = matrix_balance(H0, permute=False, separate=True)
            object.__setattr__(self, "_bal", d[None, :] / d[:, None])
        return self.__dict__["_bal"]

    def _assemble(self, S, G, CY, DY, w0, w1, w2, wa, identity: bool) -> np.ndarray:
        """The blocks of H with w⁰, w¹, w² replaced by ``w0``, ``w1``, ``w2`` and the w of
        the A_c block by ``wa`` (H itself, or a derivative's terms), the identity with
        ``identity``."""
        n, nc, P = self.n, self.Ac.shape[0], DY.shape[1]
        su, sy = self.force_scale, self.y_scale
        N = n + nc + P
        H = np.zeros((S.shape[0], N, N), dtype=complex)
        x, c, u = slice(0, n), slice(n, n + nc), slice(n + nc, N)
        H[:, x, x] = -w1 * S
        H[:, x, u] = -w1 * G * su
        H[:, c, x] = -w2 * (self.Bc @ CY) / sy
        H[:, c, c] = -wa * self.Ac
        H[:, c, u] = -w2 * (self.Bc @ DY) * (su / sy)
        H[:, u, x] = -w1 * (self.Dc @ CY) / sy
        H[:, u, c] = -w0 * self.Cc
        H[:, u, u] = -w1 * (self.Dc @ DY) * (su / sy)
        if identity:
            H += np.eye(N)
        return H

    def log_h(self, kappa, w) -> np.ndarray:
        """log det H(w) (complex: log|h| + i arg h) at arrays κ, w; −inf + 0j where h = 0,
        NaN where H is not finite."""
        H = self.matrix(kappa, w)
        out = np.full(H.shape[0], np.nan + 0j)
        ok = np.all(np.isfinite(H), axis=(1, 2))
        if ok.any():
            sign, logabs = np.linalg.slogdet(H[ok])
            with np.errstate(divide="ignore"):
                out[ok] = logabs + np.log(np.where(sign == 0, 1.0, sign))
        return out

    def _log_h_and_rates(self, kappa, w):
        """log h, d log h/dw and ∂ log h/∂κ at arrays κ, w (one LU each: tr(H⁻¹ dH))."""
        H, Hw, Hk = self.matrix(kappa, w, derivatives=True)
        if not np.all(np.isfinite(H)) or not np.all(np.isfinite(Hw)) or not np.all(np.isfinite(Hk)):
            raise ArithmeticError(f"the closed-loop characteristic is not finite at kappa = {float(np.max(kappa)):g}")
        sign, logabs = np.linalg.slogdet(H)
        try:
            Hi = np.linalg.inv(H)  # tr(H⁻¹ dH) = Σ_ij (H⁻¹)_ij dH_ji: N² per derivative after one inverse
        except np.linalg.LinAlgError:
            raise ArithmeticError(f"a closed-loop multiplier on the circle at kappa = {float(np.max(kappa)):g}") from None
        return sign, logabs, np.einsum("kij,kji->k", Hi, Hw), np.einsum("kij,kji->k", Hi, Hk)

    # -- counting ------------------------------------------------------------------------

    def _circle(self, kappa: float, phi: np.ndarray, radius: float):
        """At w = ρe^{iφ}: the phase factor of h, log|h|, d log h/dφ = iw tr(H⁻¹ dH/dw) and
        ∂ log h/∂κ = tr(H⁻¹ ∂H/∂κ)."""
        w = radius * np.exp(1j * phi)
        sign, logabs, dw, dk = self._log_h_and_rates(np.full(len(w), kappa), w)
        return sign, logabs, 1j * w * dw, dk

    def unstable_count(self, kappa: float, initial: int = 12, max_depth: int = 40, max_samples: int = 4000,
                       radius: float = 1.0) -> Count:
        """Closed-loop multipliers with |z| > 1/radius, by the argument principle on
        |w| = radius (adaptive as `FloquetProblem.unstable_count`); ArithmeticError where
        double precision cannot resolve it."""
        phi, count, minima, rate, krate = winding_samples(lambda p: self._circle(kappa, p, radius), initial,
                                                          max_depth, max_samples, kappa)
        dist = 1.0 / np.maximum(np.abs(rate[minima]), 1e-300)  # the nearest zeros' distance, ≈ 1/|rate|
        near = tuple(float(phi[i]) for i, d in zip(minima, dist) if d < 0.5)
        return Count(count, len(phi), float(dist.min()), float(phi[minima[np.argmin(dist)]]),
                     near, float(np.abs(krate).max()))

    # -- multipliers and crossings -------------------------------------------------------

    def _h(self, kappa, w) -> np.ndarray:
        return np.exp(self.log_h(kappa, w))

    def multiplier(self, kappa: float, guess: complex, tol: float = 1e-10, maxiter: int = 60) -> complex:
        """The closed-loop multiplier nearest ``guess``: Newton on h(w) = 0 from w = 1/guess
        (h/h' = 1/tr(H⁻¹ dH/dw)); NaN if it does not converge."""
        w = 1.0 / complex(guess)
        for _ in range(maxiter):
            try:
                _, _, dw, _ = self._log_h_and_rates(np.array([kappa]), np.array([w]))
            except ArithmeticError:  # H singular: w is a zero of h
                return complex(1.0 / w)
            if dw[0] == 0 or not np.isfinite(dw[0]):
                return complex(np.nan)
            step = 1.0 / dw[0]
            w = w - step
            if abs(step) <= tol * abs(w):
                return complex(1.0 / w)
        return complex(np.nan)

    def crossing(self, kappa: float, theta: float, tol: float = 1e-11, maxiter: int = 30, classify: bool = True,
                 within: tuple[float, float] | None = None, exact: bool = True) -> Crossing | None:
        """Newton on (log κ, θ) for h(κ, e^{−iθ}) = 0 (a multiplier e^{iθ} on the circle);
        None if it does not converge or leaves ``within`` by more than a factor 1.25."""
        u, th = np.log(max(kappa, 1e-300)), float(theta)
        lo, hi = (-np.inf, 60.0) if within is None else (np.log(max(within[0], 1e-300) / 1.25), np.log(1.25 * within[1]))
        d = 1e-7
        for _ in range(maxiter):
            ks = np.exp(np.array([u, u + d, u]))
            ws = np.exp(-1j * np.array([th, th, th + d]))
            h = self._h(ks, ws)
            if not np.all(np.isfinite(h)):
                return None
            J = np.array([[(h[1] - h[0]).real / d, (h[2] - h[0]).real / d],
                          [(h[1] - h[0]).imag / d, (h[2] - h[0]).imag / d]])
            try:
                du, dth = np.linalg.solve(J, -np.array([h[0].real, h[0].imag]))
            except np.linalg.LinAlgError:
                return None
            u, th = u + du, th + dth
            if not lo <= u <= hi:
                return None
            if abs(du) < tol and abs(dth) < tol:
                c = Crossing(float(np.exp(u)), float(abs(np.angle(np.exp(1j * th)))), 0, 0)
                return self.classify(c) if classify else c
        return None

    def classify(self, c: Crossing) -> Crossing:
        """Direction and multiplicity of a crossing (the multiplier at κ(1 ± 1e-6))."""
        theta = float(abs(np.angle(np.exp(1j * c.theta))))
        real = min(theta, abs(theta - np.pi)) < 1e-6
        if real:
            theta = 0.0 if theta < 1e-6 else np.pi
        z0 = np.exp(1j * theta)
        up, down = (abs(self.multiplier(c.kappa * (1 + s * 1e-6), z0)) for s in (1, -1))
        return Crossing(c.kappa, theta, 1 if up > down else -1, 1 if real else 2)

