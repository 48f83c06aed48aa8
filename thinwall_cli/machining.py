"""The machining stage: case → plant variants → stability evaluators (pure)."""
from __future__ import annotations

import numpy as np

from .case import Case
from .plant.arm import ArmParameters
from .plant.periodic import PeriodicPlant, sdof_plant, tube_plant
from .stability.lobes import Isolated, KappaScan, SdofExact, SemiDiscretized
from .stability.sdof import Sdof, closed_form_lobes, nyquist_curve, nyquist_kappa
from .workpiece import Workpiece, build_workpiece


def arm_of(case: Case) -> ArmParameters | None:
    a = case.arm
    if a is None:
        return None
    return ArmParameters(a.m2, a.m3, a.K2, a.K3, a.K4, a.C2, a.C3, a.C4, a.precompression)


def plant_variant(work: Workpiece, variant: str, arm: ArmParameters | None) -> PeriodicPlant:
    """``no_arm`` or ``passive_arm`` (arm attached, F_a = 0) from the kept modes."""
    km = work.kept_modes
    tool = np.array([c.tool_row() @ km.phi for c in work.contacts])
    arm_rows = np.array([c.arm_row() @ km.phi for c in work.contacts])
    return tube_plant(km, tool, arm_rows, arm if variant == "passive_arm" else None)


def kappa_scan(case: Case) -> KappaScan:
    k = case.lobes.kappa
    return KappaScan(k.max, k.min, k.scan_points, k.rtol)


def speeds(case: Case) -> np.ndarray:
    s = case.lobes.speed
    return np.linspace(s.start, s.stop, s.count)


def _substeps(case: Case) -> int:
    return 0 if case.sdm.substeps == "auto" else int(case.sdm.substeps)


def lobe_models(case: Case, work: Workpiece | None = None) -> dict[str, object]:
    """Evaluator per result variant name (the `/lobes/<variant>` tables of the case)."""
    mu = case.cutting.overlap
    wa, wb = case.sdm.weights
    models = {}
    if case.sdof is not None:
        sd = case.sdof
        ref = Sdof(sd.mass, sd.stiffness, sd.damping_ratio)
        if mu == 1.0:
            models["sdof_exact"] = SdofExact(ref, "closed_form")
        models["sdof_nyquist"] = SdofExact(ref, "nyquist", mu)
        plant = sdof_plant(sd.mass, sd.stiffness, sd.damping_ratio)
        for k in sd.steps:
            # the 1-DOF plant has two identical segments: k steps = k/2 sub-steps each
            models[f"sdof_sdm_k{k}"] = SemiDiscretized(plant, mu, max(k // 2, 1), weights=(wa, wb))
            models[f"sdof_isolated_k{k}"] = Isolated(plant, mu, max(k // 2, 1))
        return models
    work = work or build_workpiece(case)
    arm = arm_of(case)
    omega_max = float(np.max(work.kept_modes.omega))
    m = _substeps(case)
    for variant in case.lobes.variants:
        plant = plant_variant(work, variant, arm)
        for method in case.lobes.methods:
            if method == "sdm":
                models[variant] = SemiDiscretized(plant, mu, m, omega_max, case.sdm.steps_per_mode_period,
                                                  (wa, wb))
            else:
                models[f"{variant}_isolated"] = Isolated(plant, mu, m, omega_max,
                                                         case.sdm.steps_per_mode_period)
    return models


def sdof_reference_tree(case: Case, lobes: int = 8, points: int = 400) -> dict:
    """/sdof: the Nyquist curve at ``sdof.nyquist_rpm`` (fig 5.5) and the individual
    closed-form lobes j = 0 … lobes−1 (fig 5.6)."""
    sd = case.sdof
    ref = Sdof(sd.mass, sd.stiffness, sd.damping_ratio)
    T = 60.0 / sd.nyquist_rpm
    w = np.linspace(1e-3, 4.0, 20000) * ref.omega_n
    L = nyquist_curve(ref, T, case.cutting.overlap, w)
    tree = {"nyquist": {"omega": w, "real": L.real, "imag": L.imag,
                        "kappa_crit": np.array(nyquist_kappa(ref, T, case.cutting.overlap)),
                        "@attrs": {"speed_rpm": sd.nyquist_rpm}},
            "@attrs": {"mass": sd.mass, "stiffness": sd.stiffness, "damping_ratio": sd.damping_ratio,
                       "minimum_kappa": ref.minimum_kappa()}}
    wl = ref.omega_n * (1 + np.geomspace(1e-4, 3.0, points))
    for j in range(lobes):
        rpm, kappa = closed_form_lobes(ref, j, wl)
        tree[f"lobe_{j}"] = {"speed_rpm": rpm, "kappa": kappa}
    return tree
