"""Counting unstable multipliers: the argument principle on a circle (`winding_samples`),
its result (`Count`) and the zeros it locates, a crossing of the unit circle and its
direction. Shared by the exact method, its closed loop and the step characteristic."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from thinwall_cli.errors import PrecisionLimit


@dataclass(frozen=True)
class Count:
    """Unstable multipliers at one κ: ``count`` (|z| > 1), ``samples`` of the circle used,
    ``closest`` = min |1 − μ_k| over the samples (0 would be a multiplier on the circle),
    ``near`` the angles of the (at most 3) deepest local minima of min_k |1 − μ_k| below 0.5,
    where multipliers pass near the circle: seeds for `FloquetProblem.crossing`;
    ``kappa_rate`` the largest |∂ log h/∂κ| over the samples: near a zero of h at distance ρ
    from the circle moving at |dw/dκ| it is ≈ |dw/dκ|/ρ, so Δκ · kappa_rate < 1/2 at both
    ends of an interval means no multiplier reaches the circle inside it, to first order."""

    count: int
    samples: int
    closest: float
    closest_theta: float = float("nan")
    near: tuple = ()
    kappa_rate: float = 0.0  # max over the samples of |d log h/dκ| (1/(N/m)): step control in κ
    zeros: tuple = ()  # estimates of the multipliers counted (`zeros_inside`; up to ESTIMATE of them)
    # the samples φ of a count on the unit circle, d log h/dφ and ∂ log h/∂κ there (`lobes._rate_of`)
    phi: np.ndarray | None = field(default=None, compare=False, repr=False)
    rates: np.ndarray | None = field(default=None, compare=False, repr=False)
    krates: np.ndarray | None = field(default=None, compare=False, repr=False)

ESTIMATE = 8  # the most multipliers a count estimates from its samples (`zeros_inside`)


@dataclass(frozen=True)
class Crossing:
    """A multiplier e^{iθ} on the unit circle at κ; ``direction`` +1 when it leaves the disk
    with growing κ (loss of stability), −1 when it enters; ``multiplicity`` 2 for a complex
    pair (θ ∉ {0, π}), 1 for a real multiplier."""

    kappa: float
    theta: float
    direction: int
    multiplicity: int


def direction_of(problem, kappa: float, up: float, down: float, d: float = 1e-5) -> int:
    """A crossing's direction from |z| of its multiplier at κ(1 ± 1e-6) (``up``, ``down``);
    where Newton lost it there (NaN), from the problem's counts at κ(1 ± ``d``); −1 where
    neither tells (`_CountRefiner.verify`'s gap counts then correct it)."""
    if np.isfinite(up) and np.isfinite(down):
        return 1 if up > down else -1
    try:
        n_up, n_down = (problem.unstable_count(kappa * (1 + s * d)).count for s in (1, -1))
    except ArithmeticError:
        return -1
    return 1 if n_up > n_down else -1


def winding_samples(circle, initial: int, max_depth: int, max_samples: int, kappa: float, estimate: int = 0):
    """The adaptive samples of φ ∈ [0, π] for the argument principle: ``circle(φ)`` gives
    h's phase factor, log|h|, d log h/dφ and ∂ log h/∂κ; an interval is halved while its
    phase step exceeds π/4 or, to first order from either end, log h moves by more than 1
    across it. Returns φ, the winding number over the whole circle (h(w̄) = conj h(w)), the
    indices of the (at most 3) local minima of |h|, nearest zero first (distance ≈
    1/|d log h/dφ|): where multipliers pass near the circle, d log h/dφ and ∂ log h/∂κ at
    the samples, and, where the winding number is 1 … ``estimate``, estimates of the zeros
    inside in the variable e^{iφ} (`zeros_inside`; else ()). ArithmeticError if unresolved."""
    phi = np.linspace(0.0, np.pi, initial + 1)
    sign, logabs, rate, krate = circle(phi)
    split = np.zeros(1, dtype=bool)
    noisy = 0
    for _ in range(max_depth):
        step = np.angle(sign[1:] / sign[:-1])
        reach = np.diff(phi) * np.maximum(np.abs(rate[:-1]), np.abs(rate[1:]))
        split = (np.abs(step) > np.pi / 4) | (reach > 1.0)
        # h is entire: where both ends' rates put every zero two steps away, log h moves as
        # the trapezoid of its rate to a few 1e-2 (≈ (Δφ/D)³/6 per zero at distance D); a
        # mismatch of 1/2 there is rounding noise in h (Ψ beyond double precision), which no
        # number of samples resolves. The ends' rates can also understate a zero whose
        # contributions cancel (a conjugate pair straddling φ = π: the rate at π is the pair's
        # real part only), so such intervals alone are halved once, and the count fails only
        # where a mismatch is still there then (a real zero's falls 8× a halving; three such
        # rounds cost the stiff tube's failing counts 1.7× their time, one 1.1×)
        fine = (reach <= 0.5) & (np.abs(step) <= np.pi / 4)
        moved = np.diff(logabs) + 1j * step - 0.5 * np.diff(phi) * (rate[:-1] + rate[1:])
        bad = fine & (np.abs(moved) > 0.5)
        noisy = noisy + 1 if bad.any() else 0
        if noisy > 1:
            raise PrecisionLimit(f"h is rounding noise at kappa = {kappa:g} (beyond double precision)")
        split = bad if noisy else split
        if not split.any() or len(phi) > max_samples:
            break
        mid = 0.5 * (phi[:-1] + phi[1:])[split]
        order = np.argsort(np.concatenate([phi, mid]), kind="stable")
        phi = np.concatenate([phi, mid])[order]
        sign, logabs, rate, krate = (np.concatenate([x, y])[order]
                                     for x, y in zip((sign, logabs, rate, krate), circle(mid)))
    if split.any():
        raise PrecisionLimit(f"argument principle did not resolve at kappa = {kappa:g} "
                              "(a multiplier on the unit circle?)")
    steps = np.angle(sign[1:] / sign[:-1])
    count = int(round(float(np.sum(steps)) / np.pi))
    pad = np.concatenate([[np.inf], logabs, [np.inf]])
    minima = np.flatnonzero((logabs <= pad[:-2]) & (logabs <= pad[2:]))
    zeros = ()
    if 0 < count <= estimate:
        zeros = zeros_inside(phi, logabs + 1j * np.concatenate([[0.0], np.cumsum(steps)]), rate, count)
    return phi, count, minima[np.argsort(-np.abs(rate[minima]))][:3], rate, krate, zeros


def zeros_inside(phi: np.ndarray, logh: np.ndarray, rate: np.ndarray, count: int) -> tuple:
    """Estimates of the ``count`` zeros inside |ŵ| < 1 of an entire h with real coefficients
    from its samples on ŵ = e^{iφ}, φ ∈ [0, π] (log h continuous, up to a constant, and
    d log h/dφ): the power sums s_p = Σ ŵ_i^p = (1/2πi)∮ ŵ^p d log h = Im(I_p)/π with
    I_p = ∫_0^π ŵ^p d log h = [ŵ^p log h]_0^π − ∫_0^π ipŵ^p log h dφ (by parts: log h is
    smooth where d log h/dφ peaks, near a zero by the circle), the last integral by the
    trapezoid rule with its end-derivative correction (fourth order), then the zeros as
    roots of the polynomial Newton's identities give. Starting points for Newton, not
    results: a few per cent off where the samples are coarse (the count's own), worse as
    the count grows (the identities amplify the sums' errors)."""
    w, d = np.exp(1j * phi), np.diff(phi)
    s = []
    for p in range(1, count + 1):
        wp = w ** p
        F, dF = 1j * p * wp * logh, 1j * p * wp * (1j * p * logh + rate)
        J = np.sum(0.5 * d * (F[1:] + F[:-1]) + d ** 2 / 12 * (dF[:-1] - dF[1:]))
        s.append(float((wp[-1] * logh[-1] - wp[0] * logh[0] - J).imag) / np.pi)
    e = [1.0]  # elementary symmetric functions: k e_k = Σ_{i ≤ k} (−1)^{i−1} e_{k−i} s_i
    for k in range(1, count + 1):
        e.append(sum((-1) ** (i - 1) * e[k - i] * s[i - 1] for i in range(1, k + 1)) / k)
    with np.errstate(all="ignore"):
        roots = np.roots([(-1) ** k * e[k] for k in range(count + 1)])
    return tuple(complex(r) for r in roots if np.isfinite(r) and 0 < abs(r) < 1)
