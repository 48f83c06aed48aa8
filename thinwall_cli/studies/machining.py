"""The machining stage: case → plant variants → stability evaluators (pure)."""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from thinwall_cli.case import Case
from thinwall_cli.plant.arm import ArmParameters
from thinwall_cli.plant.cutting import specific_force
from thinwall_cli.plant.periodic import PeriodicPlant, ToolModes, sdof_plant, tube_plant
from thinwall_cli.methods.boundary import Converged, Exact, Fixed, Isolated, KappaScan, SdofExact, SemiDiscretized, steps_for
from thinwall_cli.methods.sdof import Sdof, closed_form_lobes, nyquist_curve, nyquist_kappa
from thinwall_cli.part.build import Workpiece, build_workpiece, tool_from_frf, tool_inputs, workpiece_inputs


def arm_of(case: Case) -> ArmParameters | None:
    return None if case.arm is None else ArmParameters(**case.arm.model_dump())


def tool_of(case: Case) -> ToolModes | None:
    """The case's flexible tool (``tool.modes``, or identified from ``tool.frf``), or None
    for a rigid tool."""
    if case.tool is None:
        return None
    if case.tool.frf is not None:
        return tool_from_frf(case.tool.frf)
    modes = case.tool.modes
    return ToolModes(np.array([t.frequency_hz for t in modes]), np.array([t.damping_ratio for t in modes]),
                     np.array([t.stiffness for t in modes]))


def plant_variant(work: Workpiece, variant: str, arm: ArmParameters | None,
                  tool: ToolModes | None = None) -> PeriodicPlant:
    """The periodic plant (2.18) of one lobe variant.

    Parameters
    ----------
    work : Workpiece
        From `build_workpiece`.
    variant : {"no_arm", "passive_arm"}
        Without the robot arm, or with it attached and the actuator force F_a = 0.
    arm : ArmParameters or None
        Masses (kg), stiffnesses (N/m), dampings (N s/m); needed by ``passive_arm``.
    tool : ToolModes, optional
        A flexible tool's modes (`tool_of`); None: a rigid tool.

    Returns
    -------
    PeriodicPlant
        Per contact position: A0 (κ-free state matrix, SI), the cutting-force input e and
        the tool displacement row f (m per state unit).
    """
    km = work.kept_modes
    return tube_plant(km, km.tool, km.arm, arm if variant == "passive_arm" else None, tool)


def kappa_scan(case: Case) -> KappaScan:
    k = case.lobes.kappa
    return KappaScan(k.max, k.min, k.scan_points, k.rtol, crossings=case.lobes.crossings)


def specific_force_of(case: Case) -> float | None:
    """K_c (N/m²) of ``cutting.specific_force`` (a number or a material name), or None."""
    return specific_force(case.cutting.specific_force)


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


def lobe_models(case: Case, work: Workpiece | None = None) -> dict[str, object]:
    """Evaluator per result variant name (the `/lobes/<variant>` tables of the case)."""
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
    for variant in case.lobes.variants:
        plant = plant_variant(work, variant, arm, tool_of(case))
        for method in case.lobes.methods:
            name = variant_name(variant, method)
            if method == "exact":
                models[name] = Exact(plant, mu)
            elif method == "sdm":
                models[name] = SemiDiscretized(plant, mu, sub, weights=(wa, wb))
            else:
                models[name] = Isolated(plant, mu, sub)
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


def check_plant_warnings(case: Case, work: Workpiece) -> list[str]:
    """Warn, before a controller stage, when the sampled check plant (``check_substeps``
    sub-steps per element pass, the "converged plant") gives fewer than 2 steps per period
    of the plant's fastest mode at the stage's slowest speed: its ranges are then far from
    the plant's, on either side (on the aluminium tube, modes 2.2-7.5 kHz, an LQG at
    1000 rpm is stable to infinity on m = 4 and loses stability at 7.3e5 N/m on the exact
    closed loop: bench/controllers.py --case alu_tube)."""
    out = []
    stages = []
    if case.design is not None and not case.design.limit:
        stages.append(("design", case.design.check_substeps, min(case.design.speeds), case.design.exact_plant))
    if case.robust is not None:
        stages.append(("robust", case.robust.check_substeps, case.robust.speed, case.robust.exact_plant))
    if not stages:
        return out
    plant = plant_variant(work, "passive_arm", arm_of(case), tool_of(case))
    for name, m, rpm, exact in stages:
        need = steps_for(plant.fastest_rate(), 60.0 / rpm, plant.positions)
        if m < need:
            out.append(f"{name}.check_substeps: {m} sub-steps per element pass resolve the plant's fastest mode "
                       f"({plant.fastest_rate():.0f} rad/s) with fewer than 2 steps per period at {rpm:g} rpm (needs "
                       f">= {need}); the ranges on the 'converged plant' are not converged there"
                       + (f"; the exact closed loop ({'range_plant' if name == 'design' else 'interval_plant'}) is "
                          "the plant's answer" if exact else "; set exact_plant: true for the plant's answer"))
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


def pbh_tree(case: Case, work: Workpiece | None = None, progress=None) -> dict:
    """/pbh/passive_arm: the stabilisability map of the case's `pbh` section (design/lifted.py)
    and, per speed, the realisation sizes at the highest κ of the grid."""
    from thinwall_cli.controllers.lifted import PBH_TOL, control_model, pbh_map

    pb = case.pbh
    plant = plant_variant(work or build_workpiece(case), "passive_arm", arm_of(case), tool_of(case))
    rpm = np.linspace(pb.speed.start, pb.speed.stop, pb.speed.count)
    k = pb.kappa
    kappas = (np.geomspace if k.spacing == "log" else np.linspace)(k.start, k.stop, k.count)
    rows = []
    for i, r in enumerate(rpm):
        rows.append(pbh_map(plant, case.cutting.overlap, [r], kappas, pb.substeps))
        if progress:
            progress("passive_arm", i + 1, len(rpm))
    cm = [control_model(plant, kappas[-1], case.cutting.overlap, r, pb.substeps) for r in rpm]
    return {"pbh/passive_arm": {
        "speed_rpm": rpm, "kappa": kappas,
        **{key: np.concatenate([row[key] for row in rows]) for key in ("status", "unstable", "margin")},
        "minimal_states": np.array([c.minimal_states for c in cm]),
        "response_error": np.array([c.response_error for c in cm]),
        "@attrs": {"tolerance": PBH_TOL, "substeps": pb.substeps, "k": plant.positions * pb.substeps,
                   "literal_states": cm[0].literal_states, "reduced_states": cm[0].reduced_states,
                   "force_scale_N": cm[0].force_scale, "output_scale_m": cm[0].output_scale,
                   "status_legend": "0: stable; 1: every unstable eigenspace reachable from the actuator; "
                                    "2: not stabilisable"}}}


def uncontrolled_limit(plant, overlap: float, rpm: float, kappa) -> float:
    """κ_crit of ``plant`` without control at ``rpm`` (N/m): the exact Floquet method's
    certified first loss of stability over the section's κ range (``kappa``: its ``max``,
    ``min``, ``scan_points``, ``rtol``); inf when stable up to ``max``, NaN when not
    certified. What a controller's range is to be compared with."""
    from thinwall_cli.methods.boundary import speed_result

    scan = KappaScan(kappa.max, kappa.min, kappa.scan_points, kappa.rtol, crossings="first")
    r = speed_result(Exact(plant, overlap), rpm, scan)
    return float(r.kappa_crit) if r.certified else float("nan")


def _one_blas_thread(stage):
    """BLAS on one thread for a sequential stage: its controllers and ranges are then the
    same whatever thread count the machine's BLAS would pick (threaded BLAS changed the D-K
    controllers in their last digits and an edge by 3 %; the matrices are at most a few
    hundred wide, so threads gained little)."""
    @functools.wraps(stage)
    def pinned(*args, **kwargs):
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1):
            return stage(*args, **kwargs)
    return pinned


@_one_blas_thread
def design_tree(case: Case, work: Workpiece | None = None, progress=None) -> dict:
    """/design/<rpm>: the LQG controller of each design speed and its κ ranges (design/lqg.py),
    and /lobes/controlled: the ranges per speed, for the lobe figure."""
    import dataclasses
    import time

    from thinwall_cli.controllers.lqg import Weights, cut_surface, design_lqg, kappa_range, plant_range, resolved_design

    d = case.design
    work = work or build_workpiece(case)
    arm, mu = arm_of(case), case.cutting.overlap
    plant = plant_variant(work, "passive_arm", arm, tool_of(case))
    check = plant_variant(dataclasses.replace(work, keep=d.check_modes or work.part.n_modes), "passive_arm", arm, tool_of(case))
    scan = KappaScan(d.kappa.max, d.kappa.min, d.kappa.scan_points, d.kappa.rtol)
    tree, rows = {}, []
    for i, rpm in enumerate(d.speeds):
        free = uncontrolled_limit(plant, mu, rpm, d.kappa)
        if progress:
            progress(rpm, i + 1, len(d.speeds), None, free, None)  # started: the uncontrolled limit
        t0 = time.perf_counter()
        weights = Weights(**d.weights.model_dump())
        ds = d.published_substeps
        ctrl = design_lqg(plant, d.target_kappa, mu, rpm, weights, substeps=ds)
        design_time = time.perf_counter() - t0
        integ = design_lqg(plant, d.target_kappa, mu, rpm, weights, substeps=ds, integral=True)
        surface = {}
        for name, c in (("", ctrl), ("_integral", integ)):
            for plant_name, m in (("", ds), ("_converged", d.check_substeps)):
                try:
                    s = cut_surface(plant, c, d.target_kappa, mu, rpm, case.cutting.static_force, m)
                except ArithmeticError:  # unstable there: no steady cut
                    s = np.full(plant.positions, np.nan)
                surface[f"surface_offset{name}{plant_name}_m"] = s
        ranges = {"plant": plant_range(plant, ctrl, d.target_kappa, mu, rpm, scan),
                  "plant_integral": plant_range(plant, integ, d.target_kappa, mu, rpm, scan)} if d.exact_plant else {}
        ranges |= {"design": kappa_range(plant, ctrl, d.target_kappa, mu, rpm, scan, ds),
                  "modes": kappa_range(check, ctrl, d.target_kappa, mu, rpm, scan, ds),
                  "converged": kappa_range(plant, ctrl, d.target_kappa, mu, rpm, scan, d.check_substeps)}
        half = d.check_substeps // 2  # the design model itself when that is its resolution
        ranges["half"] = ranges["design"] if half == ds else kappa_range(plant, ctrl, d.target_kappa, mu, rpm, scan, half)
        err = abs(ranges["converged"].high - ranges["half"].high) / 3 / ranges["converged"].high \
            if np.isfinite(ranges["converged"].high) and np.isfinite(ranges["half"].high) else np.nan
        cm = ctrl.model
        group = {"A": ctrl.A, "B": ctrl.B, "C": ctrl.C, "D": ctrl.D, "K": ctrl.K, "M": ctrl.M, **surface,
                 "@attrs": {"dt": ctrl.dt, "target_kappa": d.target_kappa, "design_rho": ctrl.design_rho,
                            "riccati_residual": ctrl.riccati_residual, "design_time_s": design_time,
                            "force_scale_N": cm.force_scale, "output_scale_m": cm.output_scale,
                            "literal_states": cm.literal_states, "reduced_states": cm.reduced_states,
                            "minimal_states": cm.minimal_states, "minimal_response_error": cm.response_error,
                            "controller_states": ctrl.states, "converged_error_estimate": err,
                            "check_modes": d.check_modes or case.modes.compute, "check_substeps": d.check_substeps,
                            "design_substeps": ds, "static_force_N": case.cutting.static_force, "uncontrolled_kappa_crit": free}}
        for name, r in ranges.items():
            group[f"range_{name}"] = r.group()
        if d.design_substeps == "auto":
            res = resolved_design(plant, d.target_kappa, mu, rpm, scan, weights,
                                  known={1: (ctrl, ranges["design"], ranges["plant"])})
            group["resolved"] = _resolved_group(res)
            ranges |= {"resolved_plant": res.plant_range, "resolved_design": res.design_range}
        tree[f"design/{rpm:g}"] = group
        rows.append((rpm, ranges, design_time, err, free, res.substeps if d.design_substeps == "auto" else ds))
        if progress:
            progress(rpm, i + 1, len(d.speeds), ranges, design_time, surface, group.get("resolved"))
    col = lambda name, attr: np.array([getattr(r[1][name], attr) for r in rows])  # noqa: E731
    tree["lobes/controlled"] = {
        "speed_rpm": np.array([r[0] for r in rows]),
        **{f"kappa_{side}_{name}": col(name, side) for name in rows[0][1] if name not in ("half", "plant_integral")
           for side in ("low", "high")},
        **{f"stable_at_target_{name}": col(name, "stable_at_target") for name in rows[0][1]
           if name not in ("half", "plant_integral")},
        "converged_error_estimate": np.array([r[3] for r in rows]),
        "design_time_s": np.array([r[2] for r in rows]),
        "uncontrolled_kappa_crit": np.array([r[4] for r in rows]),
        "design_substeps": np.array([r[5] for r in rows]),
        "@attrs": {"target_kappa": d.target_kappa, "check_modes": d.check_modes or case.modes.compute,
                   "check_substeps": d.check_substeps, "published_substeps": d.published_substeps}}
    if d.settling is not None:
        tree.update(settling_tree(case, plant, scan))
    return tree


def _resolved_group(res) -> dict:
    """/design/<rpm>/resolved: the controller of `design.lqg.resolved_design`, its ranges on
    its design model and on the exact closed loop, and the resolutions tried."""
    c = res.controller
    return {"A": c.A, "B": c.B, "C": c.C, "D": c.D, "K": c.K, "M": c.M,
            "range_plant": res.plant_range.group(), "range_design": res.design_range.group(),
            "trials": res.trials,
            "@attrs": {"design_substeps": res.substeps, "agreed": res.agreed, "tolerance": res.tolerance,
                       "disagreement": res.disagreement,
                       "trials_columns": "substeps, design low, design high, plant low, plant high, disagreement",
                       "dt": c.dt, "design_rho": c.design_rho, "riccati_residual": c.riccati_residual,
                       "force_scale_N": c.model.force_scale, "output_scale_m": c.model.output_scale,
                       "controller_states": c.states}}


@dataclass(frozen=True)
class LimitTask:
    """What every speed of the controlled lobe diagram needs (picklable, for the sweep's
    workers): the passive-arm plant, the overlap, the κ range of the uncontrolled limit,
    the LQR weights and the design model's steps per pass of each curve, and the bracket."""

    plant: object
    overlap: float
    free_kappa: object
    weights: tuple
    substeps: tuple
    rtol: float


def limit_at_speed(task: LimitTask, rpm: float, scan: KappaScan) -> dict:
    """One speed of `limit_tree` (a worker's task; BLAS on one thread): the uncontrolled
    exact κ_crit and, per weight set, `design.lqg.controlled_limit` from it, as plain arrays."""
    from threadpoolctl import threadpool_limits

    from thinwall_cli.controllers.lqg import controlled_limit

    with threadpool_limits(limits=1):
        free = uncontrolled_limit(task.plant, task.overlap, rpm, task.free_kappa)
        out = []
        for j, (w, m) in enumerate(zip(task.weights, task.substeps)):  # the whole stable set for the first only
            L = controlled_limit(task.plant, task.overlap, rpm, scan, free, w, m, task.rtol, whole=j == 0)
            c = L.controller
            tried = np.array(L.tried, dtype=float).reshape(-1, 2)
            out.append({"kappa": L.kappa, "target": L.target, "tried": tried, "bounded": np.isin(tried[:, 0], L.bounded),
                        "range": L.range, "matrices": None if c is None else
                        {"A": c.A, "B": c.B, "C": c.C, "D": c.D, "@attrs": {
                            "dt": c.dt, "force_scale_N": c.model.force_scale, "output_scale_m": c.model.output_scale,
                            "controller_states": c.states, "design_rho": c.design_rho}}})
    return {"free": free, "curves": out}


def limit_inputs(case: Case) -> dict:
    """What the controlled lobe diagram depends on (for resuming a stored one): the whole
    case but its name, description and the lobe-only settings."""
    data = case.model_dump(mode="json")
    for key in ("name", "description"):
        data.pop(key, None)
    data["workpiece"], data["tool"] = workpiece_inputs(case), tool_inputs(case)  # files by content, not path
    lobes = data.get("lobes") or {}
    data["lobes"] = {"speed": lobes.get("speed")}  # the default speed grid; methods, trace … do not matter
    if data.get("design"):
        data["design"].pop("settling", None)
    from thinwall_cli.studies.lobes import SEARCH_VERSION

    data["search"] = SEARCH_VERSION  # a search that can report other edges recomputes, not resumes
    return data


def limit_tree(case: Case, work: Workpiece | None = None, progress=None, jobs: int = 1, backend: str = "loky",
               scheduler: str | None = None, stored: dict | None = None, flush=None, flush_seconds: float = 10.0,
               note=None) -> dict:
    """The controlled lobe diagram (``design.target_kappa: max``, issue 18): at every design
    speed (default: the lobe grid) the highest target κ_t whose LQG (the case's weights, and
    each of ``design.limit_r`` as the control weight r, on the design model of
    ``design_substeps``; then the case's weights on each of ``design.limit_substeps``) is
    stable on all of [0, κ_t] on the exact closed loop of the plant
    (`design.lqg.controlled_limit`), beside the uncontrolled exact κ_crit of the passive arm.
    /lobes/controlled_limit holds the columns (rows: those curves in that order, attributes
    ``r_weights`` and ``design_substeps`` per row; ``status`` 1 where a speed is done, −1
    not yet), /design/limit/<rpm>
    the case's controller at its limit with its whole stable set on the plant and every target
    tried. Speeds run in parallel (`sweep`). With ``design.settling`` also /settling/<rpm>
    (`settling_tree`).

    ``stored``: the result file read back (`store.read_result`); its finished speeds are kept
    when computed from the same inputs (`limit_inputs`). ``flush(tree)`` receives the partial
    tree every ``flush_seconds`` and when the sweep is stopped (a signal, an error), so a
    rerun resumes."""
    import dataclasses
    import time

    from threadpoolctl import threadpool_limits

    from thinwall_cli.controllers.lqg import Weights
    from thinwall_cli.studies.lobes import _digest
    from thinwall_cli.parallel.sweep import sweep

    d = case.design
    work = work or build_workpiece(case)
    plant = plant_variant(work, "passive_arm", arm_of(case), tool_of(case))
    base = Weights(**d.weights.model_dump())
    weights = tuple(dataclasses.replace(base, r=r) for r, _ in d.limit_curves)
    substeps = tuple(m for _, m in d.limit_curves)
    task = LimitTask(plant, case.cutting.overlap, d.kappa, weights, substeps, d.limit_rtol)
    rpm = np.asarray(d.speeds if d.speeds is not None else speeds(case), dtype=float)
    scan = KappaScan(d.kappa.max, d.kappa.min, d.kappa.scan_points, d.kappa.rtol)
    inputs = limit_inputs(case)
    digest = _digest(inputs)
    rows = [None] * len(rpm)
    old = ((stored or {}).get("lobes") or {}).get("controlled_limit")
    if old is not None and (old["@attrs"].get("inputs_sha256") == digest and np.array_equal(old["speed_rpm"], rpm)
                            and "status" in old):
        groups = ((stored.get("design") or {}).get("limit") or {})
        for i in np.flatnonzero(np.asarray(old["status"]) == 1):
            rows[i] = {"free": float(old["uncontrolled_kappa_crit"][i]), "kappa": old["kappa_limit"][:, i],
                       "target": old["design_target_kappa"][:, i], "group": groups[f"{rpm[i]:g}"]}
        if note and any(r is not None for r in rows):
            note(f"resuming the controlled limit: {sum(r is not None for r in rows)} of {len(rpm)} speeds done")
    elif old is not None and note:
        note(f"the stored controlled limit is from other inputs or speeds; computing all {len(rpm)} speeds")
    kc = specific_force_of(case)

    def tree() -> dict:
        W, nan = len(weights), np.full(len(weights), np.nan)
        col = lambda key: np.array([r[key] if r is not None else nan for r in rows], dtype=float).T.reshape(W, -1)  # noqa: E731
        kappa = col("kappa")
        free = np.array([r["free"] if r is not None else np.nan for r in rows], dtype=float)
        with np.errstate(invalid="ignore", divide="ignore"):
            table = {"speed_rpm": rpm, "kappa_limit": kappa, "design_target_kappa": col("target"),
                     "uncontrolled_kappa_crit": free, "ratio": kappa / free,
                     "status": np.array([1 if r is not None else -1 for r in rows], dtype=np.int8),
                     "envelope_kappa": np.where(np.isnan(kappa).all(axis=0), np.nan,
                                                np.nanmax(np.where(np.isnan(kappa), -np.inf, kappa), axis=0)),
                     "@attrs": {"r_weights": np.array([w.r for w in weights]), "rtol": d.limit_rtol,
                                "design_substeps": np.array(substeps), "speeds_from": "design.speeds" if d.speeds
                                else "lobes.speed", "inputs_sha256": digest, "complete": all(r is not None for r in rows)}}
        if kc:
            table["b_lim_mm"] = 1e3 * kappa / kc
            table["uncontrolled_b_lim_mm"] = 1e3 * free / kc
            table["@attrs"]["specific_force_N_m2"] = kc
        return {"lobes/controlled_limit": table,
                **{f"design/limit/{r:g}": row["group"] for r, row in zip(rpm, rows) if row is not None}}

    todo = [i for i, r in enumerate(rows) if r is None]
    last = time.monotonic()
    try:
        for i, res in sweep(task, rpm, todo, scan, jobs, backend, scheduler, fn=limit_at_speed):
            rows[i] = _limit_row(res, weights[0].r)
            if progress:
                progress(rpm[i], sum(r is not None for r in rows), len(rpm), res)
            if flush and time.monotonic() - last > flush_seconds:
                flush(tree())
                last = time.monotonic()
    except BaseException:  # a signal, a dead worker, an error: keep the finished speeds
        if flush and any(r is not None for r in rows):
            flush(tree())
        raise
    out = tree()
    if d.settling is not None:
        with threadpool_limits(limits=1):
            out.update(settling_tree(case, plant, scan))
    return out


def _limit_row(res: dict, r_weight: float) -> dict:
    """One finished speed of `limit_tree`: its columns and its /design/limit/<rpm> group."""
    first = res["curves"][0]
    group = dict(first["matrices"] or {})
    group["@attrs"] = {**group.get("@attrs", {}), "kappa_limit": first["kappa"], "target_kappa": first["target"],
                       "uncontrolled_kappa_crit": res["free"], "r_weight": r_weight}
    group["tried"], group["tried_bounded"] = first["tried"], first["bounded"]
    if first["range"] is not None:  # (the whole stable set for the case's weights only)
        group["range_plant"] = first["range"].group(target_kappa=first["kappa"])
    return {"free": res["free"], "kappa": np.array([c["kappa"] for c in res["curves"]], dtype=float),
            "target": np.array([c["target"] for c in res["curves"]], dtype=float), "group": group}


def settling_tree(case: Case, plant, scan: KappaScan) -> dict:
    """/settling/<rpm>: the fast-settling controller of ch. 4.3 (design/lqg.design_settling),
    its response from rest to F_c0 on the design model and the converged plant, beside the
    integral-action LQG of the design section, and its κ ranges (fig 4.5)."""
    import time

    from thinwall_cli.controllers.lqg import (SettlingWeights, Weights, design_lqg, design_settling, kappa_range, plant_range,
                             plant_response, resolved_design, response, settling_time, tune_settling)

    d, st, mu = case.design, case.design.settling, case.cutting.overlap
    rpm, kappa = st.speed, st.kappa or case.design.target_kappa
    T = 60.0 / rpm
    revs = int(np.ceil(st.duration / T))
    weights = Weights(**d.weights.model_dump())
    tuning, fs = SettlingWeights(st.W1, st.W2, st.W3, st.R, st.R_d, st.q_i), case.cutting.static_force
    t0 = time.perf_counter()
    ctrl = design_settling(plant, kappa, mu, rpm, tuning, weights)
    design_time = time.perf_counter() - t0
    lqg = design_lqg(plant, kappa, mu, rpm, weights, integral=True)
    time_s = np.arange(revs + 1) * T

    def on_plant(c, name=""):
        """A controller's response on the plant resolved until it changes < 1 % (the settling
        time a user sees): its datasets and attributes."""
        y, u, m, change = plant_response(plant, c, kappa, mu, rpm, fs, revs, d.check_substeps)
        with np.errstate(over="ignore", invalid="ignore"):
            return ({f"sensor{name}_plant_m": y, f"force{name}_plant_N": u},
                    {f"settling_time{name}_plant_s": settling_time(time_s, y, st.band), f"plant_substeps{name}": m,
                     f"plant_response_change{name}": change})

    group = {"time_s": time_s, "A": ctrl.A, "B": ctrl.B, "C": ctrl.C, "D": ctrl.D, "K": ctrl.K, "M": ctrl.M}
    attrs = {"speed_rpm": rpm, "kappa": kappa, "dt": ctrl.dt, "static_force_N": fs,
             "band": st.band, "design_time_s": design_time, "design_rho": ctrl.design_rho,
             "slowest_time_constant_s": -T / np.log(ctrl.design_rho), "lqg_integral_design_rho": lqg.design_rho,
             "riccati_residual": ctrl.riccati_residual, "controller_states": ctrl.states,
             "check_substeps": d.check_substeps,
             **{f"weight_{k}": getattr(st, k) for k in ("W1", "W2", "W3", "R", "R_d", "q_i")}}
    for name, c in (("", ctrl), ("_lqg_integral", lqg)):
        for plant_name, m in (("", 1), ("_converged", d.check_substeps)):
            y, u = response(plant, c, kappa, mu, rpm, fs, revs, m)
            group[f"sensor{name}{plant_name}_m"] = y
            group[f"force{name}{plant_name}_N"] = u
            attrs[f"settling_time{name}{plant_name}_s"] = settling_time(time_s, y, st.band)
        data, a = on_plant(c, name)
        group |= data
        attrs |= a
    ranges = {"plant": plant_range(plant, ctrl, kappa, mu, rpm, scan)} if d.exact_plant else {}
    ranges |= {name: kappa_range(plant, ctrl, kappa, mu, rpm, scan, m) for name, m in
               (("design", 1), ("converged", d.check_substeps))}
    for name, r in ranges.items():
        group[f"range_{name}"] = r.group()
    m_design = 1
    if d.design_substeps == "auto":  # the settling design on the resolved model (as the LQG's)
        res = resolved_design(plant, kappa, mu, rpm, scan, weights,
                              known={1: (ctrl, ranges["design"], ranges["plant"])} if "plant" in ranges else None,
                              design=lambda m: design_settling(plant, kappa, mu, rpm, tuning, weights, substeps=m))
        m_design = res.substeps
        data, a = on_plant(res.controller)
        group["resolved"] = _resolved_group(res) | data
        group["resolved"]["@attrs"] |= a
    if st.target_s is not None:
        tuned = tune_settling(plant, kappa, mu, rpm, tuning, weights, st.target_s, fs, revs, st.band, m_design)
        c = design_settling(plant, kappa, mu, rpm, tuned.weights, weights, substeps=m_design)
        data, a = on_plant(c)
        group["tuned"] = {"A": c.A, "B": c.B, "C": c.C, "D": c.D, "K": c.K, "M": c.M, **data, "trials": tuned.trials,
                          "range_plant": plant_range(plant, c, kappa, mu, rpm, scan).group(),
                          "@attrs": {**a, "target_s": st.target_s, "met": tuned.met,
                                     "tuning_settling_s": tuned.settling_s, "design_substeps": m_design,
                                     "trials_columns": "knob (0 R, 1 R_d, 2 W1, 3 W2, 4 W3), value, settling time (s)",
                                     **{f"weight_{k}": getattr(tuned.weights, k)
                                        for k in ("W1", "W2", "W3", "R", "R_d", "q_i")}}}
    group["@attrs"] = attrs
    return {f"settling/{rpm:g}": group}


@_one_blas_thread
def _state_space(K) -> dict:
    """A controller's A, B, C, D as arrays (a result group's datasets)."""
    return {name: np.asarray(getattr(K, name)) for name in "ABCD"}


def robust_tree(case: Case, work: Workpiece | None = None, progress=None) -> dict:
    """/robust/<rpm>/range_<i>: the μ-synthesis controller of each κ range (design/robust.py),
    its μ history, and the κ intervals it stabilises, certified by the κ sweep on the
    design model and on the converged plant, before and after order reduction; beside it
    the LQG controller of design/lqg.py at the same speed."""
    import dataclasses
    import time

    from thinwall_cli.controllers.lqg import Weights, design_lqg, kappa_range, plant_range
    from thinwall_cli.controllers.robust import RobustWeights, certified_interval, dk_iteration, generalized_plant, reduce

    rb, mu = case.robust, case.cutting.overlap
    work = work or build_workpiece(case)
    plant = plant_variant(work, "passive_arm", arm_of(case), tool_of(case))
    rpm, m = rb.speed, rb.check_substeps
    scan = KappaScan(rb.kappa.max, rb.kappa.min, rb.kappa.scan_points, rb.kappa.rtol)
    group = {"@attrs": {"uncontrolled_kappa_crit": uncontrolled_limit(plant, mu, rpm, rb.kappa)}}
    if progress:
        progress("uncontrolled", group["@attrs"]["uncontrolled_kappa_crit"])

    def design(i, lo, hi, substeps):
        t0 = time.perf_counter()
        gp = generalized_plant(plant, rpm, lo, hi, mu, RobustWeights(**rb.weights.model_dump()), substeps)
        plant_red = reduce(gp.P, 1e-9)
        dk = dk_iteration(dataclasses.replace(gp, P=plant_red.G), rb.iterations,
                          progress=(lambda it, n, g, v: progress("iteration", i, it, n, g, v)) if progress else None)
        return gp, plant_red, dk, time.perf_counter() - t0

    for i, (lo, hi) in enumerate(rb.ranges):
        gp, plant_red, dk, design_time = design(i, lo, hi, rb.design_substeps)
        ctrl_red = reduce(dk.K, rb.reduce_tol)
        ds = rb.design_substeps
        iv = {"plant": certified_interval(plant, rpm, dk.K, gp.kappa0, scan, mu, "exact"),
              "reduced_plant": certified_interval(plant, rpm, ctrl_red.G, gp.kappa0, scan, mu, "exact")} \
            if rb.exact_plant else {}
        iv |= {"design": certified_interval(plant, rpm, dk.K, gp.kappa0, scan, mu, design_substeps=ds),
              "converged": certified_interval(plant, rpm, dk.K, gp.kappa0, scan, mu, m),
              "converged_half": certified_interval(plant, rpm, dk.K, gp.kappa0, scan, mu, m // 2),
              "reduced_design": certified_interval(plant, rpm, ctrl_red.G, gp.kappa0, scan, mu, design_substeps=ds),
              "reduced_converged": certified_interval(plant, rpm, ctrl_red.G, gp.kappa0, scan, mu, m)}
        K = dk.K
        edges = [(iv["converged"].low, iv["converged_half"].low), (iv["converged"].high, iv["converged_half"].high)]
        err = max((abs(a - b) / 3 / a for a, b in edges if np.isfinite(a) and np.isfinite(b) and a > 0), default=np.nan)
        g = {**_state_space(K),
             "reduced": {**_state_space(ctrl_red.G),
                         "@attrs": {"states": ctrl_red.states_after, "hankel_tol": rb.reduce_tol,
                                    "response_error": ctrl_red.response_error}},
             "mu": np.array(dk.mu), "gamma": np.array(dk.gamma), "scales_T": dk.T,
             **{f"interval_{name}": r.group(covers_range=r.covers(lo, hi)) for name, r in iv.items()},
             "@attrs": {"kappa_low": lo, "kappa_high": hi, "kappa0": gp.kappa0, "radius": gp.radius, "dt": K.dt,
                        "design_time_s": design_time, "mu_final": float(min(dk.mu)), "mu_rs_complex": dk.mu_rs,
                        "mu_rs_real": dk.mu_real_rs, "controller_states": K.nstates,
                        "plant_states": gp.P.nstates, "plant_minimal_states": plant_red.states_minimal,
                        "plant_reduced_states": plant_red.states_after,
                        "plant_reduction_error": plant_red.response_error,
                        "plant_removed_stable": plant_red.removed_stable,
                        "output_scale_m": gp.output_scale, "check_substeps": m, "iterations": rb.iterations,
                        "converged_error_estimate": err, "design_substeps": ds, "uncertainty_channels": gp.nd,
                        **{f"weight_{k}": v for k, v in rb.weights.model_dump().items()}}}
        group[f"range_{i}"] = g
        if progress:
            progress("range", i, iv, design_time, dk, ctrl_red, err)
        if rb.published and rb.design_substeps != 1:  # the k = 18 design beside it (fig 5.9 side by side)
            gp1, _, dk1, t1 = design(f"{i}, as published", lo, hi, 1)
            pub = {"plant": certified_interval(plant, rpm, dk1.K, gp1.kappa0, scan, mu, "exact"),
                   "design": certified_interval(plant, rpm, dk1.K, gp1.kappa0, scan, mu, design_substeps=1)}
            g["published"] = {**_state_space(dk1.K), "mu": np.array(dk1.mu),
                              **{f"interval_{name}": r.group(covers_range=r.covers(lo, hi)) for name, r in pub.items()},
                              "@attrs": {"design_substeps": 1, "design_time_s": t1, "mu_final": float(min(dk1.mu)),
                                         "controller_states": dk1.K.nstates, "kappa0": gp1.kappa0, "dt": dk1.K.dt}}
            if progress:
                progress("published", i, pub, t1, dk1)
    target = rb.lqg_target or (case.design.target_kappa if case.design else None)
    if target:
        weights = Weights(**case.design.weights.model_dump()) if case.design else Weights()
        t0 = time.perf_counter()
        ctrl = design_lqg(plant, target, mu, rpm, weights)
        design_time = time.perf_counter() - t0
        r0 = plant_range(plant, ctrl, target, mu, rpm, scan) if rb.exact_plant else None
        r1 = kappa_range(plant, ctrl, target, mu, rpm, scan)
        r2 = kappa_range(plant, ctrl, target, mu, rpm, scan, m)
        group["lqg"] = {"A": ctrl.A, "B": ctrl.B, "C": ctrl.C, "D": ctrl.D,
                        **({"interval_plant": r0.group(covers_range=r0.covers(target, target))} if r0 else {}),
                        "interval_design": r1.group(covers_range=r1.covers(target, target)),
                        "interval_converged": r2.group(covers_range=r2.covers(target, target)),
                        "@attrs": {"target_kappa": target, "controller_states": ctrl.states, "design_time_s": design_time}}
        if progress:
            progress("lqg", target, r0, r1, r2, ctrl.states, design_time)
    return {f"robust/{rpm:g}": group}
