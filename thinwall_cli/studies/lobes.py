"""Resumable lobe sweeps: compute the missing speeds, flush finished ones to the result file.

The table of a variant is rewritten (atomically) at most every ``flush_seconds`` and at the
end, so a stopped run loses at most that much work. On a rerun, a stored table is reused
when it was computed from the same *inputs* — the canonical parsed content of every section
the lobes depend on (`lobe_inputs`: tube, material, mesh, clamp, contact, modes, damping,
arm, the cutting overlap, sdm, the κ grid, sdof, and the search's version), not the case
text, so comments, the
description or a tuning section do not void it — and the same speed grid: only speeds whose
``status`` is still −1 are computed. b_lim is derived when the table is written, so a new
``specific_force`` reuses everything. An exact table is then traced between its speeds
(stability/trace.py, ``lobes.trace``); the table is ``complete`` once traced, and a rerun
that reuses every speed reuses the trace too (a stop during the trace retraces).
"""
from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np

from thinwall_cli.case import LoadedCase
from thinwall_cli.studies.machining import discretization_warnings, kappa_scan, lobe_models, sdof_reference_tree, specific_force_of, speeds
from thinwall_cli.methods.boundary import STATUS_TEXT, Converged, Fixed
from thinwall_cli.parallel.sweep import sweep
from thinwall_cli.methods.trace import trace_table
from thinwall_cli.results.store import ATTRS, read_result, write_result

PENDING = -1

# per-speed columns of a lobe table: (column, `Boundary` attribute, fill before computed)
COLUMNS = (("kappa_crit", "kappa_crit", np.nan), ("rho_at_zero", "rho_at_zero", np.nan),
           ("status", "status", np.int8(PENDING)), ("substeps", "substeps", np.int32(0)),
           ("chatter_frequency_hz", "chatter_hz", np.nan), ("certified", "certified", False),
           ("error_estimate", "error_estimate", np.nan), ("crossings_checked_to", "checked_to", np.nan),
           ("theta_crit", "theta_crit", np.nan))


def _padded(rows, width, fill, dtype):
    out = np.full((len(rows), width), fill, dtype=dtype)
    for i, c in enumerate(rows):
        if c is not None:
            out[i, :len(c)] = c
    return out


def lobe_highlights(kappa_crit, best: int = 5) -> tuple[int, list[int]]:
    """Index of the absolute limit (the lowest finite κ_crit) and of the ``best`` highest
    lobe peaks (local maxima of the finite κ_crit over the speed grid), highest first."""
    k = np.asarray(kappa_crit, dtype=float)
    finite = np.isfinite(k)
    kk = np.where(finite, k, np.inf)
    last = len(k) - 1
    peaks = [j for j in range(len(k)) if finite[j] and kk[j] >= kk[max(j - 1, 0)] and kk[j] >= kk[min(j + 1, last)]]
    return int(np.argmin(np.where(finite, k, np.inf))), sorted(peaks, key=lambda j: -k[j])[:best]


# Raised whenever the search can report other crossings for the same inputs, so that a table
# stored by an earlier version is recomputed, not resumed. 2: gaps between crossings checked
# by counts (an earlier exact search could miss a loss and a gain of stability that cancel).
# 3: the exact method monitored by exact counts (no SDM predictor); the stable set (edges) by default.
# 4: a lone crossing classified by counts at c(1 ± rtol), not ± 10 rtol (two crossings 0.6 % apart
# were merged and the first loss of stability reported at the second).
# 5: the discretized tables of a time-invariant plant (1-DOF) counted on their step
# characteristic (the dense κ-isolated monodromy miscounted at high κ, docs/methods.md).
# 6: the initial walk strides over grid points the rates certify, splits toward the faster end,
# and unstable intervals may be certified by Newton continuation (other evaluations, so other
# intervals the certificate covers).
# 7: (edges) climbs from the walk's unstable counts toward kappa_max; counts whose h is rounding
# noise fail early (the stable set may be certified higher up).
# 8: a stalled multiplier secant is no multiplier (version 7 held counts with its last iterate);
# Newton on h, the count's multiplier estimates and spread starts find real ones.
# 9: the steady test holds a multiplier skimming the circle by its radial motion (`lobes._rate_of`):
# other evaluations, the same crossings where compared.
# 10: a Taylor series stops at its values' rounding noise (`floquet.exact.taylor`): where every
# count failed (the aluminium tube with the arm at 1052-1055 rpm), the speed is now certified;
# a bracket with a count that fails ends what is reported (it raised out of the speed); a
# crossing whose multiplier Newton loses is classified by counts (it was taken as -1); a count
# is taken for rounding noise only where the mismatch survives a halving.
SEARCH_VERSION = 10


def lobe_inputs(case) -> dict:
    """The parsed case content the lobe tables depend on, section by section (JSON-able)."""
    sections = ("tube", "material", "mesh", "clamp", "contact", "modes", "damping", "arm", "sdm", "sdof")
    out = case.model_dump(mode="json", include=set(sections))
    out["cutting"] = {"overlap": case.cutting.overlap}
    out["kappa"] = case.lobes.kappa.model_dump(mode="json")
    out["crossings"] = case.lobes.crossings
    out["trace"] = case.lobes.trace
    out["search"] = SEARCH_VERSION
    from thinwall_cli.part.build import tool_inputs, workpiece_inputs

    if case.tool is not None:
        out["tool"] = tool_inputs(case)
    if not case.generated:  # a part file's content, not its path
        out["workpiece"] = workpiece_inputs(case)
    return out


def _digest(inputs: dict) -> str:
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()


def _changed(old_json: str, inputs: dict) -> list[str]:
    try:
        old = json.loads(old_json)
    except (TypeError, ValueError):
        return ["(no stored inputs)"]
    return sorted(k for k in set(old) | set(inputs) if old.get(k) != inputs.get(k))


def _table(variant, model, cols, scan, complete, inputs=None, specific_force=None):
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
        attrs["substeps_rule"] = "exact Floquet (no discretization)"
    if inputs is not None:
        attrs["inputs_sha256"], attrs["inputs"] = _digest(inputs), json.dumps(inputs, sort_keys=True)
    table = {"speed_rpm": cols["speed_rpm"], **{name: cols[name] for name, _, _ in COLUMNS},
             "crossings": _padded(cols["crossings"], width, np.nan, float),
             "crossing_direction": _padded(cols["directions"], width, 0, np.int8), ATTRS: attrs}
    if cols.get("trace") is not None:
        table.update(cols["trace"])
        attrs.update(cols["trace"]["@trace_attrs"])
        del table["@trace_attrs"]
    if specific_force:
        table["b_lim_mm"] = 1e3 * np.asarray(cols["kappa_crit"], dtype=float) / specific_force
        attrs["specific_force"] = specific_force
    return table


def _spread(indices: np.ndarray) -> list[int]:
    """The indices in bit-reversed order of their position (0, n/2, n/4, 3n/4, …): the
    first few finished speeds sample the whole range, so the work estimate is fair and a
    stopped sweep has a coarse diagram over the range instead of its low end."""
    n = len(indices)
    bits = max(1, int(np.ceil(np.log2(max(n, 2)))))
    rev = [int(format(k, f"0{bits}b")[::-1], 2) for k in range(n)]
    return [int(indices[k]) for k in np.argsort(rev, kind="stable")]


SLOW = 180.0  # s: a table expected to take longer gets a warning with what makes it cheaper


def run_lobes(loaded: LoadedCase, path: Path, jobs: int = 1, backend: str = "loky",
              scheduler: str | None = None, resume: bool = True, progress=None,
              flush_seconds: float = 2.0, warn=None, note=None, busy=None) -> dict[str, dict]:
    """Compute every lobe table the case asks for; returns {variant: table}. ``progress``
    gets (variant, done, total) as speeds finish; ``note`` one-off messages: what is resumed
    or why nothing can be, and the work estimate after the first speed; ``busy`` every 5 s
    (variant, the tasks in flight: `activity.in_flight`), also inside one long speed."""
    case = loaded.case
    note = note or (lambda message: None)
    inputs = lobe_inputs(case)
    digest = _digest(inputs)
    kc = specific_force_of(case)
    rpm = speeds(case)
    scan = kappa_scan(case)
    models = lobe_models(case)
    if warn:
        for w in discretization_warnings(case, models):
            warn(w)
    if case.sdof is not None:
        write_result(path, {"sdof": sdof_reference_tree(case)}, loaded.text, str(loaded.path))
    note(f"lobes: {len(models)} tables ({', '.join(models)}) x {len(rpm)} speeds")
    out = {}
    for variant, model in models.items():
        n = len(rpm)
        cols = {"speed_rpm": rpm, "crossings": [None] * n, "directions": [None] * n,
                **{name: np.full(n, fill) for name, _, fill in COLUMNS}}
        old = read_result(path, f"lobes/{variant}") if (resume and path.exists()) else None
        stored = (old or {}).get(ATTRS, {})
        if old is None:
            pass
        elif stored.get("inputs_sha256") != digest:
            note(f"lobes {variant}: inputs changed since the stored table "
                 f"({', '.join(_changed(stored.get('inputs'), inputs))}); computing all {n} speeds")
        elif not np.array_equal(old["speed_rpm"], rpm):
            note(f"lobes {variant}: speed grid changed; computing all {n} speeds")
        elif not all(name in old for name, _, _ in COLUMNS):
            note(f"lobes {variant}: stored table from an older thinwall; computing all {n} speeds")
        else:
            keep = old["status"] >= 0
            if keep.any():
                note(f"resuming lobes {variant}: {int(keep.sum())} of {n} speeds done")
            for name, _, _ in COLUMNS:
                cols[name][keep] = old[name][keep]
            for i in np.flatnonzero(keep):
                c = old["crossings"][i]
                cols["crossings"][i] = c[~np.isnan(c)]
                cols["directions"][i] = old["crossing_direction"][i][:len(cols["crossings"][i])]
        todo = _spread(np.flatnonzero(cols["status"] == PENDING))

        def flush(complete):
            table = _table(variant, model, cols, scan, complete, inputs, kc)
            write_result(path, {f"lobes/{variant}": table}, loaded.text, str(loaded.path))
            return table

        if progress:
            progress(variant, n - len(todo), n)
        last = start = time.monotonic()
        told = False
        try:
            beat = (lambda items, v=variant: busy(v, items)) if busy else None
            for count, (i, b) in enumerate(sweep(model, rpm, todo, scan, jobs, backend, scheduler, warn=warn,
                                                 heartbeat=beat), start=1):
                for name, attr, _ in COLUMNS:
                    cols[name][i] = getattr(b, attr)
                cols["crossings"][i], cols["directions"][i] = b.crossings, b.directions
                if progress:
                    progress(variant, int(np.sum(cols["status"] >= 0)), n)
                elapsed = time.monotonic() - start
                if count == jobs:
                    warm = elapsed  # every worker started and finished one speed
                # the work estimate once 5 % of the speeds (and two per worker) are done: the
                # first speed alone also pays for starting the workers and over-predicted 4-6x,
                # so the rate is taken after each worker's first speed; the speeds are computed
                # spread over the range (`_spread`), so 5 % is a fair sample. (Timed probes before
                # the sweep over-predicted 10-15x on a stiff part: a probe's kappa is not the
                # search's.)
                if not told and count >= max(2 * jobs, 0.05 * len(todo)) and count < len(todo):
                    told = True
                    left = (elapsed - warm) * (len(todo) - count) / (count - jobs)
                    if left >= 10:
                        note(f"lobes {variant} ({model.method}): {count} of {len(todo)} speeds in {elapsed:.0f} s "
                             f"on {jobs} worker(s); about {_duration(left)} to go")
                    if left > SLOW and warn:
                        warn(f"lobes {variant}: about {_duration(left)} to go; cheaper: "
                             + ("the exact method (lobes.methods: [exact]), whose cost does not grow with the "
                                "part's frequencies; " if model.method != "exact" else "")
                             + ("lobes.crossings: first (only the lobe); " if scan.crossings != "first" else "")
                             + "fewer speeds, a lower lobes.kappa.max, or more --jobs (stopped now, a rerun "
                               "resumes the finished speeds)")
                if time.monotonic() - last > flush_seconds:
                    flush(False)
                    last = time.monotonic()
        except BaseException:  # a signal, a dead worker, an error: keep the finished speeds
            flush(False)
            raise
        if case.lobes.trace != "none" and model.method == "exact":
            cols["trace"] = _stored_trace(old) if not len(todo) else None
            if cols["trace"] is None:
                flush(False)  # the grid is done; the table is complete once traced
                cols["trace"] = trace_table(model, rpm, cols, scan, jobs, backend, scheduler,
                                            progress=(lambda d, t: progress(f"{variant} trace", d, t)) if progress else None,
                                            warn=warn, mode=case.lobes.trace,
                                            heartbeat=(lambda items, v=variant: busy(f"{v} trace", items)) if busy else None)
        out[variant] = flush(True)
    return out


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"


def _stored_trace(old) -> dict | None:
    """The traced curve of a stored table whose every speed was reused (same inputs); None
    (traced again) for one traced by another `trace.TRACE_VERSION`."""
    from thinwall_cli.methods.trace import TRACE_VERSION

    if old is None or "branches" not in old or not old.get(ATTRS, {}).get("complete") \
            or old[ATTRS].get("traced_version") != TRACE_VERSION:
        return None
    keys = ("branches", "minima", "cusps", "folds", "gaps")
    attrs = {k: v for k, v in old[ATTRS].items() if k.startswith("traced_")}
    return {**{k: old[k] for k in keys if k in old}, "@trace_attrs": attrs}
