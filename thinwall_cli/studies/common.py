"""What the controller studies share: the uncontrolled limit they compare with, BLAS on
one thread for a sequential design, and the warning when the sampled check plant cannot
resolve the part."""
from __future__ import annotations

import contextlib
import functools

from thinwall_cli.case import Case
from thinwall_cli.methods.boundary import (
    KappaScan,
    steps_for,
)
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.part.build import (
    Workpiece,
)
from thinwall_cli.plant.adapters import (
    arm_of,
    plant_variant,
    tool_of,
)


def check_plant_warnings(case: Case, work: Workpiece) -> list[str]:
    """Warn, before a controller study, when the sampled check plant (``check_substeps``
    sub-steps per element pass, the "converged plant") gives fewer than 2 steps per period
    of the plant's fastest mode at the study's slowest speed: its ranges are then far from
    the plant's, on either side (on the aluminium tube, modes 2.2-7.5 kHz, an LQG at
    1000 rpm is stable to infinity on m = 4 and loses stability at 7.3e5 N/m on the exact
    closed loop: bench/controllers.py --case alu_tube)."""
    out = []
    studies = []
    if case.design is not None and not case.design.limit:
        studies.append(("design", case.design.check_substeps, min(case.design.speeds), case.design.exact_plant))
    if case.robust is not None:
        studies.append(("robust", case.robust.check_substeps, case.robust.speed, case.robust.exact_plant))
    if not studies:
        return out
    plant = plant_variant(work, "passive_arm", arm_of(case), tool_of(case))
    for name, m, rpm, exact in studies:
        need = steps_for(plant.fastest_rate(), 60.0 / rpm, plant.positions)
        if m < need:
            out.append(f"{name}.check_substeps: {m} sub-steps per element pass resolve the plant's fastest mode "
                       f"({plant.fastest_rate():.0f} rad/s) with fewer than 2 steps per period at {rpm:g} rpm (needs "
                       f">= {need}); the ranges on the 'converged plant' are not converged there"
                       + (f"; the exact closed loop ({'range_plant' if name == 'design' else 'interval_plant'}) is "
                          "the plant's answer" if exact else "; set exact_plant: true for the plant's answer"))
    return out


def scan_of(kappa, crossings: str = "edges") -> KappaScan:
    """The search settings of a case's κ grid section (``max``, ``min``, ``scan_points``,
    ``rtol`` in N/m)."""
    return KappaScan(kappa.max, kappa.min, kappa.scan_points, kappa.rtol, crossings=crossings)


def uncontrolled_limit(plant, overlap: float, rpm: float, kappa) -> float:
    """κ_crit of ``plant`` without control at ``rpm`` (N/m): the exact Floquet method's
    certified first loss of stability over the section's κ range (``kappa``: its ``max``,
    ``min``, ``scan_points``, ``rtol``); inf when stable up to ``max``, NaN when not
    certified. What a controller's range is to be compared with."""
    from thinwall_cli.methods.boundary import speed_result

    scan = scan_of(kappa, crossings="first")
    r = speed_result(Exact(plant, overlap), rpm, scan)
    return float(r.kappa_crit) if r.certified else float("nan")


@contextlib.contextmanager
def blas_on_one_thread():
    """BLAS on one thread, for a study's controllers and ranges to be the same whatever thread
    count the machine's BLAS would pick (threaded BLAS changes a D-K controller in its last
    digits and, through the iteration, its edges by up to 8.7e-4; the matrices are at most a
    few hundred wide, so threads gain little). Every BLAS library the studies use is loaded
    first: python-control loads slycot's own OpenBLAS, which a limit set before its import
    would not cover."""
    import control  # noqa: F401  (loads slycot and its BLAS)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        yield


def one_blas_thread(study):
    """``study`` run under `blas_on_one_thread`."""
    @functools.wraps(study)
    def pinned(*args, **kwargs):
        with blas_on_one_thread():
            return study(*args, **kwargs)
    return pinned
