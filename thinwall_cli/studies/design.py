"""The design study (``design`` section): the LQG controller of each design speed and
its κ ranges (/design/<rpm>, /lobes/controlled), and the fast-settling controller of
ch. 4.3 (/settling/<rpm>)."""
from __future__ import annotations

import numpy as np

from thinwall_cli.case import Case
from thinwall_cli.methods.boundary import (
    KappaScan,
)
from thinwall_cli.part.build import (
    Workpiece,
    build_workpiece,
)
from thinwall_cli.plant.adapters import (
    arm_of,
    plant_variant,
    tool_of,
)
from thinwall_cli.results.layout import controller_datasets
from thinwall_cli.studies.common import (
    one_blas_thread,
    scan_of,
    uncontrolled_limit,
)
from thinwall_cli.studies.events import DesignDone, DesignStarted


@one_blas_thread
def design_tree(case: Case, work: Workpiece | None = None, progress=None) -> dict:
    """/design/<rpm>: the LQG controller of each design speed and its κ ranges (controllers/lqg.py),
    and /lobes/controlled: the ranges per speed, for the lobe figure."""
    import dataclasses
    import time

    from thinwall_cli.controllers.lqg import (
        Weights,
        cut_surface,
        design_lqg,
        kappa_range,
        plant_range,
        resolved_design,
    )

    d = case.design
    work = work or build_workpiece(case)
    arm, mu = arm_of(case), case.cutting.overlap
    plant = plant_variant(work, "passive_arm", arm, tool_of(case))
    check = plant_variant(dataclasses.replace(work, keep=d.check_modes or work.part.n_modes), "passive_arm", arm, tool_of(case))
    scan = scan_of(d.kappa)
    tree, rows = {}, []
    for i, rpm in enumerate(d.speeds):
        free = uncontrolled_limit(plant, mu, rpm, d.kappa)
        if progress:
            progress(DesignStarted(rpm, i + 1, len(d.speeds), free))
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
        group = {**controller_datasets(ctrl), **surface,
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
            group["resolved"] = resolved_group(res)
            ranges |= {"resolved_plant": res.plant_range, "resolved_design": res.design_range}
        tree[f"design/{rpm:g}"] = group
        rows.append((rpm, ranges, design_time, err, free, res.substeps if d.design_substeps == "auto" else ds))
        if progress:
            progress(DesignDone(rpm, i + 1, len(d.speeds), ranges, design_time, surface, group.get("resolved")))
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


def resolved_group(res) -> dict:
    """/design/<rpm>/resolved: the controller of `controllers.lqg.resolved_design`, its ranges on
    its design model and on the exact closed loop, and the resolutions tried."""
    c = res.controller
    return {**controller_datasets(c),
            "range_plant": res.plant_range.group(), "range_design": res.design_range.group(),
            "trials": res.trials,
            "@attrs": {"design_substeps": res.substeps, "agreed": res.agreed, "tolerance": res.tolerance,
                       "disagreement": res.disagreement,
                       "trials_columns": "substeps, design low, design high, plant low, plant high, disagreement",
                       "dt": c.dt, "design_rho": c.design_rho, "riccati_residual": c.riccati_residual,
                       "force_scale_N": c.model.force_scale, "output_scale_m": c.model.output_scale,
                       "controller_states": c.states}}


def settling_tree(case: Case, plant, scan: KappaScan) -> dict:
    """/settling/<rpm>: the fast-settling controller of ch. 4.3 (controllers.lqg.design_settling),
    its response from rest to F_c0 on the design model and the converged plant, beside the
    integral-action LQG of the design section, and its κ ranges (fig 4.5)."""
    import time

    from thinwall_cli.controllers.lqg import (
        SettlingWeights,
        Weights,
        design_lqg,
        design_settling,
        kappa_range,
        plant_range,
        plant_response,
        resolved_design,
        response,
        settling_time,
        tune_settling,
    )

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

    group = {"time_s": time_s, **controller_datasets(ctrl)}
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
        group["resolved"] = resolved_group(res) | data
        group["resolved"]["@attrs"] |= a
    if st.target_s is not None:
        tuned = tune_settling(plant, kappa, mu, rpm, tuning, weights, st.target_s, fs, revs, st.band, m_design)
        c = design_settling(plant, kappa, mu, rpm, tuned.weights, weights, substeps=m_design)
        data, a = on_plant(c)
        group["tuned"] = {**controller_datasets(c), **data, "trials": tuned.trials,
                          "range_plant": plant_range(plant, c, kappa, mu, rpm, scan).group(),
                          "@attrs": {**a, "target_s": st.target_s, "met": tuned.met,
                                     "tuning_settling_s": tuned.settling_s, "design_substeps": m_design,
                                     "trials_columns": "knob (0 R, 1 R_d, 2 W1, 3 W2, 4 W3), value, settling time (s)",
                                     **{f"weight_{k}": getattr(tuned.weights, k)
                                        for k in ("W1", "W2", "W3", "R", "R_d", "q_i")}}}
    group["@attrs"] = attrs
    return {f"settling/{rpm:g}": group}
