"""`thinwall plot`: the figures of a result file, drawn from the file alone."""
from __future__ import annotations

from pathlib import Path

import click

from thinwall_cli.cli.common import (
    input_errors,
    write_plots,
)


@click.command()
@click.argument("result", type=click.Path(exists=True, dir_okay=False))
@click.option("--out", type=click.Path(file_okay=False), help="Directory for the PNGs (default: beside the result).")
@input_errors
def plot(result, out):
    """Re-draw every figure a result file has data for (reads HDF5, never recomputes).

    Example: thinwall plot results/table_3_2/table_3_2.h5
    """
    paths = write_plots(Path(result), Path(out) if out else None)
    if not paths:
        click.echo(f"{result}: nothing to plot", err=True)
    for p in paths:
        click.echo(f"wrote {p}")
