"""thinwall: chatter prediction and active control for machining thin-walled parts.

The command line (`thinwall`, cli/) is the main interface. For scripts, this package offers
a small façade (loaded on first use):

>>> import thinwall_cli as tw
>>> loaded = tw.load_case("configs/paper/fig_4_1.yaml")      # doctest: +SKIP
>>> work = tw.build_part(loaded.case)                        # the part's modes at the contacts
>>> plant = tw.build_plant(loaded.case, work, "passive_arm")  # the periodic delayed plant (2.18)
>>> b = tw.boundary_at_speed(tw.Exact(plant), 1500.0, tw.kappa_scan(loaded.case))
>>> b.kappa_crit, b.chatter_hz                                # N/m, Hz

docs/architecture.md lists the layers and the one home of each concept.
"""
from __future__ import annotations

from importlib import import_module
from importlib.metadata import version

__version__ = version("thinwall")

# façade name -> (module, attribute)
_FACADE = {
    "load_case": ("thinwall_cli.part.files", "load_case"),
    "parse_case": ("thinwall_cli.part.files", "parse_case"),
    "build_part": ("thinwall_cli.part.build", "build_workpiece"),
    "build_plant": ("thinwall_cli.plant.adapters", "case_plant"),
    "kappa_scan": ("thinwall_cli.studies.lobes", "kappa_scan"),
    "Exact": ("thinwall_cli.methods.exact.search", "Exact"),
    "KappaScan": ("thinwall_cli.methods.search", "KappaScan"),
    "boundary_at_speed": ("thinwall_cli.methods.boundary", "boundary_at_speed"),
}

__all__ = ["__version__", *_FACADE]


def __getattr__(name: str):
    try:
        module, attribute = _FACADE[name]
    except KeyError:
        raise AttributeError(f"module 'thinwall_cli' has no attribute {name!r}") from None
    return getattr(import_module(module), attribute)
