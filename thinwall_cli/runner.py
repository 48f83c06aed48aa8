"""Resumable lobe sweeps: compute the missing speeds, flush finished ones to the result file.

The table of a variant is rewritten (atomically) at most every ``flush_seconds`` and at the
end, so a stopped run loses at most that much work. On a rerun, a stored table computed from
the same case text (same SHA-256) and the same speed grid is reused: only speeds whose
``status`` is still −1 are computed.
"""
from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np

from .case import LoadedCase
from .machining import kappa_scan, lobe_models, sdof_reference_tree, speeds
from .stability.lobes import STATUS_TEXT, Isolated, SemiDiscretized
from .stability.sweep import sweep
from .store import ATTRS, read_result, write_result

PENDING = -1


def _table(variant, model, rpm, kappa, crossings, rho0, status, substeps, scan, complete):
    width = max([len(c) for c in crossings if c is not None] + [1])
    cross = np.full((len(rpm), width), np.nan)
    for i, c in enumerate(crossings):
        if c is not None:
            cross[i, :len(c)] = c
    method = ("isolated" if isinstance(model, Isolated) else
              "sdm" if isinstance(model, SemiDiscretized) else model.method)
    attrs = {"variant": variant, "method": method, "complete": bool(complete),
             "kappa_min": scan.kappa_min, "kappa_max": scan.kappa_max,
             "scan_points": scan.points, "rtol": scan.rtol,
             "status_legend": "; ".join(f"{k}: {v}" for k, v in STATUS_TEXT.items()) + "; -1: not computed",
             "overlap": getattr(model, "overlap", 1.0)}
    if isinstance(model, (SemiDiscretized, Isolated)):
        attrs["substeps_rule"] = ("fixed" if model.substeps else
                                  f"auto: {model.steps_per_mode_period:g} steps per shortest kept modal period")
    return {"speed_rpm": rpm, "kappa_crit": kappa, "crossings": cross, "rho_at_zero": rho0,
            "status": status, "substeps": substeps, ATTRS: attrs}


def run_lobes(loaded: LoadedCase, path: Path, jobs: int = 1, backend: str = "loky",
              scheduler: str | None = None, resume: bool = True, progress=None,
              flush_seconds: float = 2.0) -> dict[str, dict]:
    """Compute every lobe table the case asks for; returns {variant: table}."""
    case = loaded.case
    digest = hashlib.sha256(loaded.text.encode()).hexdigest()
    rpm = speeds(case)
    scan = kappa_scan(case)
    models = lobe_models(case)
    if case.sdof is not None:
        write_result(path, {"sdof": sdof_reference_tree(case)}, loaded.text, str(loaded.path))
    out = {}
    for variant, model in models.items():
        n = len(rpm)
        kappa = np.full(n, np.nan)
        rho0 = np.full(n, np.nan)
        status = np.full(n, PENDING, dtype=np.int8)
        substeps = np.zeros(n, dtype=np.int32)
        crossings = [None] * n
        old = read_result(path, f"lobes/{variant}") if (resume and path.exists()) else None
        if (old is not None and old.get(ATTRS, {}).get("case_sha256") == digest
                and np.array_equal(old["speed_rpm"], rpm)):
            keep = old["status"] >= 0
            kappa[keep], rho0[keep], status[keep] = old["kappa_crit"][keep], old["rho_at_zero"][keep], old["status"][keep]
            substeps[keep] = old["substeps"][keep]
            for i in np.flatnonzero(keep):
                c = old["crossings"][i]
                crossings[i] = c[~np.isnan(c)]
        todo = np.flatnonzero(status == PENDING)

        def flush(complete):
            table = _table(variant, model, rpm, kappa, crossings, rho0, status, substeps, scan, complete)
            write_result(path, {f"lobes/{variant}": table}, loaded.text, str(loaded.path))
            return table

        if progress:
            progress(variant, n - len(todo), n)
        last = time.monotonic()
        for i, b in sweep(model, rpm, todo, scan, jobs, backend, scheduler):
            kappa[i], rho0[i], status[i], substeps[i] = b.kappa_crit, b.rho_at_zero, b.status, b.substeps
            crossings[i] = b.crossings
            if progress:
                progress(variant, int(np.sum(status >= 0)), n)
            if time.monotonic() - last > flush_seconds:
                flush(False)
                last = time.monotonic()
        out[variant] = flush(True)
    return out
