"""The robust study (``robust`` section): μ-synthesis per κ range at one speed, the
intervals each controller stabilises, and the LQG beside it (/robust/<rpm>)."""
from __future__ import annotations

import numpy as np

from thinwall_cli.case import Case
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
from thinwall_cli.studies.events import (
    DkIteration,
    RobustLqgDone,
    RobustPublishedDone,
    RobustRangeDone,
    RobustUncontrolled,
)


@one_blas_thread
def robust_tree(case: Case, work: Workpiece | None = None, progress=None) -> dict:
    """/robust/<rpm>/range_<i>: the μ-synthesis controller of each κ range (controllers/robust.py),
    its μ history, and the κ intervals it stabilises, certified by the κ sweep on the
    design model and on the converged plant, before and after order reduction; beside it
    the LQG controller of controllers/lqg.py at the same speed."""
    import dataclasses
    import time

    from thinwall_cli.controllers.lqg import (
        Weights,
        design_lqg,
        kappa_range,
        plant_range,
    )
    from thinwall_cli.controllers.robust import (
        RobustWeights,
        certified_interval,
        dk_iteration,
        generalized_plant,
        reduce,
    )

    rb, mu = case.robust, case.cutting.overlap
    work = work or build_workpiece(case)
    plant = plant_variant(work, "passive_arm", arm_of(case), tool_of(case))
    rpm, m = rb.speed, rb.check_substeps
    scan = scan_of(rb.kappa)
    group = {"@attrs": {"uncontrolled_kappa_crit": uncontrolled_limit(plant, mu, rpm, rb.kappa)}}
    if progress:
        progress(RobustUncontrolled(group["@attrs"]["uncontrolled_kappa_crit"]))

    def design(i, lo, hi, substeps):
        t0 = time.perf_counter()
        gp = generalized_plant(plant, rpm, lo, hi, mu, RobustWeights(**rb.weights.model_dump()), substeps)
        plant_red = reduce(gp.P, 1e-9)
        dk = dk_iteration(dataclasses.replace(gp, P=plant_red.G), rb.iterations,
                          progress=(lambda it, n, g, v: progress(DkIteration(i, it, n, g, v))) if progress else None)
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
        g = {**controller_datasets(K, gains=False),
             "reduced": {**controller_datasets(ctrl_red.G, gains=False),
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
            progress(RobustRangeDone(i, iv, design_time, dk, ctrl_red, err))
        if rb.published and rb.design_substeps != 1:  # the k = 18 design beside it (fig 5.9 side by side)
            gp1, _, dk1, t1 = design(f"{i}, as published", lo, hi, 1)
            pub = {"plant": certified_interval(plant, rpm, dk1.K, gp1.kappa0, scan, mu, "exact"),
                   "design": certified_interval(plant, rpm, dk1.K, gp1.kappa0, scan, mu, design_substeps=1)}
            g["published"] = {**controller_datasets(dk1.K, gains=False), "mu": np.array(dk1.mu),
                              **{f"interval_{name}": r.group(covers_range=r.covers(lo, hi)) for name, r in pub.items()},
                              "@attrs": {"design_substeps": 1, "design_time_s": t1, "mu_final": float(min(dk1.mu)),
                                         "controller_states": dk1.K.nstates, "kappa0": gp1.kappa0, "dt": dk1.K.dt}}
            if progress:
                progress(RobustPublishedDone(i, pub, t1, dk1))
    target = rb.lqg_target or (case.design.target_kappa if case.design else None)
    if target:
        weights = Weights(**case.design.weights.model_dump()) if case.design else Weights()
        t0 = time.perf_counter()
        ctrl = design_lqg(plant, target, mu, rpm, weights)
        design_time = time.perf_counter() - t0
        r0 = plant_range(plant, ctrl, target, mu, rpm, scan) if rb.exact_plant else None
        r1 = kappa_range(plant, ctrl, target, mu, rpm, scan)
        r2 = kappa_range(plant, ctrl, target, mu, rpm, scan, m)
        group["lqg"] = {**controller_datasets(ctrl, gains=False),
                        **({"interval_plant": r0.group(covers_range=r0.covers(target, target))} if r0 else {}),
                        "interval_design": r1.group(covers_range=r1.covers(target, target)),
                        "interval_converged": r2.group(covers_range=r2.covers(target, target)),
                        "@attrs": {"target_kappa": target, "controller_states": ctrl.states, "design_time_s": design_time}}
        if progress:
            progress(RobustLqgDone(target, r0, r1, r2, ctrl.states, design_time))
    return {f"robust/{rpm:g}": group}
