"""`thinwall robust`: μ-synthesis controllers per κ range and their certified intervals."""
from __future__ import annotations

from pathlib import Path

import click

from thinwall_cli.case import LoadedCase
from thinwall_cli.cli.common import (
    CASE,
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
from thinwall_cli.studies.events import (
    DkIteration,
    RobustLqgDone,
    RobustPublishedDone,
    RobustRangeDone,
    RobustUncontrolled,
)


def stage_robust(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.part.build import build_workpiece
    from thinwall_cli.results.store import write_result
    from thinwall_cli.studies.common import check_plant_warnings
    from thinwall_cli.studies.robust import robust_tree

    rb = loaded.case.robust

    def show(r):
        return range_text(r, "the range's centre", "the centre")

    def report(e):
        if isinstance(e, RobustUncontrolled):
            click.echo(f"robust {rb.speed:g} rpm: without control (passive arm, exact) {limit_text(e.kappa)}")
        elif isinstance(e, DkIteration):
            click.echo(f"  range {e.range_index}: D-K iteration {e.iteration}/{e.iterations}: gamma {e.gamma:.4g}, "
                       f"mu upper bound {e.mu:.4g}")
        elif isinstance(e, RobustRangeDone):
            i, iv, seconds, dk, red, err = e.index, e.intervals, e.seconds, e.dk, e.reduced, e.error
            lo, hi = rb.ranges[i]
            click.echo(f"robust {rb.speed:g} rpm, range [{lo:g}, {hi:g}] N/m: designed in {seconds:.1f} s, "
                       f"{dk.K.nstates} states (reduced {red.states_after}); mu {min(dk.mu):.4g} "
                       f"(uncertainty channel alone: complex {dk.mu_rs:.4g}, real {dk.mu_real_rs:.4g})")
            for name, label in (("plant", "plant (exact closed loop)"),
                                ("converged", f"converged plant (m = {rb.check_substeps}, edges within an estimated "
                                              f"{100 * err:.2g} %: Richardson on m/2 and m)"),
                                ("design", f"design model (kappa-isolated, {rb.design_substeps} step(s) per pass)"),
                                ("reduced_plant", "reduced controller, plant (exact closed loop)"),
                                ("reduced_converged", "reduced controller, converged plant"),
                                ("reduced_design", "reduced controller, design model")):
                if name not in iv:
                    continue
                r = iv[name]
                click.echo(f"  {label}: stable for {show(r)} N/m: "
                           f"{'covers' if r.covers(lo, hi) else 'does NOT cover'} the range")
        elif isinstance(e, RobustPublishedDone):
            i, iv, seconds, dk = e.index, e.intervals, e.seconds, e.dk
            lo, hi = rb.ranges[i]
            click.echo(f"  as published (design model 1 step per pass, k = 18), designed in {seconds:.1f} s, "
                       f"{dk.K.nstates} states, mu {min(dk.mu):.4g}:")
            for name, label in (("plant", "plant (exact closed loop)"), ("design", "its design model")):
                r = iv[name]
                click.echo(f"    {label}: stable for {show(r)} N/m: "
                           f"{'covers' if r.covers(lo, hi) else 'does NOT cover'} the range")
        elif isinstance(e, RobustLqgDone):
            target, r0, r1, r2, states, seconds = e.target, e.plant, e.design, e.converged, e.states, e.seconds
            click.echo(f"LQG for {target:g} N/m at {rb.speed:g} rpm ({states} states, designed in {seconds:.2f} s): "
                       + (f"plant (exact closed loop) {show(r0)}, " if r0 else "")
                       + f"converged plant {show(r2)}, design model {show(r1)} N/m")

    click.echo(f"robust: mu-synthesis at {rb.speed:g} rpm for {len(rb.ranges)} kappa range(s)")
    work = build_workpiece(loaded.case)
    warn(check_plant_warnings(loaded.case, work))
    tree = robust_tree(loaded.case, work, progress=report)
    write_result(path, tree, loaded.text, str(loaded.path))


ROBUST = Stage("robust", lambda c: c.robust is not None, stage_robust, "a robust section (speed, ranges)")


@click.command()
@CASE
@OUT
@PLOTS
@input_errors
def robust(case, out, plots):
    """Robust controllers (ch. 5) for the case's robust section: per kappa range a
    mu-synthesis (D-K iteration) on the kappa-isolated lifted model, the kappa interval
    each stabilises, certified by the kappa sweep on the design model and on the converged
    plant, before and after order reduction, beside the LQG controller; writes
    /robust/<rpm> and the lobe figure gains the ranges.

    Example: thinwall robust configs/paper/fig_5_9.yaml
    """
    run_stages(load_case(case), [ROBUST], out, plots)
