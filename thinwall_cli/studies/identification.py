"""The spread a tap test's noise leaves on its lobes (``checks.identification_samples``).

An identification from noisy FRFs is one draw: the same tap test measured again would give
other poles and shapes. A parametric bootstrap redraws it (`part.frf.resampled`: the
identified model's FRFs in the band, each line times (1 + e n) with e that FRF's relative
misfit and n complex Gaussian, seeded 0, 1, …), identifies each sample as the tap test was,
and searches each sample's part at the table's reported absolute limit: κ_crit at 5 speeds
over Ω_min (1 ± 2δ), δ the largest relative frequency change of the sample's kept modes
(the minimum moves with them; δ in [0.1 %, 10 %]), the lowest of those. Stored per exact
table: the band (lowest and highest over the samples) and the conservative value, the lower
of the reported limit and the band's. It covers the noise only, not a bias of the model: a
mode the references cannot see is missing from every sample (`part.frf.unseen_partners`
warns about those). Measured on the steel tube of configs/examples/steel_tube.yaml
(bench/taptest.py, 2 % noise, 8 seeds): the band is at most 0.15 % wide and its lower end at
or below the FE part's κ_crit at 40 of 40 points.
"""
from __future__ import annotations

import numpy as np

from thinwall_cli.case import Case
from thinwall_cli.methods.boundary import KappaScan
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.part.build import Workpiece, build_workpiece
from thinwall_cli.part.frf import FrfFileError, identify, resampled
from thinwall_cli.plant.adapters import arm_of, plant_variant, process_damping_of, tool_of
from thinwall_cli.results.queries import reported_limit
from thinwall_cli.results.store import ATTRS
from thinwall_cli.studies.convergence import lowest_near


def sample_parts(case: Case, samples: int) -> list[Workpiece]:
    """The case's tap test identified again from ``samples`` bootstrap resamples (module
    docstring); a sample that does not give the case's modes is left out."""
    work = build_workpiece(case)
    ident, wp = work.identification, case.workpiece
    compute = work.part.n_modes
    out = []
    for seed in range(samples):
        try:
            again = identify(resampled(ident, seed), wp.band, work.part.positions, wp.max_order)
        except FrfFileError:
            continue
        if again.part.n_modes >= compute:
            out.append(Workpiece(again.part.truncate(compute), work.keep))
    return out


def identification_band(case: Case, tables: dict[str, dict], scan: KappaScan) -> dict[str, dict]:
    """Per exact table of a tap-test case, ``identification_band_kappa`` (low, high),
    ``identification_conservative_kappa`` and ``identification_samples`` (the samples used)."""
    n = case.checks.identification_samples
    todo = {v: reported_limit(t, positive=True) for v, t in tables.items()
            if t.get(ATTRS, {}).get("method") == "exact" and v in ("no_arm", "passive_arm")}
    todo = {v: m for v, m in todo.items() if m is not None}
    if case.workpiece.source != "frf" or not n or not todo:
        return {}
    base = build_workpiece(case)
    parts = sample_parts(case, n)
    if not parts:
        return {}
    keep = case.modes.keep
    out = {}
    for v, (rpm, kappa) in todo.items():
        lows = []
        for work in parts:
            delta = float(np.max(np.abs(np.sqrt(work.part.omega2[:keep] / base.part.omega2[:keep]) - 1)))
            plant = plant_variant(work, v, arm_of(case), tool_of(case), process_damping_of(case, work))
            lowest = lowest_near(Exact(plant, case.cutting.overlap), rpm, delta, tables[v]["speed_rpm"], scan, 5)
            if lowest is not None:
                lows.append(lowest[0])
        if lows:
            out[v] = {"identification_band_kappa": np.array([min(lows), max(lows)]),
                      "identification_conservative_kappa": min(kappa, min(lows)),
                      "identification_samples": len(lows)}
    return out
