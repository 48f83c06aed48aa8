"""The tuning study: case `tune` section → tuned gains, sweeps, responses and metrics (pure)."""
from __future__ import annotations

import numpy as np

from thinwall_cli.case.schema import LqrSweep, Tune
from thinwall_cli.controllers.metrics import decay_metrics, step_metrics
from thinwall_cli.controllers.responses import (
    estimation_error_impulse,
    observer_step,
    regulator_step,
)
from thinwall_cli.controllers.tuning import (
    delta_from_z,
    dual_estimator,
    output_derivative_lqr,
    with_integrator,
)
from thinwall_cli.results.layout import sweep_title
from thinwall_cli.results.store import ATTRS


def unified_plant(tune: Tune):
    """(A, B, C, dt) in the unified domain: continuous as given, discrete mapped by (7.15)."""
    m = tune.model
    A, B, C = (np.array(x, dtype=float) for x in (m.A, m.B, m.C))
    if m.domain == "discrete":
        A, B = delta_from_z(A, B, m.dt)
        return A, B, C, m.dt
    return A, B, C, None


def design(tune: Tune, sweep: LqrSweep | None = None, value: float | None = None):
    """The tuned gain for the base weights, or with one sweep parameter set to ``value``."""
    A, B, C, dt = unified_plant(tune)
    if tune.integrator:
        A, B, C, B_ref = with_integrator(A, B, C)
    else:
        B_ref = np.zeros((A.shape[0], C.shape[0]))
    w = tune.weights
    Q0 = np.diag(w.Q0)
    W = list(w.W)
    if sweep is not None:
        n = len(tune.model.A)
        C0 = np.array(tune.model.C, dtype=float)
        if sweep.base_Q0_output is not None:
            Q0[:n, :n] = sweep.base_Q0_output * C0.T @ C0
        if sweep.parameter == "W":
            W[sweep.index] = value
        elif sweep.parameter == "Q0_identity":  # Q = βI on the plant states
            Q0[:n, :n] = value * np.eye(n)
        else:  # Q = βCᵀC on the plant states
            Q0[:n, :n] = value * C0.T @ C0
    gain = output_derivative_lqr(A, B, C, Q0, list(w.R_inputs), w.R_v, W, tune.output_order,
                                 tune.input_order, dt)
    return gain, B_ref, dt


def base_estimator(tune: Tune, W=None, W_derivative=None):
    e = tune.estimator
    A = np.array(tune.model.A, dtype=float)
    C = np.array(tune.model.C, dtype=float)
    Wd = W_derivative if W_derivative is not None else e.W_derivative
    return dual_estimator(A, np.array(e.B1), C, np.array(e.D21), W if W is not None else e.W,
                          Wd if Wd is not None and np.any(Wd) else None, tune.model.dt or 1.0)


def _step(tune, gain, B_ref, dt, observer):
    """The step of reference ``tune.step_reference`` alone and the same output."""
    j = tune.step_reference
    if not observer:
        t, y = regulator_step(gain, B_ref, tune.t_final, tune.samples, dt, j)
        return t, y[:, j]
    m = tune.model
    x0 = np.array(tune.observer_initial_state if tune.observer_initial_state is not None else np.zeros(len(m.A)))
    t, y = observer_step(gain, base_estimator(tune), m.A, m.B, m.C, m.dt, tune.t_final, x0, j)
    return t, y[:, j]


def _stacked(rows: list[dict]) -> dict:
    """A list of metric dicts → one array per metric."""
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


def tune_tree(tune: Tune) -> dict:
    """/tune: base design and every sweep with responses and metrics."""
    gain, B_ref, dt = design(tune)
    t, y = _step(tune, gain, B_ref, dt, False)
    tree = {"tune/base": {"K": gain.K, "t": t, "y": y, **step_metrics(t, y),
                          ATTRS: {"domain": tune.model.domain, "dt": tune.model.dt or 0.0,
                                  "output_order": tune.output_order, "input_order": tune.input_order,
                                  "step_reference": tune.step_reference}}}
    for s in tune.sweeps:
        ys, mets, gains = [], [], []
        for v in s.values:
            g, Br, dt_ = design(tune, s, v)
            t, y = _step(tune, g, Br, dt_, s.observer)
            ys.append(y)
            gains.append(g.K)
            mets.append(step_metrics(t, y))
        attrs = {"parameter": s.parameter, "index": s.index, "observer": s.observer,
                 "figure": s.figure or s.name, "title": s.title or sweep_title(s.name),
                 "step_reference": tune.step_reference}
        if s.base_Q0_output is not None:
            attrs["base_Q0_output"] = s.base_Q0_output
        tree[f"tune/sweeps/{s.name}"] = {"values": np.array(s.values), "t": t, "y": np.array(ys), "K": np.array(gains),
                                         **_stacked(mets), ATTRS: attrs}
    if tune.estimator is not None:
        est = base_estimator(tune)
        tree["tune/estimator"] = {"F": est.F, "M": est.M}
        for s in tune.estimator_sweeps:
            errs, mets = [], []
            for v in s.values:
                W = np.array(tune.estimator.W, dtype=float)
                Wd = np.array(tune.estimator.W_derivative or np.zeros_like(W), dtype=float)
                target = W if s.parameter == "W" else Wd
                target[s.indices] = v
                e = base_estimator(tune, W, Wd)
                dt_ = tune.model.dt or 1.0
                impulses = [(int(round(time / dt_)), ch) for time, ch in s.impulses]
                err = estimation_error_impulse(e, tune.estimator.B1, tune.estimator.D21, impulses,
                                               tune.estimator.steps)
                series = err[:, tune.estimator.state]
                te = np.arange(len(series)) * dt_
                start = min(i for i, _ in impulses)
                errs.append(series)
                mets.append(decay_metrics(te[start:], series[start:]))
            tree[f"tune/estimator_sweeps/{s.name}"] = {
                "values": np.array(s.values), "t": te, "error": np.array(errs), **_stacked(mets),
                ATTRS: {"parameter": s.parameter, "indices": np.array(s.indices), "state": tune.estimator.state,
                        "first_impulse_time": min(time for time, _ in s.impulses)}}
    return tree
