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
from .machining import discretization_warnings, kappa_scan, lobe_models, sdof_reference_tree, speeds
from .stability.lobes import STATUS_TEXT, Converged, Fixed
from .stability.sweep import sweep
from .store import ATTRS, read_result, write_result

PENDING = -1

# per-speed columns of a lobe table: (column, `Boundary` attribute, fill before computed)
COLUMNS = (("kappa_crit", "kappa_crit", np.nan), ("rho_at_zero", "rho_at_zero", np.nan),
           ("status", "status", np.int8(PENDING)), ("substeps", "substeps", np.int32(0)),
           ("chatter_frequency_hz", "chatter_hz", np.nan), ("certified", "certified", False),
           ("error_estimate", "error_estimate", np.nan), ("crossings_checked_to", "checked_to", np.nan))


def _padded(rows, width, fill, dtype):
    out = np.full((len(rows), width), fill, dtype=dtype)
    for i, c in enumerate(rows):
        if c is not None:
            out[i, :len(c)] = c
    return out


def _table(variant, model, cols, scan, complete):
    width = max([len(c) for c in cols["crossings"] if c is not None] + [1])
    method = model.method
    attrs = {"variant": variant, "method": method, "complete": bool(complete),
             "kappa_min": scan.kappa_min, "kappa_max": scan.kappa_max,
             "scan_points": scan.points, "rtol": scan.rtol,
             "status_legend": "; ".join(f"{k}: {v}" for k, v in STATUS_TEXT.items()) + "; -1: not computed",
             "overlap": getattr(model, "overlap", 1.0)}
    sub = getattr(model, "substeps", None)
    if isinstance(sub, Fixed):
        attrs["substeps_rule"] = f"fixed: {sub.m} per element pass"
    elif isinstance(sub, Converged):
        attrs["substeps_rule"] = f"converged: Richardson on m, 2m to relative error {sub.tol:g}"
    elif method == "exact":
        attrs["substeps_rule"] = "exact Floquet (substeps: the search predictor's)"
    return {"speed_rpm": cols["speed_rpm"], **{name: cols[name] for name, _, _ in COLUMNS},
            "crossings": _padded(cols["crossings"], width, np.nan, float),
            "crossing_direction": _padded(cols["directions"], width, 0, np.int8), ATTRS: attrs}


def run_lobes(loaded: LoadedCase, path: Path, jobs: int = 1, backend: str = "loky",
              scheduler: str | None = None, resume: bool = True, progress=None,
              flush_seconds: float = 2.0, warn=None) -> dict[str, dict]:
    """Compute every lobe table the case asks for; returns {variant: table}."""
    case = loaded.case
    digest = hashlib.sha256(loaded.text.encode()).hexdigest()
    rpm = speeds(case)
    scan = kappa_scan(case)
    models = lobe_models(case)
    if warn:
        for w in discretization_warnings(case, models):
            warn(w)
    if case.sdof is not None:
        write_result(path, {"sdof": sdof_reference_tree(case)}, loaded.text, str(loaded.path))
    out = {}
    for variant, model in models.items():
        n = len(rpm)
        cols = {"speed_rpm": rpm, "crossings": [None] * n, "directions": [None] * n,
                **{name: np.full(n, fill) for name, _, fill in COLUMNS}}
        old = read_result(path, f"lobes/{variant}") if (resume and path.exists()) else None
        if (old is not None and old.get(ATTRS, {}).get("case_sha256") == digest
                and np.array_equal(old["speed_rpm"], rpm) and all(name in old for name, _, _ in COLUMNS)):
            keep = old["status"] >= 0
            for name, _, _ in COLUMNS:
                cols[name][keep] = old[name][keep]
            for i in np.flatnonzero(keep):
                c = old["crossings"][i]
                cols["crossings"][i] = c[~np.isnan(c)]
                cols["directions"][i] = old["crossing_direction"][i][:len(cols["crossings"][i])]
        todo = np.flatnonzero(cols["status"] == PENDING)

        def flush(complete):
            table = _table(variant, model, cols, scan, complete)
            write_result(path, {f"lobes/{variant}": table}, loaded.text, str(loaded.path))
            return table

        if progress:
            progress(variant, n - len(todo), n)
        last = time.monotonic()
        for i, b in sweep(model, rpm, todo, scan, jobs, backend, scheduler):
            for name, attr, _ in COLUMNS:
                cols[name][i] = getattr(b, attr)
            cols["crossings"][i], cols["directions"][i] = b.crossings, b.directions
            if progress:
                progress(variant, int(np.sum(cols["status"] >= 0)), n)
            if time.monotonic() - last > flush_seconds:
                flush(False)
                last = time.monotonic()
        out[variant] = flush(True)
    return out
