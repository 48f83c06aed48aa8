"""`thinwall pbh`: the stabilisability map of the lifted passive-arm model."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from thinwall_cli.case import LoadedCase
from thinwall_cli.cli.common import (
    CASE,
    OUT,
    PLOTS,
    QUIET,
    Progress,
    Stage,
    input_errors,
    run_stages,
)
from thinwall_cli.part.files import load_case


def stage_pbh(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.results.store import write_result
    from thinwall_cli.studies.pbh import pbh_tree

    tree = pbh_tree(loaded.case, progress=Progress(options.get("quiet", False), stage="pbh"))
    write_result(path, tree, loaded.text, str(loaded.path))
    t = tree["pbh/passive_arm"]
    st, a = t["status"], t["@attrs"]
    finite = t["margin"][np.isfinite(t["margin"])]
    click.echo(f"pbh passive_arm: {st.shape[0]} speeds x {st.shape[1]} kappa, k = {a['k']}: {int(np.sum(st == 0))} stable, "
               f"{int(np.sum(st == 1))} stabilisable, {int(np.sum(st == 2))} NOT stabilisable"
               + (f"; smallest PBH measure {finite.min():.2e} (tolerance {a['tolerance']:g})" if finite.size else ""))
    click.echo(f"  lifted model: {a['literal_states']} states literal (3.5), {a['reduced_states']} reduced, "
               f"{int(t['minimal_states'].min())}-{int(t['minimal_states'].max())} minimal "
               f"(frequency response within {t['response_error'].max():.1e}); inputs in {a['force_scale_N']:g} N, "
               f"outputs in {a['output_scale_m']:.3g} m")


PBH = Stage("pbh", lambda c: c.pbh is not None, stage_pbh, "a pbh section (speed and kappa grids)")


@click.command()
@CASE
@OUT
@PLOTS
@QUIET
@input_errors
def pbh(case, out, plots, quiet):
    """Stabilisability (PBH, ch. 4.1) of the lifted passive-arm model through the actuator
    over the speed x kappa grid of the case's pbh section: stable / stabilisable / not,
    the PBH measure, and the lifted model's realisation sizes; writes /pbh and a PNG map.

    Example: thinwall pbh configs/paper/fig_4_2.yaml
    """
    run_stages(load_case(case), [PBH], out, plots, quiet=quiet)
