"""Resumable lobe sweeps: compute the missing speeds, flush finished ones to the result file.

The table of a variant is rewritten (atomically) at most every ``flush_seconds`` and at the
end, so a stopped run loses at most that much work. On a rerun, a stored table is reused
when it was computed from the same *inputs* — the canonical parsed content of every section
the lobes depend on (`lobe_inputs`: tube, material, mesh, clamp, contact, modes, damping,
arm, the cutting overlap, sdm, the κ grid, sdof, and the search's version; with process
damping also its coefficient, the cutting radius and K_c, which enter ν), not the case
text, so comments, the
description or a tuning section do not void it — and the same speed grid: only speeds whose
``status`` is still −1 are computed. b_lim is derived when the table is written, so a new
``specific_force`` reuses everything (without process damping). An exact table is then
traced between its speeds (methods/trace.py, ``lobes.trace``); the table is ``complete``
once traced, and a rerun that reuses every speed reuses the trace too (a stop during the
trace retraces). With ``cutting.process_damping`` every table has a regenerative-only twin,
``<name>_regenerative``, computed from the inputs without it (`lobe_models`).
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from thinwall_cli.case import Case, LoadedCase
from thinwall_cli.case.messages import plural
from thinwall_cli.methods.boundary import (
    STATUS_TEXT,
    Converged,
    Fixed,
    KappaScan,
    SdofExact,
    speed_boundary,
    steps_for,
)
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.methods.sdm.lobes import Isolated, SemiDiscretized
from thinwall_cli.methods.sdof import (
    Sdof,
    closed_form_lobes,
    nyquist_curve,
    nyquist_kappa,
)
from thinwall_cli.methods.trace import trace_table
from thinwall_cli.part.build import (
    Workpiece,
    build_workpiece,
    part_warnings,
    tool_inputs,
    workpiece_inputs,
)
from thinwall_cli.plant.adapters import (
    arm_of,
    cutting_radius,
    plant_variant,
    process_damping_of,
    specific_force_of,
    tool_of,
)
from thinwall_cli.plant.periodic import sdof_plant
from thinwall_cli.results.store import ATTRS, read_result, write_result
from thinwall_cli.studies.resume import SEARCH_VERSION, changed, digest, duration, resumable_sweep, spread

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


def lobe_inputs(case) -> dict:
    """The parsed case content the lobe tables depend on, section by section (JSON-able)."""
    sections = ("tube", "material", "mesh", "clamp", "contact", "modes", "damping", "arm", "sdm", "sdof")
    out = case.model_dump(mode="json", include=set(sections))
    out["cutting"] = {"overlap": case.cutting.overlap}
    out["kappa"] = case.lobes.kappa.model_dump(mode="json")
    out["crossings"] = case.lobes.crossings
    out["trace"] = case.lobes.trace
    out["search"] = SEARCH_VERSION

    if case.tool is not None:
        out["tool"] = tool_inputs(case)
    if not case.generated:  # a part file's content, not its path
        out["workpiece"] = workpiece_inputs(case)
    return out


REGENERATIVE = "_regenerative"  # the suffix of a table's regenerative-only twin (process damping)


def damped_inputs(case, work: Workpiece | None = None) -> dict:
    """`lobe_inputs` of the tables with process damping: also C_i, the cutting radius R and
    K_c (ν = C_i/(K_c V), V = 2πRn/60); the same as `lobe_inputs` without it."""
    out = lobe_inputs(case)
    if case.cutting.damped:
        pd = case.cutting.process_damping
        out["cutting"] = {**out["cutting"], "process_damping": {
            "coefficient": pd.coefficient, "radius": cutting_radius(case, work),
            "specific_force": specific_force_of(case)}}
    return out


def is_damped(model) -> bool:
    """The model's plant has process damping."""
    return bool(getattr(getattr(model, "plant", None), "process_damping", 0.0))


def _table(variant, model, cols, scan, complete, inputs=None, specific_force=None, damping=None):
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
    if damping:
        attrs.update(damping)
    if inputs is not None:
        attrs["inputs_sha256"], attrs["inputs"] = digest(inputs), json.dumps(inputs, sort_keys=True)
    attrs.update(cols.get("kept_attrs", {}))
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
    kc = specific_force_of(case)
    rpm = speeds(case)
    scan = kappa_scan(case)
    work = build_workpiece(case) if case.sdof is None else None
    models = lobe_models(case, work)
    plain, damped = lobe_inputs(case), damped_inputs(case, work)
    if warn:
        for w in discretization_warnings(case, models) + (part_warnings(build_workpiece(case)) if case.has_part else []):
            warn(w)
    if case.sdof is not None:
        write_result(path, {"sdof": sdof_reference_tree(case)}, loaded.text, str(loaded.path))
    note(f"lobes: {plural(len(models), 'table', 'tables')} ({', '.join(models)}) x {plural(len(rpm), 'speed', 'speeds')}")
    out = {}
    for variant, model in models.items():
        inputs = damped if is_damped(model) else plain
        inputs_digest = digest(inputs)
        attrs = damping_attrs(case, work, model, variant)
        n = len(rpm)
        cols = {"speed_rpm": rpm, "crossings": [None] * n, "directions": [None] * n,
                **{name: np.full(n, fill) for name, _, fill in COLUMNS}}
        old = read_result(path, f"lobes/{variant}") if (resume and path.exists()) else None
        _restore(old, cols, inputs, inputs_digest, variant, note)
        todo = spread(np.flatnonzero(cols["status"] == PENDING))

        def flush(complete, variant=variant, model=model, cols=cols, inputs=inputs, attrs=attrs):
            table = _table(variant, model, cols, scan, complete, inputs, kc, attrs)
            write_result(path, {f"lobes/{variant}": table}, loaded.text, str(loaded.path))
            return table

        if progress:
            progress(variant, n - len(todo), n)
        estimate = _WorkEstimate(variant, model.method, scan.crossings, jobs, len(todo), note, warn)

        def finished(count, i, b, variant=variant, cols=cols, n=n, estimate=estimate):
            for name, attr, _ in COLUMNS:
                cols[name][i] = getattr(b, attr)
            cols["crossings"][i], cols["directions"][i] = b.crossings, b.directions
            if progress:
                progress(variant, int(np.sum(cols["status"] >= 0)), n)
            estimate.finished(count)

        beat = (lambda items, v=variant: busy(v, items)) if busy else None
        resumable_sweep(model, rpm, todo, scan, jobs, backend, scheduler, speed_boundary, finished,
                        lambda: flush(False), flush_seconds, warn=warn, heartbeat=beat)
        if not len(todo) and old is not None:  # every speed reused: so is the discretisation error estimate
            cols["kept_attrs"] = {k: v for k, v in old.get(ATTRS, {}).items()
                                  if k.startswith(("mesh_", "identification_"))}
        if case.lobes.trace != "none" and model.method == "exact":
            cols["trace"] = _stored_trace(old) if not len(todo) else None
            if cols["trace"] is None:
                flush(False)  # the grid is done; the table is complete once traced
                cols["trace"] = trace_table(model, rpm, cols, scan, jobs, backend, scheduler,
                                            progress=(lambda d, t: progress(f"{variant} trace", d, t)) if progress else None,
                                            warn=warn, mode=case.lobes.trace,
                                            heartbeat=(lambda items, v=variant: busy(f"{v} trace", items)) if busy else None)
        out[variant] = flush(True)
    if case.checks.mesh_error and case.meshed:
        for variant, extra in _mesh_error(case, out, scan, note, path).items():
            out[variant][ATTRS].update(extra)
            write_result(path, {f"lobes/{variant}": out[variant]}, loaded.text, str(loaded.path))
    if case.workpiece.source == "frf" and case.checks.identification_samples:
        exact = [t for t in out.values() if t[ATTRS].get("method") == "exact"]
        if not all("identification_band_kappa" in t[ATTRS] for t in exact):  # (else every table was reused)
            from thinwall_cli.studies.identification import identification_band

            note(f"lobes: the absolute limit over {case.checks.identification_samples} bootstrap identifications "
                 "of the tap test (its noise's spread)")
            for variant, extra in identification_band(case, out, scan).items():
                out[variant][ATTRS].update(extra)
                write_result(path, {f"lobes/{variant}": out[variant]}, loaded.text, str(loaded.path))
    return out


def _mesh_error(case: Case, tables: dict, scan, note, path) -> dict:
    """The discretisation error estimate of each exact table (studies/convergence.py), kept
    from a stored table whose inputs and limit are the same."""
    from thinwall_cli.studies.convergence import extrapolating, mesh_error, refined_part, stored_choice

    if all("mesh_error_estimate" in t[ATTRS] for t in tables.values() if t[ATTRS].get("method") == "exact"):
        return {}  # every table (and its estimate) was reused
    if not case.generated:
        work, words = refined_part(case)
        if work is None:
            note(f"lobes: no discretisation error estimate for the imported mesh ({words}): compare two meshes "
                 "of the part from your mesher")
            return {}
        note(f"lobes: the absolute limit on the mesh refined once, {words} (the discretisation error estimate)")
        return mesh_error(case, tables, scan)
    choice = extrapolating(stored_choice(path, case), case)
    note("lobes: the absolute limit on " + ("the previous mesh of the convergence sequence" if choice else
                                            "a mesh one refinement finer") + " (the discretisation error estimate)")
    return mesh_error(case, tables, scan, choice)


def _restore(old: dict | None, cols: dict, inputs: dict, inputs_digest: str, variant: str, note) -> None:
    """Copy into ``cols`` the finished speeds of a stored table computed from the same inputs
    on the same speed grid; else say why it cannot be resumed."""
    if old is None:
        return
    rpm, n = cols["speed_rpm"], len(cols["speed_rpm"])
    stored = old.get(ATTRS, {})
    if stored.get("inputs_sha256") != inputs_digest:
        note(f"lobes {variant}: inputs changed since the stored table "
             f"({', '.join(changed(stored.get('inputs'), inputs))}); computing all {n} speeds")
    elif not np.array_equal(old["speed_rpm"], rpm):
        note(f"lobes {variant}: speed grid changed; computing all {n} speeds")
    elif not all(name in old for name, _, _ in COLUMNS):
        note(f"lobes {variant}: stored table from an older thinwall; computing all {n} speeds")
    else:
        keep = old["status"] >= 0
        if keep.any():
            note(f"resuming lobes {variant}: {int(keep.sum())} of {plural(n, 'speed', 'speeds')} done")
        for name, _, _ in COLUMNS:
            cols[name][keep] = old[name][keep]
        for i in np.flatnonzero(keep):
            c = old["crossings"][i]
            cols["crossings"][i] = c[~np.isnan(c)]
            cols["directions"][i] = old["crossing_direction"][i][:len(cols["crossings"][i])]


class _WorkEstimate:
    """The time a table's sweep has left, said once 5 % of its speeds (and two per worker)
    are done, and a warning with what makes it cheaper when that exceeds `SLOW`.

    A worker's first speed also pays for starting it, so the rate is taken after each
    worker's first speed; the speeds are computed spread over the range (`resume.spread`),
    so 5 % is a fair sample of the rest. The estimate is from measured work only: a timed
    probe's κ is not the search's."""

    def __init__(self, variant: str, method: str, crossings: str, jobs: int, todo: int, note, warn):
        self.variant, self.method, self.crossings, self.jobs, self.todo = variant, method, crossings, jobs, todo
        self.note, self.warn = note, warn
        self.start = time.monotonic()
        self.warm = 0.0
        self.told = False

    def finished(self, count: int) -> None:
        """``count`` speeds of the sweep are done."""
        jobs, todo, variant = self.jobs, self.todo, self.variant
        elapsed = time.monotonic() - self.start
        if count == jobs:
            self.warm = elapsed  # every worker started and finished one speed
        if self.told or count < max(2 * jobs, 0.05 * todo) or count >= todo:
            return
        self.told = True
        left = (elapsed - self.warm) * (todo - count) / (count - jobs)
        if left >= 10:
            self.note(f"lobes {variant} ({self.method}): {count} of {todo} speeds in {elapsed:.0f} s "
                      f"on {jobs} worker(s); about {duration(left)} to go")
        if left > SLOW and self.warn:
            self.warn(f"lobes {variant}: about {duration(left)} to go; cheaper: "
                      + ("the exact method (lobes.methods: [exact]), whose cost does not grow with the "
                         "part's frequencies; " if self.method != "exact" else "")
                      + ("lobes.crossings: first (only the lobe); " if self.crossings != "first" else "")
                      + "fewer speeds, a lower lobes.kappa.max, or more --jobs (stopped now, a rerun "
                        "resumes the finished speeds)")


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


def kappa_scan(case: Case) -> KappaScan:
    k = case.lobes.kappa
    return KappaScan(k.max, k.min, k.scan_points, k.rtol, crossings=case.lobes.crossings)


def speeds(case: Case) -> np.ndarray:
    s = case.lobes.speed
    return np.linspace(s.start, s.stop, s.count)


def substeps_of(case: Case) -> Fixed | Converged:
    """``sdm.substeps``: a number is `Fixed`, "auto" is `Converged` (Richardson)."""
    sd = case.sdm
    if sd.substeps == "auto":
        return Converged(sd.tolerance, sd.max_substeps)
    return Fixed(int(sd.substeps))


def variant_name(variant: str, method: str) -> str:
    """`/lobes/<name>`: the exact method keeps the plain variant name."""
    return variant if method == "exact" else f"{variant}_{method}"


def damping_attrs(case: Case, work: Workpiece | None, model, name: str) -> dict:
    """The process-damping attributes of a table: C_i, R, ν/T on a table with it; on a
    regenerative twin the table it is the twin of; nothing without process damping."""
    if not case.cutting.damped:
        return {}
    if is_damped(model):
        return {"process_damping_coefficient": float(case.cutting.process_damping.coefficient),
                "process_damping_radius": float(cutting_radius(case, work)),
                "process_damping_nu_per_period": float(model.plant.process_damping)}
    return {"regenerative_of": name[:-len(REGENERATIVE)]} if name.endswith(REGENERATIVE) else {}


def lobe_models(case: Case, work: Workpiece | None = None) -> dict[str, object]:
    """Evaluator per result variant name (the `/lobes/<variant>` tables of the case). With
    ``cutting.process_damping`` every table's plant has it, and each is followed by its
    regenerative-only twin ``<name>_regenerative`` (the same model without it)."""
    mu = case.cutting.overlap
    wa, wb = case.sdm.weights
    sub = substeps_of(case)
    models = {}
    if case.sdof is not None:
        sd = case.sdof
        ref = Sdof(sd.mass, sd.stiffness, sd.damping_ratio)
        plant = sdof_plant(sd.mass, sd.stiffness, sd.damping_ratio)
        if mu == 1.0:
            models["sdof_exact"] = SdofExact(ref, "closed_form")
        models["sdof_nyquist"] = SdofExact(ref, "nyquist", mu)
        models["sdof_floquet"] = Exact(plant, mu)
        for k in sd.steps:
            # the 1-DOF plant has two identical segments: k steps = k/2 sub-steps each
            models[f"sdof_sdm_k{k}"] = SemiDiscretized(plant, mu, Fixed(max(k // 2, 1)), weights=(wa, wb))
            models[f"sdof_isolated_k{k}"] = Isolated(plant, mu, Fixed(max(k // 2, 1)))
        return models
    work = work or build_workpiece(case)
    arm = arm_of(case)
    pd = process_damping_of(case, work)

    def model(method, plant):
        if method == "exact":
            return Exact(plant, mu)
        if method == "sdm":
            return SemiDiscretized(plant, mu, sub, weights=(wa, wb))
        return Isolated(plant, mu, sub)

    for variant in case.lobes.variants:
        plant = plant_variant(work, variant, arm, tool_of(case), pd)
        regenerative = plant_variant(work, variant, arm, tool_of(case)) if pd else None
        for method in case.lobes.methods:
            name = variant_name(variant, method)
            models[name] = model(method, plant)
            if pd:
                models[name + REGENERATIVE] = model(method, regenerative)
    return models


def discretization_warnings(case: Case, models: dict) -> list[str]:
    """Warn, before a run, when a fixed discretization is coarser than the plant's fastest
    mode (fewer than 2 steps per period at the lowest speed): its lobes are then far from
    the model's answer (k = 18 is 7x too high at 300 rpm on the paper tube)."""
    out = []
    if case.lobes is None:
        return out
    slowest = 60.0 / case.lobes.speed.start
    for name, model in models.items():
        sub = getattr(model, "substeps", None)
        if isinstance(sub, Fixed):
            need = steps_for(model.plant.fastest_rate(), slowest, model.plant.positions)
            if sub.m < need:
                out.append(f"lobes/{name}: {sub.m} sub-step(s) per element pass resolve the plant's fastest "
                           f"mode ({model.plant.fastest_rate():.0f} rad/s) with fewer than 2 steps per period at "
                           f"{case.lobes.speed.start:g} rpm (needs >= {need}); this {model.method} table is not "
                           "converged (use the default exact method, or substeps: auto)")
    return out


def sdof_reference_tree(case: Case, lobes: int = 8, points: int = 400) -> dict:
    """/sdof: the Nyquist curve at ``sdof.nyquist_rpm`` (fig 5.5) and the individual
    closed-form lobes j = 0 … lobes−1 (fig 5.6)."""
    sd = case.sdof
    ref = Sdof(sd.mass, sd.stiffness, sd.damping_ratio)
    T = 60.0 / sd.nyquist_rpm
    w = np.linspace(1e-3, 4.0, 20000) * ref.omega_n
    L = nyquist_curve(ref, T, case.cutting.overlap, w)
    tree = {"nyquist": {"omega": w, "real": L.real, "imag": L.imag,
                        "kappa_crit": np.array(nyquist_kappa(ref, T, case.cutting.overlap)),
                        "@attrs": {"speed_rpm": sd.nyquist_rpm}},
            "@attrs": {"mass": sd.mass, "stiffness": sd.stiffness, "damping_ratio": sd.damping_ratio,
                       "minimum_kappa": ref.minimum_kappa()}}
    wl = ref.omega_n * (1 + np.geomspace(1e-4, 3.0, points))
    for j in range(lobes):
        rpm, kappa = closed_form_lobes(ref, j, wl)
        tree[f"lobe_{j}"] = {"speed_rpm": rpm, "kappa": kappa}
    return tree
