"""Figures: pure functions ``plot_xxx(result) -> Figure`` over a result tree (never recompute)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from .lobes import plot_nyquist, plot_sdof_convergence, plot_sdof_exact, plot_tube_lobes  # noqa: E402
from .tuning import tuning_figures  # noqa: E402
from .modes import plot_calibration, plot_eigenvalues, plot_mode_shapes, plot_static_check  # noqa: E402


def figures_for(result: dict) -> dict:
    """Every figure the result file has data for, keyed by file-name stem."""
    figs = {}
    if "modes" in result and "mesh" in result:
        figs["fig_3_3_modes"] = plot_mode_shapes(result)
    checks = result.get("checks", {})
    if "eigenvalues" in checks:
        figs["table_3_2_eigenvalues"] = plot_eigenvalues(result)
    if "static" in checks:
        figs["table_3_3_static"] = plot_static_check(result)
    if "calibration" in result:
        figs["calibration"] = plot_calibration(result)
    lobes = result.get("lobes", {})
    if any(not v.startswith("sdof") for v in lobes):
        figs["lobes"] = plot_tube_lobes(result)
    if "sdof" in result:
        figs["fig_5_5_nyquist"] = plot_nyquist(result)
        if "sdof_nyquist" in lobes:
            figs["fig_5_6_exact_lobes"] = plot_sdof_exact(result)
        if any(v.startswith(("sdof_sdm", "sdof_isolated")) for v in lobes):
            figs["fig_5_8_convergence"] = plot_sdof_convergence(result)
    if "tune" in result:
        figs.update(tuning_figures(result))
    return figs
