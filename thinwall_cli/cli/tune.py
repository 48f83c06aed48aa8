"""`thinwall tune`: the output-derivative LQR and Kalman tuning sweeps (ch. 6, 7) and their metrics."""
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
    run_stages,
)
from thinwall_cli.part.files import load_case


def stage_tune(loaded: LoadedCase, path: Path, options: dict) -> None:
    from thinwall_cli.results.store import write_result
    from thinwall_cli.studies.tune import tune_tree

    tree = tune_tree(loaded.case.tune)
    write_result(path, tree, loaded.text, str(loaded.path))
    for key, group in tree.items():
        if "/sweeps/" in key or "/estimator_sweeps/" in key:
            metrics = [m for m in ("overshoot", "rise_time", "settling_time", "ripple", "peak", "max_slope") if m in group]
            click.echo(f"{key.rsplit('/', 1)[1]} ({group['@attrs']['parameter']}):")
            click.echo("  " + f"{'value':>10} " + " ".join(f"{m:>13}" for m in metrics))
            for i, v in enumerate(group["values"]):
                click.echo("  " + f"{v:10.3g} " + " ".join(f"{group[m][i]:13.4g}" for m in metrics))


TUNE = Stage("tune", lambda c: c.tune is not None, stage_tune, "a tune section (model, weights)")


@click.command()
@CASE
@OUT
@PLOTS
@input_errors
def tune(case, out, plots):
    """Output-derivative LQR and Kalman tuning (ch. 6, 7) for the model in the case's tune section.

    Designs the base regulator, runs every sweep (step responses with overshoot, rise time,
    settling time and ripple) and every estimator sweep (estimation-error impulse responses),
    and writes /tune to the result file.

    Example: thinwall tune configs/paper/fig_7_3.yaml
    """
    run_stages(load_case(case), [TUNE], out, plots)
