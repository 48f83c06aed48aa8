"""Tuning figures (figs 7.3–7.18): step responses and estimation-error impulse responses per
sweep value, in 2-D and (for the delta-domain regulator sweeps) 3-D, with the metrics."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure


def _label(attrs, v):
    p = attrs["parameter"]
    if "indices" in attrs:  # estimator sweep: several entries of W or W_derivative together
        idx = ",".join(str(int(i) + 1) for i in np.atleast_1d(attrs["indices"]))
        return f"{'W' if p == 'W' else 'W_d'}[{idx}] = {v:g}"
    if p == "W":
        return f"W{int(attrs['index']) + 1} = {v:g}"
    if p == "Q0_identity":
        return f"Q = {v:g} I"
    return f"Q = {v:g} CᵀC"


def plot_regulator_sweep(sweep: dict, title: str, three_d: bool = False) -> Figure:
    attrs = sweep["@attrs"]
    t, Y, vals = sweep["t"], sweep["y"], sweep["values"]
    fig = Figure(figsize=(11 if three_d else 7, 4.2))
    ax = fig.add_subplot(1, 2 if three_d else 1, 1)
    for v, y in zip(vals, Y):
        ax.plot(t, y, label=_label(attrs, v))
    ax.axhline(1.0, color="k", lw=0.5, ls=":")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("output 1")
    ax.legend(fontsize=7)
    rows = "  ".join(f"{_label(attrs, v)}: OS {100 * o:.1f} %, tr {r:.3g} s, ts {s:.3g} s, ripple {p:.3f}"
                     for v, o, r, s, p in zip(vals, sweep["overshoot"], sweep["rise_time"],
                                              sweep["settling_time"], sweep["ripple"]))
    ax.set_title(title + (" (observer-based)" if attrs.get("observer") else ""), fontsize=9)
    if three_d:
        ax3 = fig.add_subplot(1, 2, 2, projection="3d")
        for i, (v, y) in enumerate(zip(vals, Y)):
            ax3.plot(t, np.full_like(t, i), y)
        ax3.set_yticks(range(len(vals)))
        ax3.set_yticklabels([f"{v:g}" for v in vals], fontsize=7)
        ax3.set_xlabel("time (s)")
        ax3.set_ylabel(attrs["parameter"])
    fig.text(0.01, 0.005, rows, fontsize=5, wrap=True)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig


def plot_estimator_sweep(sweep: dict, title: str) -> Figure:
    attrs = sweep["@attrs"]
    t, E, vals = sweep["t"], sweep["error"], sweep["values"]
    fig = Figure(figsize=(7, 4.2))
    ax = fig.subplots()
    for v, e in zip(vals, E):
        ax.plot(t, e, label=_label(attrs, v))
    ax.axhline(0.0, color="k", lw=0.5)
    t0 = float(attrs.get("first_impulse_time", t[0]))
    finite = np.asarray(sweep["settling_time"])[np.isfinite(sweep["settling_time"])]
    if finite.size:  # show the transient, not the whole (mostly zero) record
        span = 1.5 * finite.max()
        ax.set_xlim(max(t[0], t0 - 0.1 * span), min(t[-1], t0 + span))
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"estimation error, state {int(attrs['state']) + 1}")
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    rows = "  ".join(f"{_label(attrs, v)}: ts {s:.3g} s, peak {p:.3g}, max slope/peak {m:.3g}"
                     for v, s, p, m in zip(vals, sweep["settling_time"], sweep["peak"], sweep["max_slope"]))
    fig.text(0.01, 0.005, rows, fontsize=5, wrap=True)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig


def tuning_figures(result: dict) -> dict:
    figs = {}
    tune = result["tune"]
    discrete = tune["base"]["@attrs"]["domain"] == "discrete"
    for name, sweep in tune.get("sweeps", {}).items():
        three_d = discrete and not sweep["@attrs"].get("observer")
        figs[name] = plot_regulator_sweep(sweep, name.replace("_", " "), three_d)
    for name, sweep in tune.get("estimator_sweeps", {}).items():
        figs[name] = plot_estimator_sweep(sweep, name.replace("_", " "))
    return figs
