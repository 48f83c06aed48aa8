"""Workpiece figures: mode shapes (fig 3.3), eigenvalues (table 3.2), static check (table 3.3),
the modal model's receptance at the tool (every workpiece source)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from thinwall_cli.plots.layout import legend_below


def _outer_lines(points, outer_radius, decimals=9):
    """Polylines along the outer surface: closed rings (fixed z) and axial lines (fixed θ)."""
    r = np.hypot(points[:, 0], points[:, 1])
    outer = np.flatnonzero(np.abs(r - outer_radius) < 1e-6 * outer_radius)
    theta = np.round(np.arctan2(points[outer, 1], points[outer, 0]), decimals)
    z = np.round(points[outer, 2], decimals)
    lines = []
    for zv in np.unique(z):
        sel = outer[z == zv]
        order = np.argsort(np.arctan2(points[sel, 1], points[sel, 0]))
        lines.append(np.append(sel[order], sel[order][0]))
    for tv in np.unique(theta):
        sel = outer[theta == tv]
        lines.append(sel[np.argsort(points[sel, 2])])
    return lines


def _nodal(phi_column, dof_node, dof_component, n_nodes):
    u = np.zeros((n_nodes, 3))
    u[dof_node, dof_component] = phi_column
    return u


def plot_mode_shapes(result: dict, count: int | None = None) -> Figure:
    """Fig 3.3: the first ``count`` (default: kept) mode shapes.

    Top row: the outer surface in 3-D (grey: undeformed; black dots: clamped nodes; a note
    at the bottom says how the shapes are scaled).
    Bottom row: the free-end outer ring seen along the axis, where the circumferential wave
    number is easiest to read.
    """
    mesh, modes = result["mesh"], result["modes"]
    attrs = mesh["@attrs"]
    pts = mesh["points"]
    ro = attrs["inner_radius"] + attrs["thickness"]
    count = count or int(modes["@attrs"]["keep"])
    lines = _outer_lines(pts, ro)
    ring = max((ln for ln in lines if ln[0] == ln[-1]), key=lambda ln: pts[ln[0], 2])
    fig = Figure(figsize=(2.3 * count, 5.2))
    fixed = mesh["fixed_nodes"]
    for i in range(count):
        u = _nodal(modes["phi"][:, i], modes["dof_node"], modes["dof_component"], len(pts))
        scale = 0.25 * ro / max(np.abs(u).max(), 1e-300)
        xd = pts + scale * u
        ax = fig.add_subplot(2, count, i + 1, projection="3d")
        for ln in lines:
            ax.plot(*pts[ln].T, color="0.85", lw=0.5)
            ax.plot(*xd[ln].T, color="C0", lw=0.8)
        ax.scatter(*pts[fixed].T, color="k", s=3)
        ax.view_init(elev=25, azim=-60)
        ax.set_box_aspect((1, 1, attrs["length"] / (2 * ro)), zoom=1.4)
        ax.set_axis_off()
        ax.set_title(f"mode {i + 1}\n{modes['frequency_hz'][i]:.1f} Hz, "
                     f"ω² = {modes['omega2'][i]:.4g}", fontsize=8)
        ax2 = fig.add_subplot(2, count, count + i + 1)
        ax2.plot(*pts[ring, :2].T, color="0.8", lw=1)
        ax2.plot(*xd[ring, :2].T, color="C0", lw=1.2)
        ax2.set_aspect("equal")
        ax2.set_axis_off()
        if i == 0:
            ax2.set_title("free end, top view", fontsize=7)
    fig.suptitle(f"First {count} modes ({attrs['element']}, {attrs['axial']}×"
                 f"{attrs['circumferential']}×{attrs['radial']} mesh, L = {attrs['length']:.4g} m)",
                 fontsize=9)
    fig.text(0.01, 0.01, f"grey: undeformed outer surface; blue: the mode shape, scaled so that its largest "
             f"displacement is 25 % of the outer radius ({1e3 * ro:.4g} mm; shapes are mass-normalised, the "
             f"amplitude has no physical size); black dots: clamped nodes (the jaws)", fontsize=7, va="bottom")
    fig.subplots_adjust(left=0.01, right=0.99, top=0.86, bottom=0.07, wspace=0.05, hspace=0.05)
    return fig


def plot_eigenvalues(result: dict) -> Figure:
    """Table 3.2: target ω² against the model's, with relative errors."""
    ev = result["checks"]["eigenvalues"]
    n = len(ev["target_omega2"])
    idx = np.arange(1, n + 1)
    fig = Figure(figsize=(7, 4))
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    ax.bar(idx - 0.2, ev["target_omega2"], 0.4, label="dissertation (table 3.2)")
    ax.bar(idx + 0.2, ev["omega2"], 0.4, label="thinwall")
    ax.set_ylabel("ω² (rad²/s²)")
    ax.legend(fontsize=8)
    ax2.bar(idx, 100 * ev["relative_error"], color="C3")
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_ylabel("error (%)")
    ax2.set_xlabel("mode")
    ax2.set_xticks(idx)
    fig.tight_layout()
    return fig


def plot_static_check(result: dict) -> Figure:
    """Table 3.3: y displacement of the outer first-row nodes, FEM against modal sum."""
    st = result["checks"]["static"]
    n = len(st["fem_y"])
    idx = np.arange(1, n + 1)
    fig = Figure(figsize=(7, 5))
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    m = st["@attrs"]["modes_in_sum"]
    ax.plot(idx, 1e3 * st["fem_y"], "o-", label="thinwall full FEM")
    ax.plot(idx, 1e3 * st["modal_y"], "s--", label=f"thinwall {m}-mode sum")
    if "fem_y_reference" in st:
        ax.plot(idx, 1e3 * st["fem_y_reference"], "k^-", label="dissertation Abaqus")
    if "modal_y_reference" in st:
        ax.plot(idx, 1e3 * st["modal_y_reference"], "kv--", label="dissertation modal")
    ax.set_ylabel("y displacement (mm)")
    ax.legend(fontsize=8)
    ax2.plot(idx, st["relative_error"], "o-", label="thinwall (modal − FEM)/FEM")
    if "fem_y_reference" in st and "modal_y_reference" in st:
        ref = (st["modal_y_reference"] - st["fem_y_reference"]) / st["fem_y_reference"]
        ax2.plot(idx, ref, "k^--", label="dissertation")
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_ylabel("relative error")
    ax2.set_xlabel("element no.")
    ax2.set_xticks(idx)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_calibration(result: dict) -> Figure:
    """Calibration: the length scan's cost and the per-mode residuals at the fit."""
    cal = result["calibration"]
    fig = Figure(figsize=(8, 3.5))
    ax, ax2 = fig.subplots(1, 2)
    ax.semilogy(cal["scan_length"], cal["scan_cost"], "o-")
    ax.axvline(float(cal["length"]), color="C3", label=f"fit L = {float(cal['length']):.4g} m")
    ax.set_xlabel("tube length (m)")
    ax.set_ylabel("Σ log² (ω²/target)")
    ax.legend(fontsize=8)
    idx = np.arange(1, len(cal["omega2"]) + 1)
    ax2.bar(idx, 100 * cal["relative_error"])
    ax2.set_xlabel("mode")
    ax2.set_ylabel("error (%)")
    ax2.set_xticks(idx)
    fig.tight_layout()
    return fig


def plot_tool_frf(result: dict) -> Figure:
    """The kept modes' radial driving-point receptance at the tool (position 1): magnitude
    and phase over the band of /checks/frf, the natural frequencies as grey lines; one
    legend under the panels."""
    g = result["checks"]["frf"]
    a = g["@attrs"]
    G = g["receptance_real"] + 1j * g["receptance_imag"]
    f = g["frequency_hz"]
    fig = Figure(figsize=(7, 4.6))
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    ax.semilogy(f, np.abs(G), color="C0", label="wall")
    curves = [(G, "C0")]
    if "tool_receptance_real" in g:  # a flexible tool: its own and the relative receptance the chip sees
        Gt = g["tool_receptance_real"] + 1j * g["tool_receptance_imag"]
        ax.semilogy(f, np.abs(Gt), color="C1", lw=0.9, label="tool")
        ax.semilogy(f, np.abs(G + Gt), color="k", lw=1.2, label="relative (wall + tool)")
        curves += [(Gt, "C1"), (G + Gt, "k")]
    for j, fn in enumerate(result["modes"]["frequency_hz"][: int(a["modes"])]):
        ax.axvline(fn, color="0.7", lw=0.6, zorder=0, label=f"natural frequencies of the part's {a['modes']} kept modes"
                   if j == 0 else None)
    ax.set_ylabel("|G| (m/N)")
    ax.set_title(f"How far the part gives at the tool per newton of cutting force: the radial receptance at "
                 f"position {a['position']},\n{a['modes']} kept modes ({a['source']})", fontsize=9)
    for H, color in curves:
        ax2.plot(f, np.rad2deg(np.angle(H)), color=color, lw=0.9)
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (Hz)")
    ax2.set_yticks([-180, -90, 0])
    legend_below(fig, ax.get_legend_handles_labels(), fontsize=8)
    return fig


def plot_stabilisation(result: dict) -> Figure:
    """The LSCF stabilisation chart of the frf source: every pole in the band by order
    (stable in frequency and damping: filled), the identified frequencies (lines) and the
    mean |H| of the measured FRFs (right axis)."""
    g = result["identification"]
    fig = Figure(figsize=(8, 4.5))
    ax = fig.subplots()
    stable = g["chart_stable"].astype(bool)
    ax.plot(g["chart_frequency_hz"][~stable], g["chart_order"][~stable], "x", color="0.6", ms=3, label="pole")
    ax.plot(g["chart_frequency_hz"][stable], g["chart_order"][stable], "o", color="C0", ms=3,
            label="stable pole (frequency 1 %, damping 5 %)")
    for k, fn in enumerate(g["frequency_hz"]):
        ax.axvline(fn, color="C3", lw=0.8, label="identified" if k == 0 else None)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("LSCF order")
    f = g["band_frequency_hz"]
    mag = np.mean(np.hypot(g["measured_real"], g["measured_imag"]), axis=0)
    ax2 = ax.twinx()
    ax2.semilogy(f, mag, color="k", lw=0.8)
    ax2.set_ylabel("mean |H| (m/N)")
    ax.set_xlim(f[0], f[-1])
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.12, 1.0))
    ax.set_title(f"stabilisation chart: {g['@attrs']['source']}", fontsize=9)
    fig.tight_layout()
    return fig


def plot_frf_fit(result: dict, count: int = 4) -> Figure:
    """Measured against fitted FRFs: each reference's driving point and the worst-fitting FRF,
    magnitude and phase, with the relative rms misfit in each title."""
    g = result["identification"]
    err = g["fit_error"]
    refs = sorted(set(int(r) for r in g["frf_reference"]))
    rows = [int(np.flatnonzero((g["frf_face"] == 0) & (g["frf_position"] == r) & (g["frf_reference"] == r))[0])
            for r in refs]
    rows = (rows + [int(np.argmax(err))])[:count]
    f = g["band_frequency_hz"]
    fig = Figure(figsize=(3.2 * len(rows), 5))
    axes = fig.subplots(2, len(rows), sharex=True, squeeze=False)
    for c, k in enumerate(rows):
        H = g["measured_real"][k] + 1j * g["measured_imag"][k]
        F = g["fitted_real"][k] + 1j * g["fitted_imag"][k]
        face = "arm" if g["frf_face"][k] else "tool"
        axes[0, c].semilogy(f, np.abs(H), color="0.5", lw=0.8, label="measured")
        axes[0, c].semilogy(f, np.abs(F), color="C3", lw=1.0, label="fitted")
        axes[0, c].set_title(f"{face} {g['frf_position'][k]} / tool {g['frf_reference'][k]}: misfit {100 * err[k]:.1f} %",
                             fontsize=8)
        axes[1, c].plot(f, np.rad2deg(np.angle(H)), color="0.5", lw=0.8)
        axes[1, c].plot(f, np.rad2deg(np.angle(F)), color="C3", lw=1.0)
        axes[1, c].set_xlabel("frequency (Hz)")
    axes[0, 0].set_ylabel("|H| (m/N)")
    axes[1, 0].set_ylabel("phase (deg)")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return fig
