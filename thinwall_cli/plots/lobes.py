"""Stability-lobe figures (figs 4.1, 4.2, 5.5, 5.6, 5.8, 5.9) from `/lobes` and `/sdof`."""
from __future__ import annotations

import textwrap

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, NullFormatter

from thinwall_cli.plots.layout import ReadableLogTicks, legend_below, legends_right
from thinwall_cli.results.queries import (
    absolute_limit,
    limit_at_range_end,
    lobe_highlights,
    process_damping_speed,
    reported_limit,
    rising_at_ends,
)

STYLE = {"no_arm": dict(color="k", ls="-", label="no arm (exact)"),
         "passive_arm": dict(color="C3", ls="-", label="passive arm (exact)"),
         "no_arm_sdm": dict(color="0.5", ls=":", label="no arm, ch. 2 SDM"),
         "passive_arm_sdm": dict(color="C1", ls=":", label="passive arm, ch. 2 SDM"),
         "no_arm_isolated": dict(color="C0", ls="-", label="no arm, κ-isolated (ch. 5)"),
         "passive_arm_isolated": dict(color="C4", ls="--", label="passive arm, κ-isolated (ch. 5)")}


SHADE = dict(color="C2", alpha=0.25, lw=0)  # the stable region: (202, 231, 202) on white, contrast 1.3:1

# the legend's words for what is drawn in each curve's colour (one entry for all curves)
FOLDS = "fold (dotted drop): an unstable island opens below the curve, which jumps down there"
MINIMA = "lobe minima of the traced curve"
LIMIT = "absolute limit (dashed, in the curve's colour): below it the cut is stable at every speed of the range"
BEST = "best speeds: the highest lobe peaks"
RISING = "still rising at the end of the range: the best speed may lie beyond it"

REGENERATIVE = "_regenerative"  # a table's regenerative-only twin (process damping; studies/lobes.py)


def style_of(lobes: dict, v: str) -> dict:
    """The line style of table ``v``: `STYLE`'s; with process damping its label says so, and
    its regenerative-only twin ``<v>_regenerative`` is drawn in the same colour, dashed and
    thinner."""
    if v.endswith(REGENERATIVE) and v[:-len(REGENERATIVE)] in lobes:
        base = STYLE.get(v[:-len(REGENERATIVE)], {"label": v[:-len(REGENERATIVE)]})
        return {**base, "ls": "--", "lw": 0.9, "alpha": 0.8, "label": base["label"] + ", regenerative only"}
    style = STYLE.get(v, {"label": v})
    if v + REGENERATIVE in lobes:
        return {**style, "label": style["label"] + ", with process damping"}
    return style


def method_words(attrs: dict) -> str:
    """A table's method in plain words, for titles."""
    method, rule = attrs.get("method", ""), attrs.get("substeps_rule", "")
    if method == "exact":
        return "exact (Floquet, no discretization)"
    name = {"sdm": "semi-discretized (ch. 2)", "isolated": "κ-isolated semi-discretization (ch. 5)"}.get(method, method)
    if rule.startswith("fixed: "):
        m = rule.split()[1]
        return f"{name}, {m} step{'s' if m != '1' else ''} per element pass" + (" (as published)" if m == "1" else "")
    if rule.startswith("converged"):
        return f"{name}, steps refined to convergence"
    return name


def traced_curve(table) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The traced lobe curve of a table (``branches``), in speed order: (rpm, κ, drawn)
    with ``drawn[j]`` False where the span from point j to j + 1 was not traced (a gap, an
    interval not traced, or a point not certified): never drawn or shaded as a curve."""
    b = table.get("branches")
    if not isinstance(b, dict) or not len(b.get("kappa", ())):
        return None
    rpm, k = np.asarray(b["speed_rpm"], dtype=float), np.asarray(b["kappa"], dtype=float)
    key = np.asarray(b["interval"]) * 100000 + np.asarray(b["branch"])
    same = key[1:] == key[:-1]
    # a cusp ends one branch and starts the next at the same point: the curve goes on
    cusp = ~same & np.isclose(rpm[1:], rpm[:-1], rtol=1e-12, atol=0) & np.isclose(k[1:], k[:-1], rtol=1e-9)
    # consecutive intervals meet at a grid speed
    grid = ~same & (np.asarray(b["interval"])[1:] == np.asarray(b["interval"])[:-1] + 1) & np.isclose(rpm[1:], rpm[:-1])
    ok = np.asarray(b["certified"], dtype=bool)
    return rpm, k, np.append((same | cusp | grid) & ok[1:] & ok[:-1], False)


def known(table) -> np.ndarray:
    """Speeds whose κ_crit was computed and certified: the only ones drawn or shaded."""
    return (np.asarray(table["status"]) >= 0) & np.asarray(table["certified"], dtype=bool)


def _certified_kappa(table) -> np.ndarray:
    """κ_crit where computed and certified, else NaN (a line breaks there)."""
    return np.where(known(table), np.asarray(table["kappa_crit"], dtype=float), np.nan)


def grid_curve(table, kappa_max: float) -> np.ndarray:
    """`_certified_kappa` with κ_max where stable over the whole range: what is drawn and
    shaded per grid speed (NaN where not computed or not certified)."""
    k = _certified_kappa(table)
    return np.where(np.isposinf(k), kappa_max, k)


def _curve(ax, table, floor=0.0, kappa_max=np.inf, note="", **style) -> str:
    """κ_crit against speed: the traced curve where the table has one (the grid speeds as
    dots, its lobe minima as ▼ and its folds as dotted drops), else the grid's polyline
    through the certified speeds; speeds unstable at κ = 0 are marked with × at ``floor``,
    speeds not computed with | and speeds not certified with ? there (never a line through
    them). Returns the curve's legend label: its style's, ", traced", and ``note``."""
    rpm = np.asarray(table["speed_rpm"], dtype=float)
    ok = known(table)
    k = grid_curve(table, kappa_max)
    traced = traced_curve(table)
    name = style.get("label", "")
    label = name + (", traced" if traced is not None else "") + note
    if traced is None:
        line = _certified_kappa(table)
        ax.plot(rpm, np.where(np.isfinite(line), line, np.nan), **{**style, "label": label})  # breaks where not known
        if not ok.all():  # isolated computed speeds have no line to either side
            ax.plot(rpm[ok], k[ok], ".", ms=3, color=style.get("color"))
    else:
        r, kk, drawn = traced
        cut = np.flatnonzero(~drawn[:-1]) + 1  # a NaN after every span not traced breaks the line
        ax.plot(np.insert(r, cut, np.nan), np.insert(kk, cut, np.nan), **{**style, "label": label})
        ax.plot(rpm[ok], k[ok], ".", ms=2.5, color=style.get("color"))
        m = table.get("minima", {})
        if len(m.get("kappa", ())):
            ax.plot(m["speed_rpm"], m["kappa"], "v", ms=3, color=style.get("color"), alpha=0.7, label=MINIMA)
        f = table.get("folds", {})
        if len(f.get("kappa", ())):  # the traced branch above and the fold below it, at one speed
            x = np.repeat(np.asarray(f["speed_rpm"], dtype=float), 3)
            x[2::3] = np.nan
            y = np.column_stack([f["kappa_above"], f["kappa"], np.full(len(f["kappa"]), np.nan)]).ravel()
            ax.plot(x, y, ":", color=style.get("color"), lw=1.2, label=FOLDS)
    status = np.asarray(table["status"])
    for mask, marker, what in ((ok & (status == 1), "x", "unstable at κ = 0"),
                               (status < 0, "|", "not computed"),
                               ((status >= 0) & ~ok, "$?$", "not certified")):
        if mask.any():
            ax.plot(rpm[mask], np.full(mask.sum(), floor), marker, color=style.get("color"), ms=7,
                    label=f"{name}: {what} ({int(mask.sum())} speeds)")
    return label


def _tube_variants(lobes):
    return [v for v in lobes if not v.startswith("sdof") and v not in ("controlled", "controlled_limit")]


def _controlled_markers(ax, ctl):
    """Figs 4.2, 4.3: per design speed the κ range of the LQG controller — × highest κ on
    the design model, ○ on the plant with more modes, ■ on the converged plant, ◆ on the
    exact closed loop (and ★ for the resolved design, ``design_substeps: auto``), ▲ lowest κ
    (design model) — and the target as a dash-dot line."""
    rpm = ctl["speed_rpm"]
    ax.axhline(ctl["@attrs"]["target_kappa"], color="C4", ls="-.", lw=0.8, label="design target κ")
    for key, marker, color, label in (("design", "x", "k", "controlled, design model (7 modes, k = 18): highest κ"),
                                      ("modes", "o", "C0", f"controlled, {ctl['@attrs']['check_modes']}-mode plant"),
                                      ("converged", "s", "C3",
                                       f"controlled, converged plant (m = {ctl['@attrs']['check_substeps']})")):
        high = np.where(np.isfinite(ctl[f"kappa_high_{key}"]), ctl[f"kappa_high_{key}"], np.nan)
        ax.plot(rpm, high, marker, color=color, ms=6, mfc="none" if marker != "x" else None, label=label)
    for key, marker, color, label in (("plant", "D", "C2", "controlled (k = 18 design), plant: exact closed loop"),
                                      ("resolved_plant", "*", "C1", "resolved design, plant: exact closed loop")):
        if f"kappa_high_{key}" in ctl:
            high = np.asarray(ctl[f"kappa_high_{key}"], dtype=float)
            ax.plot(rpm, np.where(np.isfinite(high), high, np.nan), marker, color=color, ms=7, label=label)
    low = np.asarray(ctl["kappa_low_design"], dtype=float)
    show = np.isfinite(low) & (low > 0)
    if show.any():
        ax.plot(rpm[show], low[show], "^", color="m", ms=5, label="controlled, design model: lowest κ")


def _controlled_limit(ax, lim):
    """The controlled lobe diagram (``design.target_kappa: max``): per speed the highest
    target whose LQG holds [0, κ_t] on the exact closed loop — a solid line with dots for
    the case's weights, the envelope over every control weight r dashed — and the absolute
    limit with control."""
    rpm, k = lim["speed_rpm"], np.asarray(lim["kappa_limit"], dtype=float)
    rs = np.atleast_1d(lim["@attrs"]["r_weights"])
    ms = np.broadcast_to(np.atleast_1d(lim["@attrs"]["design_substeps"]), rs.shape)
    names = [f"r = {r:g}" + (f", m = {m}" if len(set(ms)) > 1 else "") for r, m in zip(rs, ms)]
    ax.plot(rpm, k[0], "-o", color="C1", ms=3, lw=1.4,
            label=f"with the LQG ({names[0]}): highest κ_t held on [0, κ_t], exact closed loop")
    if len(rs) > 1:
        ax.plot(rpm, lim["envelope_kappa"], "--", color="C1", lw=1.0, label="envelope over " + "; ".join(names))
    if np.isfinite(k[0]).any():
        i = absolute_limit(k[0])
        ax.axhline(k[0][i], color="C1", lw=0.8, ls=":", label=f"absolute limit with control {k[0][i]:.4g} N/m "
                   f"at {rpm[i]:g} rpm")


def _robust_markers(ax, robust: dict, floor: float):
    """Fig 5.9: per robust design the κ range asked for (pentagrams joined by a line) and the
    interval the controller stabilises by the κ sweep: on its design model (thick bar just
    right of the speed) and on the plant (thin bar just left: the exact closed loop, else
    the converged plant of ``check_substeps``); with ``robust.published`` the "as published"
    (k = 18) design's interval on the exact plant beside them (dashed bar further left)."""
    for rpm, group in robust.items():
        s = float(rpm)
        for j, name in enumerate(sorted(k for k in group if k.startswith("range_"))):
            g = group[name]
            a = g["@attrs"]
            color = ("navy", "m", "C8", "C9")[j % 4]
            lo, hi = max(a["kappa_low"], floor), a["kappa_high"]
            ax.plot([s, s], [lo, hi], "-p", color=color, ms=8, lw=1.2,
                    label=f"robust range [{a['kappa_low']:.3g}, {a['kappa_high']:.3g}] at {s:g} rpm")
            ds = int(a.get("design_substeps", 1))
            plant = ("interval_plant", "exact plant") if "interval_plant" in g else \
                ("interval_converged", f"converged plant (m = {int(a['check_substeps'])})")
            bars = [(g, "interval_design", 25, 5, "-", f"{ds} step(s)/pass design, its model"),
                    (g, plant[0], -25, 2, "-", f"{ds} step(s)/pass design, {plant[1]}")]
            if "published" in g:
                bars.append((g["published"], "interval_plant", -60, 2, "--", "k = 18 design (as published), exact plant"))
            for src, key, dx, lw, style, label in bars:
                iv = src[key]
                low, high = float(iv["low"]), float(iv["high"])
                if np.isfinite(low):
                    top = high if np.isfinite(high) else ax.get_ylim()[1]
                    ax.plot([s + dx, s + dx], [max(low, floor), top], style, color=color, lw=lw, alpha=0.6,
                            label=f"  {label}: [{low:.3g}, {high:.3g}]")
                else:
                    ax.plot([], [], style, color=color, lw=lw, label=f"  {label}: stable nowhere below the centre")


def _powers(y, _pos) -> str:
    """A κ tick label as m×10^e (10^e for m = 1)."""
    if y <= 0:
        return ""
    m, e = f"{y:.2e}".split("e")
    m = m.rstrip("0").rstrip(".")
    return f"$10^{{{int(e)}}}$" if m == "1" else f"${m}\\times10^{{{int(e)}}}$"


def _window(table: dict, lo: float, hi: float) -> dict:
    """A lobe table cut to the speeds [lo, hi]: its grid rows and its traced groups."""
    rpm = np.asarray(table["speed_rpm"], dtype=float)
    inside = (rpm >= lo) & (rpm <= hi)
    out = {key: (val[inside] if isinstance(val, np.ndarray) and val.ndim and len(val) == len(rpm) else val)
           for key, val in table.items()}
    for group in ("branches", "minima", "cusps", "folds"):
        g = out.get(group)
        if isinstance(g, dict) and "speed_rpm" in g:
            keep = (np.asarray(g["speed_rpm"]) >= lo) & (np.asarray(g["speed_rpm"]) <= hi)
            out[group] = {key: np.asarray(val)[keep] for key, val in g.items()}
    return out


def _absolute_limit(ax, table, style: dict) -> str | None:
    """A table's absolute limit (`reported_limit`) as a dashed line in its colour. Returns its words
    for the curve's legend entry: in N/m and, with a specific cutting force K_c, as b_lim in
    mm; over how many speeds where not all were computed and certified; and, where it sits
    at a range end (`limit_at_range_end`), that it may be lower beyond. None where the table
    has no finite κ_crit."""
    limit = reported_limit(table)
    if limit is None:
        return None
    at, kappa = limit
    rpm = np.asarray(table["speed_rpm"], dtype=float)
    ok = known(table)
    over = f" over {int(ok.sum())} of {len(ok)} speeds" if not ok.all() else ""
    end = limit_at_range_end(np.where(ok, np.asarray(table["kappa_crit"], dtype=float), np.nan), rpm, at)
    beyond = "" if end is None else f" (at the range {'start' if end == 0 else 'end'}: may be lower beyond)"
    kc = table["@attrs"].get("specific_force")
    mm = f" = b_lim {1e3 * kappa / kc:.3g} mm" if kc else ""
    ax.axhline(kappa, color=style.get("color", "k"), lw=0.8, ls=(0, (5, 3)), label=LIMIT)
    return f"absolute limit {kappa:.4g} N/m{mm} at {at:.1f} rpm{over}{beyond}"


def _best_speeds(ax, table, style: dict) -> list[str]:
    """The best speeds the summary names (`lobe_highlights`: the highest interior lobe peaks
    of the computed and certified grid) as ★ on the curve, and a range end where the curve
    still rises above every peak (`rising_at_ends`) as an open arrow there: the best speed
    may lie beyond the range. Returns their words for the curve's legend entry."""
    rpm = np.asarray(table["speed_rpm"], dtype=float)
    k = np.where(known(table), np.asarray(table["kappa_crit"], dtype=float), np.nan)
    if not np.isfinite(k).any():
        return []
    _, peaks = lobe_highlights(k)
    color = style.get("color", "k")
    words = []
    if peaks:
        ax.plot(rpm[peaks], k[peaks], "*", ls="none", ms=10, color=color, mec="k", mew=0.5, zorder=3, label=BEST)
        words.append(f"best speed{'s' if len(peaks) > 1 else ''} " + ", ".join(f"{rpm[j]:.0f}" for j in peaks) + " rpm")
    for j in rising_at_ends(k):
        ax.plot([rpm[j]], [k[j]], "<" if j == 0 else ">", ls="none", ms=8, color=color, mfc="none", mew=1.2, zorder=3,
                label=RISING)
        words.append(f"still rising at {rpm[j]:.0f} rpm: extend lobes.speed.{'start' if j == 0 else 'stop'}")
    return words


def _shade(ax, lobes: dict, v: str, floor: float, kappa_max: float) -> None:
    """The stable region below table ``v``'s curve: under its traced spans where it was
    traced, else between its computed, certified grid speeds; never across a span not traced."""
    table = lobes[v]
    untraced = int(table["@attrs"].get("traced_gaps", 0))
    label = (f"stable (shaded): below the {style_of(lobes, v).get('label', v)} curve"
             + (f"; {untraced} spans not traced" if untraced else ""))
    traced = traced_curve(table)
    if traced is None:
        k = grid_curve(table, kappa_max)
        ax.fill_between(table["speed_rpm"], floor, k, where=np.isfinite(k), label=label, **SHADE)
    else:
        r, kk, drawn = traced
        cut = np.flatnonzero(~drawn[:-1]) + 1  # no polygon across a span not traced
        r, kk = np.insert(r, cut, np.nan), np.insert(kk, cut, np.nan)
        ax.fill_between(r, floor, kk, where=np.isfinite(kk), label=label, **SHADE)


def zoom_view(table) -> tuple[float, float, float, float] | None:
    """The view of the zoom panel, (rpm from, rpm to, κ from, κ to): around the traced
    absolute limit, from the second cusp below it to the second above (its lobe and a
    neighbour each side), within the run of traced curve that holds it, so that no span not
    traced is inside; κ over that run's points in view. None for a table not traced."""
    traced = traced_curve(table)
    at = float(table["@attrs"].get("traced_absolute_limit_rpm", np.nan))
    if traced is None or not np.isfinite(at):
        return None
    r, k, drawn = traced
    breaks = np.flatnonzero(~drawn[:-1])  # the span from point j to j + 1 not traced
    cusps = np.sort(np.asarray(table.get("cusps", {}).get("speed_rpm", ()), dtype=float))
    for s, e in zip(np.r_[0, breaks + 1], np.r_[breaks, len(r) - 1]):
        if e > s and r[s] <= at <= r[e]:
            below = cusps[(cusps > r[s]) & (cusps < at)]
            above = cusps[(cusps > at) & (cusps < r[e])]
            lo = float(below[-2]) if len(below) >= 2 else float(r[s])
            hi = float(above[1]) if len(above) >= 2 else float(r[e])
            run = k[s:e + 1][(r[s:e + 1] >= lo) & (r[s:e + 1] <= hi)]
            return lo, hi, float(run.min()), float(run.max())
    return None


def _zoom(zoom, lobes: dict, variants: list, v: str, view: tuple, floor: float, kappa_max: float) -> None:
    """The zoom panel: every variant's curve over the speeds of ``view`` (`zoom_view` of
    table ``v``), with ``v``'s absolute limit; κ over ``v``'s curve there (the others may
    leave the panel)."""
    lo, hi, bottom, top = view
    for u in variants:
        _curve(zoom, _window(lobes[u], lo, hi), floor, kappa_max, marker="o", ms=2.5, **style_of(lobes, u))
    at, kappa = reported_limit(lobes[v])
    style = style_of(lobes, v)
    zoom.axhline(kappa, color=style.get("color", "k"), lw=0.8, ls=(0, (5, 3)))
    pad = 0.08 * (top - bottom)
    zoom.set_xlim(lo, hi)
    zoom.set_ylim(bottom - pad, top + pad)
    zoom.set_title(f"close-up of the lowest lobe of {style['label']}: absolute limit {kappa:.4g} N/m at {at:.1f} rpm "
                   f"(the traced curve, {lo:.5g}-{hi:.5g} rpm)", fontsize=8)
    zoom.set_xlabel("spindle speed (rpm)")
    zoom.set_ylabel("κ (N/m)")
    zoom.grid(True, alpha=0.3)


def plot_tube_lobes(result: dict) -> Figure:
    """Figs 4.1/4.2/5.9: the critical cutting stiffness κ against speed per variant, the cut
    stable below a curve: the region below the first variant's curve shaded, each variant's
    absolute limit (its lowest κ over speed) dashed and its best speeds (highest lobe peaks)
    as ★, b_lim (mm) on a second axis when the case gave a specific cutting force; below, the
    chatter frequency at κ_crit and, on a traced table, a close-up of its lowest lobe (the
    inset of fig 4.1); one legend under the panels."""
    lobes = result["lobes"]
    variants = _tube_variants(lobes)
    first = lobes[variants[0]]
    rpm = first["speed_rpm"]
    span = float(rpm[-1] - rpm[0])
    # a close-up narrower than 1 % of the range would show a line, one wider than half of it
    # what the top panel does
    zoomed = next(((v, w) for v in variants if (w := zoom_view(lobes[v])) and 0.01 <= (w[1] - w[0]) / span <= 0.5),
                  None)
    heights = [3, 1.2] + ([1.8] if zoomed else [])
    fig = Figure(figsize=(11, 8.4 if zoomed else 6.2))
    axes = fig.subplots(len(heights), 1, gridspec_kw={"height_ratios": heights})
    ax, freq = axes[0], axes[1]
    positive = np.concatenate([np.asarray(lobes[v]["kappa_crit"], dtype=float) for v in variants])
    positive = positive[np.isfinite(positive) & (positive > 0)]
    kappa_max = max(float(lobes[v]["@attrs"].get("kappa_max", 1.0)) for v in variants)
    floor = 0.7 * positive.min() if positive.size else 0.1 * kappa_max
    _shade(ax, lobes, variants[0], floor, kappa_max)
    entries, limits = [], []  # one legend entry per curve, with its absolute limit and best speeds
    for v in variants:
        t, style = lobes[v], style_of(lobes, v)
        limits.append(_absolute_limit(ax, t, style))
        folds = len(t.get("folds", {}).get("kappa", ()))
        words = [w for w in (limits[-1], *_best_speeds(ax, t, style)) if w]
        words += [f"{folds} fold{'s' if folds > 1 else ''}"] if folds else []
        entries.append(_curve(ax, t, floor, kappa_max, note=": " + "; ".join(words) if words else "", **style))
        ok = np.isfinite(t["chatter_frequency_hz"])
        twin = dict(marker="o", ms=3, mfc="none", mew=0.6) if v.endswith(REGENERATIVE) else dict(marker=".", ms=3)
        freq.plot(t["speed_rpm"][ok], t["chatter_frequency_hz"][ok], ls="none", color=style.get("color"), **twin)
    if not any(limits):
        ax.text(0.5, 0.5, f"no boundary up to κ_max = {kappa_max:.3g} N/m at any speed:\n"
                "stable in the whole range (raise lobes.kappa.max)", transform=ax.transAxes,
                ha="center", va="center", fontsize=10)
        ax.set_ylim(floor, 2 * kappa_max)
    for v in variants:  # process damping: the speed below which it matters
        if v + REGENERATIVE in lobes:
            below = process_damping_speed(lobes[v], lobes[v + REGENERATIVE])
            if below is not None:
                ax.axvline(below, color=style_of(lobes, v).get("color", "k"), ls=":", lw=0.8,
                           label=f"{style_of(lobes, v)['label']}: > 1 % above the regenerative lobes up to "
                                 f"{below:.0f} rpm")
    if "controlled" in lobes:
        _controlled_markers(ax, lobes["controlled"])
    if "controlled_limit" in lobes:
        _controlled_limit(ax, lobes["controlled_limit"])
    if "robust" in result:
        _robust_markers(ax, result["robust"], floor)
    ax.set_xlabel("spindle speed (rpm)")
    ax.set_ylabel("critical cutting stiffness κ (N/m)")
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(ReadableLogTicks())
    ax.yaxis.set_major_formatter(FuncFormatter(_powers))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="both", alpha=0.3)
    kc = first["@attrs"].get("specific_force")
    if kc:
        b = ax.secondary_yaxis("right", functions=(lambda x: 1e3 * x / kc, lambda y: 1e-3 * y * kc))
        b.set_ylabel(f"width of cut b_lim (mm), K_c {kc / 1e6:.0f} N/mm²")
        b.yaxis.set_major_locator(ReadableLogTicks())
        b.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))  # plain mm, not 2×10⁻²
        b.yaxis.set_minor_formatter(NullFormatter())
    words = "; ".join(sorted({method_words(lobes[v]["@attrs"]) for v in variants}))
    ax.set_title("Stable cutting below each curve: the highest cutting stiffness κ without chatter at each spindle "
                 "speed" + (" (right: as the width of cut b_lim)" if kc else "") + "\n"
                 + textwrap.fill(f"computed {words}", 150), fontsize=8)
    twins = any(v.endswith(REGENERATIVE) for v in variants)
    freq.set_title("the chatter frequency at the stability limit (colours as above"
                   + ("; hollow: regenerative only" if twins else "") + ")", fontsize=8)
    freq.set_ylabel("chatter (Hz)")
    freq.set_xlabel("spindle speed (rpm)")
    freq.grid(True, alpha=0.3)
    freq.set_xlim(ax.get_xlim())
    if zoomed:
        _zoom(axes[2], lobes, variants, *zoomed, floor, kappa_max)
    labelled = {}  # one entry per label, with its first artist
    for handle, label in zip(*ax.get_legend_handles_labels()):
        labelled.setdefault(label, handle)
    key = [lab for lab in labelled if lab not in entries]  # the symbols, the shading, the markers
    legend_below(fig, ([labelled[lab] for lab in entries], entries), ([labelled[lab] for lab in key], key), wrap=(88, 62))
    return fig


def plot_nyquist(result: dict) -> Figure:
    """Fig 5.5: the Nyquist curve of the 1-DOF model at one speed, κ = 1."""
    ny = result["sdof"]["nyquist"]
    k = float(ny["kappa_crit"])
    fig = Figure(figsize=(5.5, 5))
    ax = fig.subplots()
    ax.plot(ny["real"], ny["imag"], lw=1)
    ax.plot([-1 / k], [0], "o", color="C3", label=f"leftmost real crossing: κ_crit = {k:.4g} N/m")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel("Re L(iω)")
    ax.set_ylabel("Im L(iω)")
    ax.set_title(f"Nyquist, {ny['@attrs']['speed_rpm']:g} rpm, κ = 1", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_sdof_exact(result: dict) -> Figure:
    """Fig 5.6: the exact lobes (closed form, Nyquist) and the individual lobes j."""
    lobes, sd = result["lobes"], result["sdof"]
    fig = Figure(figsize=(8, 4.5))
    ax = fig.subplots()
    rpm = lobes["sdof_nyquist"]["speed_rpm"]
    for key in sorted(k for k in sd if k.startswith("lobe_")):
        ax.plot(sd[key]["speed_rpm"], sd[key]["kappa"], color="0.8", lw=0.8)
    if "sdof_exact" in lobes:
        ax.plot(rpm, _certified_kappa(lobes["sdof_exact"]), "k-", label="closed form")
    ax.plot(rpm, _certified_kappa(lobes["sdof_nyquist"]), "C3--", label="Nyquist")
    ax.axhline(sd["@attrs"]["minimum_kappa"], color="C2", lw=0.8, ls=":", label="2kζ(1+ζ)")
    ax.set_xlim(rpm.min(), rpm.max())
    top = np.nanmax(np.where(np.isfinite(lobes["sdof_nyquist"]["kappa_crit"]), lobes["sdof_nyquist"]["kappa_crit"], np.nan))
    ax.set_ylim(0, 1.1 * top)
    ax.set_xlabel("spindle speed (rpm)")
    ax.set_ylabel("critical κ (N/m)")
    ax.legend(fontsize=8)
    ax.set_title("1-DOF exact stability lobes (grey: individual lobes j)", fontsize=9)
    fig.tight_layout()
    return fig


def plot_sdof_convergence(result: dict) -> Figure:
    """Fig 5.8: semi-discretized lobes (ch. 2 and κ-isolated ch. 5) for several k."""
    lobes = result["lobes"]
    ref = lobes.get("sdof_exact", lobes["sdof_nyquist"])
    rpm = ref["speed_rpm"]
    fig = Figure(figsize=(11, 4.5))
    axes = fig.subplots(1, 2, sharey=True)
    for ax, prefix, title in ((axes[0], "sdof_sdm_k", "ch. 2 (κ in the exponent)"),
                              (axes[1], "sdof_isolated_k", "ch. 5 (κ-isolated, fig 5.7)")):
        ax.plot(rpm, _certified_kappa(ref), "k-", lw=2, label="exact")
        keys = sorted((k for k in lobes if k.startswith(prefix)), key=lambda k: int(k[len(prefix):]))
        for j, key in enumerate(keys):
            t = lobes[key]
            ax.plot(t["speed_rpm"], _certified_kappa(t), color=f"C{j}", lw=1, label=f"k = {key[len(prefix):]}")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("spindle speed (rpm)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("critical κ (N/m)")
    top = np.nanmax(np.where(np.isfinite(ref["kappa_crit"]), ref["kappa_crit"], np.nan))
    axes[0].set_ylim(0, 1.3 * top)
    fig.tight_layout()
    return fig


def plot_pbh(result: dict) -> Figure:
    """Ch. 4.1: where the lifted passive-arm model is stable, stabilisable through the
    actuator, or not, over speed × κ (a colour key below the map); the PBH measure of the
    least reachable unstable eigenspace as coloured contours with their colour bar."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    t = result["pbh"]["passive_arm"]
    rpm, kappa, st = t["speed_rpm"], t["kappa"], np.asarray(t["status"], dtype=float)
    fig = Figure(figsize=(7.5, 5.2))
    ax = fig.subplots()
    colours = ["#d9f0d3", "#fee08b", "#d73027"]
    ax.pcolormesh(rpm, kappa, st.T, cmap=ListedColormap(colours), vmin=-0.5, vmax=2.5, shading="nearest")
    margin = np.where(np.isfinite(t["margin"]), t["margin"], np.nan)
    if np.isfinite(margin).sum() > 3 and len(rpm) > 1 and len(kappa) > 1:
        cs = ax.contour(rpm, kappa, np.log10(margin).T, cmap="viridis", linewidths=0.9)
        fig.colorbar(cs, ax=ax, pad=0.02, label="log10 PBH measure σ_min(WᴴB)/‖B‖")
    ax.set_yscale("log")
    ax.set_xlabel("spindle speed (rpm)")
    ax.set_ylabel("cutting stiffness κ (N/m)")
    a = t["@attrs"]
    counts = [int(np.sum(st == s)) for s in (0, 1, 2)]
    names = ("stable without control", "unstable, stabilisable through the actuator", "unstable, not stabilisable")
    handles = [Patch(facecolor=c, edgecolor="0.5", label=f"{n} ({k} points)") for c, n, k in zip(colours, names, counts)]
    fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=7, frameon=False)
    ax.set_title(f"Stabilisability of the lifted passive-arm model (k = {a['k']} samples per revolution, "
                 f"PBH tolerance {a['tolerance']:g})", fontsize=8)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig


def fixed_designs(result: dict) -> dict:
    """The /design/<rpm> groups of a fixed target (not the controlled limit's /design/limit)."""
    return {k: v for k, v in result.get("design", {}).items() if k != "limit"}


def plot_cut_surface(result: dict) -> Figure:
    """Fig 4.4: the steady offset of the cut surface at the element positions around the
    tube, per design speed, without (○, solid) and with integral action (★, dashed): on the
    design model (left) and on the converged plant (right), where a speed whose closed loop
    is unstable has no steady cut and is named instead of drawn."""
    from matplotlib.lines import Line2D

    design = fixed_designs(result)
    a = next(iter(design.values()))["@attrs"]
    fig = Figure(figsize=(11, 4.5))
    axes = fig.subplots(1, 2, sharey=True)
    panels = (("", "design model (as designed)"), ("_converged", f"converged plant (m = {a['check_substeps']})"))
    handles = []
    for ax, (suffix, title) in zip(axes, panels):
        unsteady = {"LQG": [], "with integral action": []}
        for j, (rpm, g) in enumerate(sorted(design.items(), key=lambda kv: float(kv[0]))):
            for name, key, style, ms in (("LQG", f"surface_offset{suffix}_m", "o-", 4),
                                         ("with integral action", f"surface_offset_integral{suffix}_m", "*--", 6)):
                y = 1e3 * np.asarray(g[key])
                if np.isnan(y).any():  # unstable there: nothing to draw
                    unsteady[name].append(f"{float(rpm):g}")
                else:
                    ax.plot(np.arange(1, len(y) + 1), y, style, color=f"C{j % 10}", ms=ms, lw=0.8)
            if suffix == "":
                handles.append(Line2D([], [], color=f"C{j % 10}", lw=2, label=f"{float(rpm):g} rpm"))
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("element position around the tube")
        ax.set_title(title, fontsize=9)
        missing = [f"{name} at {', '.join(v)} rpm" for name, v in unsteady.items() if v]
        if missing:
            ax.text(0.02, 0.98, "no steady cut (closed loop unstable):\n" + "\n".join(missing),
                    transform=ax.transAxes, va="top", fontsize=7)
    axes[0].set_ylabel("steady cut-surface offset (mm)")
    handles += [Line2D([], [], color="k", marker="o", ls="-", lw=0.8, label="LQG"),
                Line2D([], [], color="k", marker="*", ls="--", lw=0.8, label="LQG with integral action")]
    fig.suptitle(f"cut surface at κ = {a['target_kappa']:.3g} N/m under F_c0 = {a['static_force_N']:g} N", fontsize=9)
    legends_right(fig, [(axes[1], dict(fontsize=7, handles=handles))], right=0.8)
    return fig


def plot_settling(result: dict, key: str) -> Figure:
    """Fig 4.5: the closed loop of the output-derivative-tuned controller from rest to F_c0.
    Top: each element's reading on the design model (one colour per element, once per
    revolution); middle: the tool sensor as it passes the elements, 18 readings per
    revolution, on the design model, beside the integral-action LQG (grey); bottom: the
    same sensor on the plant (resolved until the response changes < 1 %) for the design as
    published (k = 18 design model) and, side by side, the resolved design and the one
    tuned to ``settling.target_s``, where computed."""
    g = result["settling"][key]
    a = g["@attrs"]
    t = np.asarray(g["time_s"])
    y = 1e3 * np.asarray(g["sensor_m"])
    k = y.shape[1]
    on_plant = "sensor_plant_m" in g
    fig = Figure(figsize=(7.5, 8.0 if on_plant else 6.0))
    axes = fig.subplots(3 if on_plant else 2, 1, sharex=True)
    top, middle = axes[0], axes[1]
    hsv = colormaps["hsv"]
    for j in range(k):
        top.plot(t, y[:, j], lw=0.8, color=hsv(j / k))
    top.set_ylabel("element reading (mm)")

    def trace(rows):  # row i holds the readings of revolution i − 1
        tt = (t[1:, None] - t[1] + (t[1] - t[0]) * np.arange(k)[None, :] / k).ravel()
        return tt, 1e3 * np.asarray(rows)[1:].ravel()

    peak = 1e3 * max(np.abs(np.asarray(g["sensor_m"])).max(), np.abs(np.asarray(g["sensor_lqg_integral_m"])).max())

    def settles(v, rows):
        top = 1e3 * np.abs(np.asarray(rows)).max()
        return (f"settles in {v:.3g} s" if np.isfinite(v) else "does not settle") + \
            (f" (grows to {top:.2g} mm: unstable there)" if top > 3 * peak else "")

    middle.plot(*trace(g["sensor_lqg_integral_m"]), color="0.6", lw=0.7, label="LQG with integral action")
    middle.plot(*trace(g["sensor_m"]), color="C0", lw=0.7, label="output-derivative tuning (4.6)")
    middle.set_ylabel("tool sensor (mm),\ndesign model")
    middle.legend(fontsize=7)
    bottom = axes[-1]
    if on_plant:
        bottom.plot(*trace(g["sensor_plant_m"]), color="C0", lw=0.7,
                    label=f"as published (k = 18 design model): {settles(a['settling_time_plant_s'], g['sensor_plant_m'])}")
        r = g.get("resolved")
        if r is not None and "sensor_plant_m" in r and np.isfinite(r["sensor_plant_m"]).all():
            ra = r["@attrs"]
            bottom.plot(*trace(r["sensor_plant_m"]), color="C1", lw=0.7,
                        label=f"resolved design (design model {ra['design_substeps']} steps per pass): "
                              f"{settles(ra['settling_time_plant_s'], r['sensor_plant_m'])}")
        bottom.set_ylabel("tool sensor (mm),\nplant")
        bottom.set_ylim(-1.5 * peak, 1.5 * peak)  # (a response that grows is clipped, and its label says so)
    if "tuned" in g and np.isfinite(g["tuned"]["sensor_plant_m"]).all():
        ta = g["tuned"]["@attrs"]
        bottom.plot(*trace(g["tuned"]["sensor_plant_m"]), color="C2", lw=0.7,
                    label=f"tuned to {ta['target_s']:g} s (R {ta['weight_R']:.2g}, R_d {ta['weight_R_d']:.2g}; "
                          f"design model {ta['design_substeps']} steps per pass), on the plant: "
                          + settles(ta['settling_time_plant_s'], g["tuned"]["sensor_plant_m"]))
    bottom.set_xlabel("time after F_c0 is applied (s)")
    if not on_plant:
        bottom.set_ylabel("tool sensor (mm)")
    bottom.legend(fontsize=7)
    for ax in axes:
        ax.axhline(0, color="k", lw=0.5)

    def settle(name):
        v = a[f"settling_time{name}_s"]
        return f"{v:.3g} s" if np.isfinite(v) else f"> {t[-1]:.3g} s"
    top.set_title(f"{a['speed_rpm']:g} rpm, κ = {a['kappa']:.3g} N/m, F_c0 = {a['static_force_N']:g} N (design model): "
                  f"settles in {settle('')} (LQG with integral action {settle('_lqg_integral')});\n"
                  f"W1 {a['weight_W1']:g}, W2 {a['weight_W2']:g}, W3 {a['weight_W3']:g}, R {a['weight_R']:g}, "
                  f"R_d {a['weight_R_d']:g}, q_i {a['weight_q_i']:g};\nslowest time constant "
                  f"{a['slowest_time_constant_s']:.3g} s; converged plant: {settle('_converged')}"
                  + (f"; plant (resolved, m = {a['plant_substeps']}): {settle('_plant')}" if "plant_substeps" in a else ""),
                  fontsize=8)
    fig.tight_layout()
    return fig
