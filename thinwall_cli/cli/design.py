"""`thinwall design`: LQG controllers per design speed and their κ ranges, or, with
``design.target_kappa: max``, the controlled lobe diagram; their printed summaries."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from thinwall_cli.case import LoadedCase
from thinwall_cli.cli.common import (
    CASE,
    JOBS,
    OUT,
    PLOTS,
    Stage,
    input_errors,
    limit_text,
    range_text,
    run_stages,
    warn,
)
from thinwall_cli.part.files import load_case
from thinwall_cli.results.queries import absolute_limit
from thinwall_cli.studies.events import DesignDone, DesignStarted, LimitDone


def stage_limit(loaded: LoadedCase, path: Path, options: dict) -> None:
    """``design.target_kappa: max``: the controlled lobe diagram (studies.limit.limit_tree)."""
    from thinwall_cli.results.store import write_result
    from thinwall_cli.studies.limit import limit_tree

    d = loaded.case.design
    m0 = d.published_substeps
    names = [f"r = {r:g}" + (f", m = {m}" if d.limit_substeps else "") for r, m in d.limit_curves]

    def report(e: LimitDone):
        rpm, done, total, res = e.rpm, e.done, e.total, e.result

        def curve(name, c):
            if np.isnan(c["kappa"]):
                return f"{name}: no design tried is stable near kappa = 0"
            return (f"{name}: {c['kappa']:.4g} N/m ({c['kappa'] / res['free']:.2f}x, the LQG designed for "
                    f"{c['target']:.4g} N/m, {len(c['tried'])} designs tried)")

        click.echo(f"controlled limit {rpm:g} rpm ({done}/{total}): without control {limit_text(res['free'])}; with "
                   f"the LQG switched on before the cut, stable from 0 on the plant (exact closed loop) up to "
                   + "; ".join(curve(name, c) for name, c in zip(names, res["curves"])), err=True)

    n = len(d.speeds) if d.speeds is not None else loaded.case.lobes.speed.count
    click.echo(f"design: the controlled limit (target_kappa: max) at {n} speeds, LQR control weight r = "
               + ", ".join(f"{r:g}" for r in [d.weights.r, *d.limit_r]) + f" (design model {m0} step(s) per pass)"
               + (f", and r = {d.weights.r:g} on design models of " + ", ".join(map(str, d.limit_substeps))
                  + " steps per pass" if d.limit_substeps else "") + f", bracket {100 * d.limit_rtol:g} %")
    from thinwall_cli.results.store import read_result

    stored = read_result(path) if options.get("resume", True) and path.exists() else None
    tree = limit_tree(loaded.case, progress=report, jobs=options.get("jobs", 1),
                      backend=options.get("backend", "loky"), scheduler=options.get("scheduler"), stored=stored,
                      flush=lambda t: write_result(path, t, loaded.text, str(loaded.path)),
                      note=lambda m: click.echo(m, err=True))
    write_result(path, tree, loaded.text, str(loaded.path))
    t = tree["lobes/controlled_limit"]
    free, rpm = t["uncontrolled_kappa_crit"], t["speed_rpm"]
    i0 = absolute_limit(np.where(np.isfinite(free), free, np.nan))
    click.echo(f"absolute limit without control: {free[i0]:.4g} N/m at {rpm[i0]:g} rpm")
    for j, name in enumerate(names):
        k = t["kappa_limit"][j]
        if np.isnan(k).all():
            click.echo(f"with control ({name}): no target holds at any speed")
            continue
        i1, g = absolute_limit(k), int(np.nanargmax(t["ratio"][j]))
        click.echo(f"with control ({name}): absolute limit {k[i1]:.4g} N/m at {rpm[i1]:g} rpm; control gains "
                   f"most at {rpm[g]:g} rpm ({t['ratio'][j][g]:.2f}x: {free[g]:.4g} -> {k[g]:.4g} N/m)")
    if len(names) > 1:
        e = t["envelope_kappa"]
        ie = absolute_limit(e)
        click.echo(f"envelope over {'; '.join(names)}: absolute limit {e[ie]:.4g} N/m at {rpm[ie]:g} rpm")


def stage_design(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.part.build import build_workpiece
    from thinwall_cli.results.store import write_result
    from thinwall_cli.studies.common import check_plant_warnings
    from thinwall_cli.studies.design import design_tree

    d = loaded.case.design
    def report(e: DesignStarted | DesignDone):
        if isinstance(e, DesignStarted):
            click.echo(f"design {e.rpm:g} rpm ({e.done}/{e.total}): without control (passive arm, exact) "
                       f"{limit_text(e.uncontrolled_kappa)}; designing the LQG and its kappa ranges ...", err=True)
            return
        rpm, done, total, ranges, seconds, surface, resolved = (e.rpm, e.done, e.total, e.ranges, e.seconds,
                                                                 e.surface, e.resolved)

        def show(r):
            return range_text(r, "the target", "the target")

        published = " as published (k = 18)" if d.design_substeps == "auto" else ""
        click.echo(f"design {rpm:g} rpm ({done}/{total}, designed in {seconds:.2f} s):{published} controlled, "
                   "stable for kappa in "
                   + (f"{show(ranges['plant'])} on the plant (exact closed loop; with integral action "
                      f"{show(ranges['plant_integral'])}), " if "plant" in ranges else "")
                   + f"{show(ranges['converged'])} on the converged plant (m = {d.check_substeps}), "
                   f"{show(ranges['modes'])} on the {d.check_modes or loaded.case.modes.compute}-mode plant, "
                   f"{show(ranges['design'])} on the design model"
                   + (f" ({d.published_substeps} steps per pass)" if d.published_substeps > 1 else "") + " N/m")
        if resolved is not None:
            a = resolved["@attrs"]
            why = (f"its design model and the plant agree to {100 * a['disagreement']:.2g} %" if a["agreed"] else
                   f"WARNING: no m of 1, 2, 4, 8 agrees to {100 * a['tolerance']:g} %; the closest, "
                   f"{100 * a['disagreement']:.2g} %")
            click.echo(f"  resolved design (design model {a['design_substeps']} steps per pass; {why}): stable for "
                       f"kappa in {show(ranges['resolved_plant'])} on the plant (exact closed loop), "
                       f"{show(ranges['resolved_design'])} on its design model N/m")

        def offset(key):
            s = surface[key]
            return "no steady cut (unstable)" if np.isnan(s).any() else f"{1e3 * s.min():.3g} to {1e3 * s.max():.3g} mm"
        click.echo(f"  cut surface at the target, F_c0 = {loaded.case.cutting.static_force:g} N: design model "
                   f"{offset('surface_offset_m')}, with integral action {offset('surface_offset_integral_m')}; "
                   f"converged plant {offset('surface_offset_converged_m')}, with integral action "
                   f"{offset('surface_offset_integral_converged_m')}")

    click.echo(f"design: LQG for kappa = {d.target_kappa:g} N/m at {len(d.speeds)} speeds")
    work = build_workpiece(loaded.case)
    warn(check_plant_warnings(loaded.case, work))
    tree = design_tree(loaded.case, work, progress=report)
    write_result(path, tree, loaded.text, str(loaded.path))
    ctl = tree["lobes/controlled"]
    held = [(name, int(np.sum(ctl[f"stable_at_target_{key}"]))) for key, name in
            (("plant", "as published (k = 18)" if d.design_substeps == "auto" else "the design"),
             ("resolved_plant", "resolved")) if f"stable_at_target_{key}" in ctl]
    if held:
        click.echo(f"  holds the target {d.target_kappa:g} N/m on the plant (exact closed loop) at: "
                   + ", ".join(f"{name} {n}/{len(d.speeds)} speeds" for name, n in held))
    a = tree[f"design/{d.speeds[0]:g}"]["@attrs"]
    click.echo(f"  lifted model {a['literal_states']} states literal (3.5), {a['reduced_states']} reduced, "
               f"{a['minimal_states']} minimal; controller {a['controller_states']} states, inputs in "
               f"{a['force_scale_N']:g} N, outputs in {a['output_scale_m']:.3g} m")
    for key in (k for k in tree if k.startswith("settling/")):
        g = tree[key]
        s = g["@attrs"]

        def settle(name):
            v = s[f"settling_time{name}_s"]
            return f"{v:.3g} s" if np.isfinite(v) else f"not within {g['time_s'][-1]:.3g} s"
        click.echo(f"settling (ch. 4.3, cost (4.6)) at {s['speed_rpm']:g} rpm, kappa = {s['kappa']:g} N/m: "
                   f"designed in {s['design_time_s']:.2f} s, slowest closed-loop time constant "
                   f"{s['slowest_time_constant_s']:.3g} s; settles (within {100 * s['band']:g} % of the peak) in "
                   f"{settle('')} on the design model, {settle('_converged')} on the converged plant "
                   f"(m = {s['check_substeps']}); the integral-action LQG: {settle('_lqg_integral')} and "
                   f"{settle('_lqg_integral_converged')}; kappa range "
                   + (f"on the plant (exact closed loop) [{g['range_plant']['low']:.4g}, "
                      f"{g['range_plant']['high']:.4g}], " if "range_plant" in g else "")
                   + "design model "
                   f"[{g['range_design']['low']:.4g}, {g['range_design']['high']:.4g}], converged plant "
                   f"[{g['range_converged']['low']:.4g}, {g['range_converged']['high']:.4g}] N/m")

        def on_plant(name):
            m, change = s[f"plant_substeps{name}"], s[f"plant_response_change{name}"]
            resolved = (f"resolved at m = {m}, {100 * change:.2g} % change" if change < 0.01 else
                        f"NOT resolved: still {100 * change:.2g} % change at m = {m}, "
                        + ("it diverges: unstable on the plant" if np.abs(g[f"sensor{name}_plant_m"][-1]).max()
                           > np.abs(g[f"sensor{name}_plant_m"]).max() * 0.5 else "see the stored response"))
            return f"{settle(name + '_plant')} ({resolved})"
        click.echo(f"  on the plant (the response resolved until it changes < 1 %): settles in {on_plant('')}; "
                   f"the integral-action LQG {on_plant('_lqg_integral')}")
        for sub, what in (("resolved", "resolved settling design"), ("tuned", "tuned to settling.target_s")):
            if sub not in g:
                continue
            a, r = g[sub]["@attrs"], g[sub]["range_plant"]
            v = a["settling_time_plant_s"]
            extra = (f"; target {a['target_s']:g} s {'met' if a['met'] else 'NOT met (the best reached)'}, "
                     + ", ".join(f"{k} {a['weight_' + k]:.3g}" for k in ("R", "R_d", "W1", "W2", "W3"))
                     + f", {len(g[sub]['trials'])} designs tried" if sub == "tuned" else
                     f"; design model and plant agree to {100 * a['disagreement']:.2g} %"
                     + ("" if a["agreed"] else " (no m of 1, 2, 4, 8 agrees to 1 %)"))
            click.echo(f"  {what} (design model {a['design_substeps']} steps per pass{extra}): on the plant "
                       f"settles in {f'{v:.3g} s' if np.isfinite(v) else 'not within ' + format(g['time_s'][-1], '.3g') + ' s'} "
                       f"(m = {a['plant_substeps']}, {100 * a['plant_response_change']:.2g} % change), kappa range "
                       f"[{r['low']:.4g}, {r['high']:.4g}] N/m on the plant")


DESIGN = Stage("design", lambda c: c.design is not None and not c.design.limit, stage_design,
               "a design section (target_kappa, speeds)")


LIMIT = Stage("design", lambda c: c.design is not None and c.design.limit, stage_limit,
              "a design section (target_kappa, speeds)", resumable=True)


@click.command()
@CASE
@OUT
@PLOTS
@JOBS
@input_errors
def design(case, out, plots, jobs):
    """LQG controllers (ch. 4) for the case's design section: per design speed an LQR on a
    Kalman filter for the target kappa on the lifted passive-arm model, and the kappa
    range each keeps stable on the design model, on a plant with more modes and on the
    converged plant (the same 18 samples per revolution); writes /design/<rpm> and
    /lobes/controlled, and the lobe figure gains the controlled ranges.

    With target_kappa: max, the controlled lobe diagram instead: per speed the highest
    target whose LQG holds [0, target] on the exact closed loop (/lobes/controlled_limit,
    /design/limit/<rpm>); its speeds run on --jobs workers.

    Example: thinwall design configs/paper/fig_4_3.yaml
    """
    run_stages(load_case(case), [DESIGN, LIMIT], out, plots, jobs=jobs)
