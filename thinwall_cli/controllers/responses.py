"""Closed-loop step responses of tuned regulators and impulse responses of estimation errors."""
from __future__ import annotations

import numpy as np

from thinwall_cli.controllers.tuning import DualEstimator, TunedGain
from thinwall_cli.methods.linalg import block_exponential


def regulator_step(gain: TunedGain, B_ref: np.ndarray, t_final: float, samples: int = 2001,
                   dt: float | None = None, reference: int = 0):
    """Unit step of reference ``reference`` (the others stay 0, as in the dissertation's
    figures) on the integrator input of a tuned regulator, state feedback; ``t_final`` and
    ``dt`` in s.

    Continuous (``dt`` None): ρX̃ = (Ã − B̃K̃)X̃ + B_r r, sampled exactly on ``samples`` points.
    Delta: X̃(k+1) = X̃(k) + Δ((Ã − B̃K̃)X̃(k) + B_r r), t = kΔ up to ``t_final``.
    Returns (t, y) with y (len(t), outputs).
    """
    m = gain.model
    Acl = m.A - m.B @ gain.K
    Br = np.vstack([B_ref, np.zeros((m.A.shape[0] - B_ref.shape[0], B_ref.shape[1]))])
    q = B_ref.shape[1]
    r = np.eye(q)[reference]
    Cy = m.C[:q]
    if dt is None:
        t = np.linspace(0.0, t_final, samples)
        P, VB = block_exponential(Acl, Br, t[1] - t[0])
        step = lambda x: P @ x + VB @ r  # noqa: E731
    else:
        t = np.arange(0.0, t_final + 0.5 * dt, dt)
        Az, Bz = np.eye(Acl.shape[0]) + dt * Acl, dt * Br
        step = lambda x: Az @ x + Bz @ r  # noqa: E731
    x = np.zeros(Acl.shape[0])
    y = np.empty((len(t), q))
    for i in range(len(t)):
        y[i] = Cy @ x
        x = step(x)
    return t, y


def observer_step(gain: TunedGain, estimator: DualEstimator, A_z, B_z, C, dt: float, t_final: float,
                  x0: np.ndarray, reference: int = 0):
    """Step of reference ``reference`` with the regulator acting on Kalman-filter estimates
    (figs 7.13, 7.14).

    The plant (A_z, B_z, C) starts from ``x0``, unknown to the filter (which starts at 0);
    the integrator x_i(k+1) = x_i − Δ(y − r) and the held input u(k+1) = u + Δv are the
    controller's own states, v = −K̃ [x̂(k|k); x_i; u].
    """
    A_z, B_z, C = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (A_z, B_z, C))
    n, m = B_z.shape
    q = C.shape[0]
    t = np.arange(0.0, t_final + 0.5 * dt, dt)
    x = np.asarray(x0, dtype=float).copy()
    xe = np.zeros(estimator.A.shape[0])  # x̂(k|k−1), possibly with weighting-filter states
    xi = np.zeros(q)
    u = np.zeros(m)
    r = np.eye(q)[reference]
    ne = estimator.n_plant
    y_out = np.empty((len(t), q))
    for k in range(len(t)):
        y = C @ x
        y_out[k] = y
        innov = y - estimator.C2 @ xe
        x_filt = xe + estimator.M @ innov  # (6.75)
        v = -gain.K @ np.concatenate([x_filt[:ne], xi, u])
        xe_next = estimator.A @ xe + estimator.F @ innov
        xe_next[:ne] += B_z @ u  # known input (6.62)
        x = A_z @ x + B_z @ u
        xi = xi + dt * (r - y)
        u = u + dt * v
        xe = xe_next
    return t, y_out


def estimation_error_impulse(estimator: DualEstimator, B1, D21, impulses, steps: int):
    """Estimation error ε(k) = x̂(k|k−1) − x(k) of the plant's states after noise impulses.

    Simulated in error coordinates, E = x̂_e − [x; 0], which obey (6.64)
    E⁺ = (A_e − F C_e) E + (F D21 − [B1; 0]) w even when the estimator carries extra
    weighting-filter states (A_e [x; 0] = [A x; 0] and C_e [x; 0] = C2 x), so an unstable
    plant does not make the error a difference of two diverging signals.
    ``impulses``: list of (step, channel) unit impulses of w. Returns (steps, n).
    """
    B1, D21 = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (B1, D21))
    n, nw = B1.shape
    Ae = estimator.A - estimator.F @ estimator.C2
    Bw = estimator.F @ D21
    Bw[:n] -= B1
    E = np.zeros(Ae.shape[0])
    err = np.empty((steps, n))
    for k in range(steps):
        w = np.zeros(nw)
        for step, channel in impulses:
            if step == k:
                w[channel] += 1.0
        err[k] = E[:n]
        E = Ae @ E + Bw @ w
    return err
