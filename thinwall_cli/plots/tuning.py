"""Tuning figures (figs 7.3–7.18): step responses and estimation-error impulse responses per
sweep value, in 2-D and (for the delta-domain regulator sweeps) 3-D, with the metrics."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from thinwall_cli.results.layout import sweep_title


def _label(attrs, v):
    p = attrs["parameter"]
    if "indices" in attrs:  # estimator sweep: several entries of W or W_derivative together
        idx = ",".join(str(int(i) + 1) for i in np.atleast_1d(attrs["indices"]))
        return f"{'W' if p == 'W' else 'W_d'}[{idx}] = {v:g}"
    base = f"Q = {attrs['base_Q0_output']:g} CᵀC, " if "base_Q0_output" in attrs else ""
    if p == "W":
        return f"{base}W{int(attrs['index']) + 1} = {v:g}"
    if p == "Q0_identity":
        return f"Q = {v:g} I"
    return f"Q = {v:g} CᵀC"


def _metric_table(fig, rows, top: float):
    """Metrics under the axes, one line per curve, in a legible font."""
    text = "\n".join(rows)
    fig.text(0.01, top, text, fontsize=7, family="monospace", va="top")


def plot_regulator_sweep(sweeps: list[dict], three_d: bool = False) -> Figure:
    """Step responses of one or more regulator sweeps (the same figure), with overshoot,
    undershoot, ripple, rise and settling time per curve; a 3-D panel for delta-domain ones."""
    curves = [(sw["@attrs"], v, sw["t"], y, {m: sw[m][i] for m in ("overshoot", "undershoot", "ripple",
                                                                   "rise_time", "settling_time")})
              for sw in sweeps for i, (v, y) in enumerate(zip(sw["values"], sw["y"]))]
    attrs0 = sweeps[0]["@attrs"]
    n = len(curves)
    fig = Figure(figsize=(11 if three_d else 7.5, 4.2 + 0.16 * n))
    bottom = (0.16 * n + 0.5) / (4.2 + 0.16 * n)
    ax = fig.add_subplot(1, 2 if three_d else 1, 1)
    rows = [f"{'curve':<28} {'overshoot':>9} {'undershoot':>10} {'ripple':>7} {'rise (s)':>9} {'settle (s)':>10}"]
    for attrs, v, t, y, m in curves:
        label = _label(attrs, v)
        ax.plot(t, y, label=label)
        rows.append(f"{label:<28} {100 * m['overshoot']:8.1f}% {100 * m['undershoot']:9.1f}% {m['ripple']:7.3f} "
                    f"{m['rise_time']:9.3g} {m['settling_time']:10.3g}")
    ax.axhline(1.0, color="k", lw=0.5, ls=":")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"output {int(attrs0.get('step_reference', 0)) + 1} (step on reference "
                  f"{int(attrs0.get('step_reference', 0)) + 1} alone)")
    ax.legend(fontsize=7)
    titles = dict.fromkeys(sw["@attrs"].get("title", "") for sw in sweeps)
    ax.set_title("; ".join(titles) + (" (observer-based)" if attrs0.get("observer") else ""), fontsize=9)
    if three_d:
        ax3 = fig.add_subplot(1, 2, 2, projection="3d")
        for i, (attrs, v, t, y, _) in enumerate(curves):
            ax3.plot(t, np.full_like(t, i), y)
        ax3.set_yticks(range(n))
        ax3.set_yticklabels([f"{v:g}" for _, v, *_ in curves], fontsize=7)
        ax3.set_xlabel("time (s)")
        ax3.set_ylabel("swept weight")
        ax3.set_zlabel("output")
    fig.tight_layout(rect=(0, bottom, 1, 1))
    _metric_table(fig, rows, bottom - 0.02)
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
    rows = [f"{'curve':<22} {'settle (s)':>10} {'peak':>10} {'max slope/peak (1/s)':>21}"]
    rows += [f"{_label(attrs, v):<22} {s:10.3g} {p:10.3g} {m:21.4g}"
             for v, s, p, m in zip(vals, sweep["settling_time"], sweep["peak"], sweep["max_slope"])]
    bottom = (0.16 * len(rows) + 0.3) / 4.2
    fig.tight_layout(rect=(0, bottom, 1, 1))
    _metric_table(fig, rows, bottom - 0.02)
    return fig


def tuning_figures(result: dict) -> dict:
    """One figure per regulator-sweep figure name (sweeps sharing ``figure`` drawn together)
    and per estimator sweep."""
    figs = {}
    tune = result["tune"]
    discrete = tune["base"]["@attrs"]["domain"] == "discrete"
    groups = {}
    for name, sweep in tune.get("sweeps", {}).items():
        groups.setdefault(sweep["@attrs"].get("figure", name), []).append(sweep)
    for name, sweeps in groups.items():
        three_d = discrete and not sweeps[0]["@attrs"].get("observer")
        figs[name] = plot_regulator_sweep(sweeps, three_d)
    for name, sweep in tune.get("estimator_sweeps", {}).items():
        figs[name] = plot_estimator_sweep(sweep, sweep_title(name))
    return figs

