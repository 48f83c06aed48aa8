"""Exact Floquet multipliers of a periodic DDE whose delay equals its period.

For Ẋ = A_j X + E_j F_jᵀ X(t − T) on segment j of a revolution (durations T_j, Σ T_j = T,
piecewise-constant coefficients: one segment per contact position of the tube), a Floquet
solution obeys X(t − T) = X(t) / z, so on every segment Ẋ = (A_j + E_j F_jᵀ / z) X and

    z ∈ spec Ψ(z),    Ψ(z) = ∏_j exp((A_j + E_j F_jᵀ / z) T_j)       (later segments left)

an n × n nonlinear eigenproblem: no history states, no discretization beyond the matrix
exponential. With the cutting law of plant/cutting.py, A_j = A0_j − κ e_j f_jᵀ and
E_j F_jᵀ = κμ e_j f_jᵀ, so the exponent is A0_j − κ(1 − μw) e_j f_jᵀ with w = 1/z.

Counting (argument principle). With w = 1/z the exponents are affine in w, so
Ψ̃(w) = Ψ(1/w) is entire and h(w) = det(I − w Ψ̃(w)) is entire with h(0) = 1; its zeros are
w = 1/z for the multipliers z. The number of multipliers with |z| > 1 is the number of zeros
of h in |w| < 1, the winding number of h on |w| = 1. Real coefficients give
h(w̄) = conj h(w), so it is Δarg h over φ ∈ [0, π] (w = e^{iφ}) divided by π. h is sampled
adaptively: an interval is halved while its phase step exceeds π/4 or while an eigenvalue
μ_k of wΨ̃(w) at its ends lies closer to 1 than twice the eigenvalues' motion across it
(two eigenvalues passing near 1 would otherwise cancel modulo 2π). The samples come from
the Taylor coefficients of Ψ̃ (`taylor`: FFT of its values at roots of unity, to 1e-14 of
the largest coefficient), so an extra sample costs one polynomial evaluation, not a
product of matrix exponentials.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plant.periodic import cutting_segments
from ..sdm.steps import expm_batched


@dataclass(frozen=True)
class Count:
    """Unstable multipliers at one κ: ``count`` (|z| > 1), ``samples`` of the circle used,
    ``closest`` = min |1 − μ_k| over the samples (0 would be a multiplier on the circle),
    ``near`` the angles of the (at most 3) deepest local minima of min_k |1 − μ_k| below 0.5,
    where multipliers pass near the circle: seeds for `FloquetProblem.crossing`."""

    count: int
    samples: int
    closest: float
    closest_theta: float = float("nan")
    near: tuple = ()


@dataclass(frozen=True)
class Crossing:
    """A multiplier e^{iθ} on the unit circle at κ; ``direction`` +1 when it leaves the disk
    with growing κ (loss of stability), −1 when it enters; ``multiplicity`` 2 for a complex
    pair (θ ∉ {0, π}), 1 for a real multiplier."""

    kappa: float
    theta: float
    direction: int
    multiplicity: int


@dataclass(frozen=True)
class FloquetProblem:
    """Piecewise-constant periodic cutting DDE: segments j = 0 … P−1 of durations T_j.

    Attributes
    ----------
    A0 : (P, n, n)   κ-free state matrices
    e, f : (P, n)    cutting-force input and displacement under the tool (y = fᵀX)
    durations : (P,) T_j (s)
    overlap : μ
    observed : the first ``observed`` states are the workpiece's displacements, whose
        harmonics give the chatter frequency (default: the tool displacement fᵀX)
    """

    A0: np.ndarray
    e: np.ndarray
    f: np.ndarray
    durations: np.ndarray
    overlap: float = 1.0
    observed: int | None = None

    @classmethod
    def from_plant(cls, plant, period: float, overlap: float) -> "FloquetProblem":
        """Equal segments T/P of a `PeriodicPlant` (one per contact position); the chatter
        frequency is read from its modal displacements q (the first m states)."""
        P = plant.positions
        return cls(plant.A0, plant.e, plant.f, np.full(P, period / P), float(overlap), plant.structural_states // 2)

    @property
    def period(self) -> float:
        return float(np.sum(self.durations))

    @property
    def n(self) -> int:
        return self.A0.shape[1]

    def exponents(self, kappa, w) -> np.ndarray:
        """(A_j + w E_j F_jᵀ) T_j, the segments of `cutting_segments` with X(t − T) = w X(t),
        for arrays κ, w of equal length K → (K, P, n, n)."""
        A, E, F = cutting_segments(self.A0, self.e, self.f, np.atleast_1d(np.asarray(kappa, dtype=float)),
                                   self.overlap)
        M = A + np.atleast_1d(w)[:, None, None, None] * (E @ np.swapaxes(F, -1, -2))
        return M * self.durations[None, :, None, None]

    def psi(self, kappa, z) -> np.ndarray:
        """Ψ(z) for arrays κ, z (broadcast to a common length K) → (K, n, n)."""
        kappa, z = np.broadcast_arrays(np.atleast_1d(np.asarray(kappa, dtype=float)),
                                       np.atleast_1d(np.asarray(z, dtype=complex)))
        with np.errstate(over="ignore", invalid="ignore"):  # callers test for non-finite Ψ
            return _revolution(expm_batched(self.exponents(kappa, 1.0 / z)))

    # -- multipliers -------------------------------------------------------------------

    def multipliers_at_zero(self) -> np.ndarray:
        """κ = 0: the delay term vanishes, Ψ does not depend on z; its n eigenvalues."""
        return np.linalg.eigvals(self.psi(0.0, 1.0)[0])

    def multiplier(self, kappa: float, guess: complex, tol: float = 1e-13, maxiter: int = 60) -> complex:
        """The Floquet multiplier nearest ``guess`` at cutting stiffness ``kappa`` (N/m),
        by secant on g(z) = λ(Ψ(z)) − z to |g| ≤ ``tol``·max(1, |z|); NaN if it diverges."""
        return multiplier_near(lambda z: self.psi(kappa, z)[0], guess, tol, maxiter)

    def unstable_count(self, kappa: float, initial: int = 24, max_depth: int = 40,
                       max_samples: int = 4000) -> Count:
        """Number of multipliers with |z| > 1 by the argument principle (module docstring).

        Parameters
        ----------
        kappa : float
            Cutting stiffness (N/m).
        initial, max_depth, max_samples : int
            Initial samples of φ ∈ [0, π], halvings, and the sample budget.

        Returns
        -------
        Count
            ``count``, the samples used, the closest approach of an eigenvalue of wΨ̃(w) to 1
            and its angle (rad), and the angles where multipliers pass near the circle.

        Raises
        ------
        ArithmeticError
            When double precision cannot resolve the count (Ψ overflows, or the sampling
            does not converge: a multiplier on the circle, or a monodromy spanning > 1e20).
        """
        if kappa == 0.0:
            lam = self.multipliers_at_zero()
            return Count(int(np.sum(np.abs(lam) > 1.0)), 1, float(np.min(np.abs(1 - np.abs(lam)))))
        series = self.circle_series(kappa)
        phi = np.linspace(0.0, np.pi, initial + 1)
        mu = _circle_eigenvalues(series, phi)
        for _ in range(max_depth):
            a, b = mu[:-1], mu[1:]
            step = np.angle(np.prod((1 - b) / (1 - a), axis=1))
            gap = np.abs(a[:, :, None] - b[:, None, :])
            # each eigenvalue against its own motion to the nearest one at the other end
            close = ((np.abs(1 - a) < 2 * gap.min(axis=2)).any(axis=1)
                     | (np.abs(1 - b) < 2 * gap.min(axis=1)).any(axis=1))
            split = (np.abs(step) > np.pi / 4) | close
            if not split.any():
                break
            if len(phi) > max_samples:
                break
            mid = 0.5 * (phi[:-1] + phi[1:])[split]
            order = np.argsort(np.concatenate([phi, mid]), kind="stable")
            phi = np.concatenate([phi, mid])[order]
            mu = np.concatenate([mu, _circle_eigenvalues(series, mid)])[order]
        if split.any():
            raise ArithmeticError(f"argument principle did not resolve at kappa = {kappa:g} "
                                  "(a multiplier on the unit circle?)")
        total = float(np.sum(np.angle(np.prod((1 - mu[1:]) / (1 - mu[:-1]), axis=1))))
        dist = np.abs(1 - mu).min(axis=1)
        pad = np.concatenate([[np.inf], dist, [np.inf]])
        minima = np.flatnonzero((dist <= pad[:-2]) & (dist <= pad[2:]) & (dist < 0.5))
        near = tuple(float(phi[i]) for i in minima[np.argsort(dist[minima])][:3])
        return Count(int(round(total / np.pi)), len(phi), float(dist.min()), float(phi[np.argmin(dist)]), near)

    def circle_series(self, kappa: float, tol: float = 1e-14) -> np.ndarray:
        """Taylor coefficients D_k of the entire Ψ̃(w) = Ψ(1/w) = Σ_k D_k w^k (`taylor`).

        Ψ̃ is a product of segment exponentials e^{(A_j + wE_jF_jᵀ)T_j}, each of which
        needs far fewer terms than the product: their coefficients are found first (from
        a few matrix exponentials per segment), and the product is evaluated from them."""
        def segments(w):
            E = expm_batched(self.exponents(np.full(len(w), kappa), w))
            if not np.all(np.isfinite(E)):
                raise ArithmeticError(f"the monodromy overflows double precision at kappa = {kappa:g}")
            return E

        C = taylor(segments, tol, 8)  # (K, P, n, n)

        def product(w):
            out = _revolution(_polyval(C, w))
            if not np.all(np.isfinite(out)):
                raise ArithmeticError(f"the monodromy overflows double precision at kappa = {kappa:g}")
            return out

        return taylor(product, tol, 32)

    # -- boundary ----------------------------------------------------------------------

    def crossing(self, kappa: float, theta: float, tol: float = 1e-11, maxiter: int = 15,
                 classify: bool = True, within: tuple[float, float] | None = None) -> Crossing | None:
        """Newton on (log κ, θ) for e^{iθ} ∈ spec Ψ_κ(e^{iθ}), from a guess; None if it
        does not converge (or leaves ``within`` = (κ_lo, κ_hi) by more than a factor 2).
        The residual is log(λ e^{−iθ}), λ the eigenvalue of Ψ nearest e^{iθ}; the Jacobian
        by forward differences, evaluated in the same batch. ``classify=False`` skips the
        direction (`classify` adds it later)."""
        u, th = np.log(kappa), float(theta)
        u_lo, u_hi = (-np.inf, 60.0) if within is None else (np.log(max(within[0], 1e-300) / 2), np.log(2 * within[1]))
        h = 1e-6

        def residuals(us, ths):
            z = np.exp(1j * np.asarray(ths))
            M = self.psi(np.exp(us), z)
            if not np.all(np.isfinite(M)):
                return np.full(len(z), np.nan + 0j)
            lam = np.linalg.eigvals(M)
            near = lam[np.arange(len(z)), np.argmin(np.abs(lam - z[:, None]), axis=1)]
            with np.errstate(divide="ignore", invalid="ignore"):  # a zero eigenvalue: not finite, handled
                return np.log(near / z)

        for _ in range(maxiter):
            r = residuals(np.array([u, u + h, u]), np.array([th, th, th + h]))
            if not np.all(np.isfinite(r)):
                return None
            if abs(r[0]) < tol:
                c = Crossing(float(np.exp(u)), float(th), 0, 0)
                return self.classify(c) if classify else c
            J = np.array([[(r[1] - r[0]).real, (r[2] - r[0]).real],
                          [(r[1] - r[0]).imag, (r[2] - r[0]).imag]]) / h
            try:
                du, dth = np.linalg.solve(J, -np.array([r[0].real, r[0].imag]))
            except np.linalg.LinAlgError:
                return None
            scale = max(1.0, abs(du) / 0.5, abs(dth) / 0.3)
            u, th = u + du / scale, th + dth / scale
            if not np.isfinite(u) or not u_lo < u < u_hi:
                return None
        return None

    def classify(self, c: Crossing) -> Crossing:
        """Direction and multiplicity of a crossing (multipliers at κ(1 ± 1e-6))."""
        kappa, theta = c.kappa, float(np.angle(np.exp(1j * c.theta)))
        real = min(abs(theta), abs(abs(theta) - np.pi)) < 1e-6
        if real:
            theta = 0.0 if abs(theta) < 1e-6 else np.pi
        z0 = np.exp(1j * theta)
        d = 1e-6
        up = abs(self.multiplier(kappa * (1 + d), z0))
        down = abs(self.multiplier(kappa * (1 - d), z0))
        return Crossing(kappa, abs(theta), 1 if up > down else -1, 1 if real else 2)

    def chatter_frequency(self, kappa: float, theta: float) -> float:
        """Chatter frequency (Hz) of the Floquet solution with multiplier e^{iθ} at κ (N/m),
        θ in rad.

        θ fixes the frequency only up to multiples of the spindle frequency. The Floquet
        solution X(t) = p(t) e^{iθt/T} (p T-periodic) is sampled over the revolution; the
        harmonic l of p with the most power in the workpiece's displacements (the modal
        coordinates, a fixed frame: under the moving tool a standing wave of circumferential
        order n would appear shifted by n spindle orders) gives |θ + 2πl| / (2πT).
        """
        z = np.exp(1j * theta)
        P, T = len(self.durations), self.period
        M = self.exponents(np.full(1, kappa), np.full(1, 1.0 / z))[0]  # (P, n, n), times T_j
        lam, V = np.linalg.eig(self.psi(kappa, z)[0])
        x = V[:, np.argmin(np.abs(lam - z))]
        rate = float(np.max(np.abs(np.linalg.eigvals(M / self.durations[:, None, None]))))
        per = int(np.ceil(max(32.0, 8 * rate * T / (2 * np.pi) / P)))
        steps = expm_batched(M / per)  # one sub-step of each segment
        t, samples, times = 0.0, [], []
        for j in range(P):
            for _ in range(per):
                samples.append(x[:self.observed] if self.observed else np.atleast_1d(self.f[j] @ x))
                times.append(t)
                x = steps[j] @ x
                t += self.durations[j] / per
        times, samples = np.array(times), np.array(samples)
        # p(t) = X(t) e^{−iθt/T} is T-periodic (samples uniform when the T_j are equal)
        c = np.fft.fft(samples * np.exp(-1j * theta * times / T)[:, None], axis=0)
        power = np.sum(np.abs(c) ** 2, axis=1)
        l = np.fft.fftfreq(len(c), 1.0 / len(c))[np.argmax(power)]
        return float(abs(theta + 2 * np.pi * l) / (2 * np.pi * T))


def taylor(f, tol: float = 1e-14, start: int = 32, max_terms: int = 4096) -> np.ndarray:
    """Taylor coefficients c_k (k < N/2) of an entire function w ↦ f(w) with real
    coefficients (arrays, leading axis over w) from its values at the N-th roots of unity
    (FFT; f(w̄) = conj f(w), so only the upper half is evaluated), N doubled from ``start``
    (reusing the values) until every coefficient of the upper half is below ``tol`` times
    the largest, per block of the first trailing axis (so the aliasing error on |w| = 1 is
    below that too). Raises ArithmeticError beyond ``max_terms``."""
    N, S = start, None
    while N <= max_terms:
        k = np.arange(N // 2 + 1) if S is None else np.arange(1, N // 2 + 1, 2)
        new = f(np.exp(2j * np.pi * k / N))
        upper = np.empty((N // 2 + 1,) + new.shape[1:], dtype=complex)
        if S is None:
            upper[:] = new
        else:  # the previous level's points are the even ones
            upper[0::2], upper[1::2] = S[:N // 4 + 1], new
        S = upper
        full = np.concatenate([S, np.conj(S[1:N // 2][::-1])])
        c = np.fft.fft(full, axis=0) / N
        size = np.abs(c).reshape(N, c.shape[1] if c.ndim > 3 else 1, -1).max(axis=2)
        if np.all(size[N // 2:].max(axis=0) <= tol * size.max(axis=0)):
            return c[:N // 2].real
        N *= 2
    raise ArithmeticError(f"more than {max_terms} Taylor terms needed")


def _circle_eigenvalues(series: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Eigenvalues μ_k of wΨ̃(w), w = e^{iφ}, from the Taylor coefficients of Ψ̃."""
    w = np.exp(1j * phi)
    return np.linalg.eigvals(w[:, None, None] * _polyval(series, w))


def _revolution(E: np.ndarray) -> np.ndarray:
    """The product over a revolution of the segment maps E (K, P, n, n), later segments left."""
    out = E[:, 0]
    for j in range(1, E.shape[1]):
        out = E[:, j] @ out
    return out


def _polyval(c: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Σ_k c_k w^k for each w (one matrix product: Vandermonde × coefficients)."""
    V = w[:, None] ** np.arange(len(c))
    return (V @ c.reshape(len(c), -1)).reshape(len(w), *c.shape[1:])


def multiplier_near(psi, guess: complex, tol: float = 1e-13, maxiter: int = 60) -> complex:
    """Root of z ∈ spec Ψ(z) near ``guess`` for any callable z ↦ Ψ(z) (n × n).

    Secant on g(z) = λ(z) − z, λ(z) the eigenvalue of Ψ(z) nearest z."""
    def lam(z):
        M = psi(z)
        if not np.all(np.isfinite(M)):
            return complex(np.nan, np.nan)
        ev = np.linalg.eigvals(M)
        return ev[np.argmin(np.abs(ev - z))]

    z0 = complex(guess)
    g0 = lam(z0) - z0
    z1 = z0 + g0
    for _ in range(maxiter):
        if not np.isfinite(z1) or not 1e-12 < abs(z1) < 1e12:
            return complex(np.nan, np.nan)
        g1 = lam(z1) - z1
        if abs(g1) <= tol * max(1.0, abs(z1)):
            return z1
        if g1 == g0 or not np.isfinite(g1):
            break
        z0, z1, g0 = z1, z1 - g1 * (z1 - z0) / (g1 - g0), g1
    return z1


def smooth_psi(A, B, period: float, z: complex, rtol: float = 1e-13) -> np.ndarray:
    """Ψ(z) for smooth T-periodic A(t), B(t) (callables → n × n): the fundamental matrix of
    Ẋ = (A(t) + B(t)/z) X over one period by an 8th-order Runge–Kutta (DOP853)."""
    from scipy.integrate import solve_ivp

    n = np.asarray(A(0.0)).shape[0]

    def rhs(t, y):
        X = y.reshape(n, n)
        return ((np.asarray(A(t)) + np.asarray(B(t)) / z) @ X).ravel()

    sol = solve_ivp(rhs, (0.0, period), np.eye(n, dtype=complex).ravel(), method="DOP853",
                    rtol=rtol, atol=1e-15)
    return sol.y[:, -1].reshape(n, n)
