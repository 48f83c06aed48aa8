"""Figures: pure functions ``plot_xxx(result) -> Figure`` over a result tree (never recompute)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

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
    return figs
