"""The lobe curve traced between grid speeds (methods/trace.py) against the 1-DOF closed
form (every lobe's minimum is 2kζ(1 + ζ)) and against independent per-speed searches on the
tube: its points, a lobe minimum between two grid speeds 30 rpm apart, and a cusp."""
import csv

import numpy as np
import pytest
import yaml

from thinwall_cli.case import LoadedCase
from thinwall_cli.methods.boundary import KappaScan, speed_result
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.methods.sdof import Sdof, closed_form_boundary
from thinwall_cli.methods.trace import Characteristic, trace_interval
from thinwall_cli.part.files import parse_case
from thinwall_cli.plant.periodic import sdof_plant
from thinwall_cli.results.export import export_csv
from thinwall_cli.results.store import read_result
from thinwall_cli.studies.lobes import run_lobes

from .conftest import CONFIGS
from .test_floquet import fig41  # noqa: F401  (the fig 4.1 plants, a module fixture)

SD = Sdof(1.0, 1e5, 0.02)
SCAN = KappaScan(6e5, 1e2, 40, 1e-6, crossings="first")


def traced(model, rpm_a, rpm_b, scan=SCAN):
    start = speed_result(model, rpm_a, scan)
    return trace_interval(Characteristic.of(model.plant, model.overlap), rpm_a, rpm_b,
                          (start.kappa_crit, start.theta_crit), scan)


def test_sdof_trace_is_the_closed_form_and_its_minima_are_2k_zeta_1_plus_zeta():
    model = Exact(sdof_plant(SD.mass, SD.stiffness, SD.damping_ratio), 1.0)
    tr = traced(model, 500.0, 900.0, KappaScan(1e6, 1e2, 40, 1e-6, crossings="first"))
    assert tr.rpm[-1] == pytest.approx(900.0, rel=1e-12) and all(tr.certified)
    for r, k in zip(tr.rpm, tr.kappa):
        assert k == pytest.approx(closed_form_boundary(SD, 60.0 / r)[0], rel=1e-8), r
    floor = 2 * SD.stiffness * SD.damping_ratio * (1 + SD.damping_ratio)
    assert len(tr.minima) >= 2
    for r, k, _ in tr.minima:
        assert k == pytest.approx(floor, rel=1e-8), r
    for r, k, *_ in tr.cusps:  # a cusp: the envelope there, and a local maximum of it
        assert k == pytest.approx(closed_form_boundary(SD, 60.0 / r)[0], rel=1e-7)
        for side in (r * (1 - 1e-4), r * (1 + 1e-4)):
            assert closed_form_boundary(SD, 60.0 / side)[0] < k
    assert len(tr.cusps) >= 1


def test_tube_trace_finds_the_minimum_between_grid_speeds(fig41):  # noqa: F811
    """fig 4.1, no arm, 300-330 rpm: the grid sees 2.069e4 and 1.883e4 N/m; the lobe between
    them dips lower, and the traced minimum is what dense independent searches give."""
    model = Exact(fig41["no_arm"], 1.0)
    tr = traced(model, 300.0, 330.0)
    ends = [speed_result(model, r, SCAN).kappa_crit for r in (300.0, 330.0)]
    assert tr.kappa[-1] == pytest.approx(ends[1], rel=1e-9)
    for r, k in list(zip(tr.rpm, tr.kappa))[1:-1:2]:
        assert k == pytest.approx(speed_result(model, r, SCAN).kappa_crit, rel=1e-7), r
    assert len(tr.minima) == 1
    r_min, k_min, _ = tr.minima[0]
    assert 300 < r_min < 330 and k_min < 0.9 * min(ends)
    dense = [speed_result(model, r, SCAN).kappa_crit for r in np.linspace(r_min - 0.3, r_min + 0.3, 7)]
    assert min(dense) >= k_min * (1 - 1e-9)
    assert min(dense) == pytest.approx(k_min, rel=1e-4)
    assert len(tr.cusps) == 1
    r_c, k_c, *_ = tr.cusps[0]
    assert speed_result(model, r_c, SCAN).kappa_crit == pytest.approx(k_c, rel=1e-6)
    for side in (r_c - 0.05, r_c + 0.05):
        assert speed_result(model, side, SCAN).kappa_crit < k_c


def test_lobe_table_stores_the_trace_and_a_rerun_reuses_it_and_exports_it(tmp_path):
    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_1.yaml").read_text())
    data["lobes"].update(variants=["no_arm"], methods=["exact"], speed={"start": 300, "stop": 360, "count": 3})
    text = yaml.safe_dump(data)
    case = LoadedCase(parse_case(text, str(tmp_path / "c.yaml")), tmp_path / "c.yaml", text)
    path = tmp_path / "t.h5"
    calls = []
    run_lobes(case, path, progress=lambda v, d, t: calls.append(v))
    t = read_result(path, "lobes/no_arm")
    a = t["@attrs"]
    assert {"branches", "minima", "cusps", "folds", "gaps"} <= set(t) and a["complete"]
    assert a["traced_intervals"] == 2
    assert a["traced_absolute_limit_kappa"] < np.nanmin(t["kappa_crit"])
    assert a["traced_absolute_limit_kappa"] == pytest.approx(t["minima"]["kappa"].min())
    assert np.all(np.diff(t["branches"]["speed_rpm"]) >= -1e-9)  # in speed order along the curve
    assert "no_arm trace" in calls
    calls.clear()
    run_lobes(case, path, progress=lambda v, d, t: calls.append(v))
    assert "no_arm trace" not in calls  # reused with the grid
    again = read_result(path, "lobes/no_arm")
    assert np.array_equal(again["branches"]["kappa"], t["branches"]["kappa"])
    import h5py

    with h5py.File(path, "r+") as f:  # as if traced by another TRACE_VERSION: traced again
        f["lobes/no_arm"].attrs["traced_version"] = 1
    calls.clear()
    run_lobes(case, path, progress=lambda v, d, t: calls.append(v))
    assert "no_arm trace" in calls
    assert read_result(path, "lobes/no_arm")["@attrs"]["traced_version"] == a["traced_version"]
    files = {p.name: p for p in export_csv(path, tmp_path / "csv")}
    with open(files["lobes_no_arm_traced.csv"], newline="") as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))[1:]
    points = [r for r in rows if r[0] == "point"]
    assert np.array_equal(np.array([r[2] for r in points], dtype=float), t["branches"]["kappa"])
    assert len([r for r in rows if r[0] == "minimum"]) == len(t["minima"]["kappa"])


def test_tube_trace_jumps_down_where_an_unstable_island_opens(fig41):  # noqa: F811
    """fig 4.1, no arm, 1920-1950 rpm: the grid sees 5.66e4 and 3.41e4 N/m, the second on a
    branch (θ ≈ 3.06) that does not reach 1920 rpm: an unstable island opens at a fold
    inside the interval. The trace jumps down there, and independent searches just below
    and above the fold speed see the traced branch and then the island's lower edge."""
    model = Exact(fig41["no_arm"], 1.0)
    end = speed_result(model, 1950.0, SCAN)
    start = speed_result(model, 1920.0, SCAN)
    tr = trace_interval(Characteristic.of(model.plant, model.overlap), 1920.0, 1950.0,
                        (start.kappa_crit, start.theta_crit), SCAN, end=end.kappa_crit, end_theta=end.theta_crit)
    assert not tr.gaps and all(tr.certified) and len(tr.folds) == 1
    r_f, above, k_f, *_ = tr.folds[0]
    assert 1920 < r_f < 1950 and k_f < 0.8 * above
    assert tr.kappa[-1] == pytest.approx(end.kappa_crit, rel=1e-9)
    lo, hi = (speed_result(model, r, SCAN) for r in (r_f * (1 - 1e-6), r_f * (1 + 1e-6)))
    assert lo.kappa_crit == pytest.approx(above, rel=1e-4)
    assert hi.kappa_crit == pytest.approx(k_f, rel=2e-2) and hi.kappa_crit < 0.8 * above
    after = [(r, k) for r, k in zip(tr.rpm, tr.kappa) if r > r_f * (1 + 1e-4)]
    for r, k in after[::2]:
        assert k == pytest.approx(speed_result(model, r, SCAN).kappa_crit, rel=1e-7), r
    (r_m, k_m, _), = tr.minima
    assert r_f < r_m < 1950
    dense = [speed_result(model, r, SCAN).kappa_crit for r in np.linspace(r_m - 0.5, r_m + 0.5, 5)]
    assert min(dense) >= k_m * (1 - 1e-9) and min(dense) == pytest.approx(k_m, rel=1e-4)


def test_tube_trace_through_a_cusp_and_then_a_fold_inside_one_interval():
    """Fig 4.2's passive arm, 1920-1950 rpm: between two grid speeds the lowest branch
    (θ ≈ 2.57) is crossed by another (θ ≈ 0.75) near 1939.7 rpm, and then an unstable
    island (θ ≈ 3.05) opens below that one near 1942.44 rpm. The trace finds the cusp, then
    the fold, with no gap; independent searches just either side of each agree. (Bisection
    alone would put a cusp at the geometric mean of the two branches, 38 571 N/m, a
    point of neither.)"""
    from thinwall_cli.part.build import build_workpiece
    from thinwall_cli.part.files import load_case
    from thinwall_cli.plant.adapters import arm_of, plant_variant

    case = load_case(CONFIGS / "paper" / "fig_4_2.yaml").case

    model = Exact(plant_variant(build_workpiece(case), "passive_arm", arm_of(case)), 1.0)
    scan = KappaScan(6e5, 1e2, 40, 1e-6, crossings="first")
    start, end = (speed_result(model, r, scan) for r in (1920.0, 1950.0))
    tr = trace_interval(Characteristic.of(model.plant, model.overlap), 1920.0, 1950.0,
                        (start.kappa_crit, start.theta_crit), scan, end=end.kappa_crit, end_theta=end.theta_crit)
    assert not tr.gaps and all(tr.certified) and len(tr.cusps) == 1 and len(tr.folds) == 1
    r_c, k_c, *_ = tr.cusps[0]
    r_f, above, k_f, *_ = tr.folds[0]
    assert 1939.6 < r_c < 1939.8 < 1942.4 < r_f < 1942.45 and k_f < 0.5 * above
    assert speed_result(model, r_c, scan).kappa_crit == pytest.approx(k_c, rel=1e-6)
    for side in (r_c - 0.05, r_c + 0.05):  # the cusp: a local maximum of the curve
        k = speed_result(model, side, scan).kappa_crit
        assert k == pytest.approx(k_c, rel=2e-3) and k < k_c
    assert speed_result(model, r_f * (1 - 1e-6), scan).kappa_crit == pytest.approx(above, rel=1e-4)
    assert speed_result(model, r_f * (1 + 1e-5), scan).kappa_crit == pytest.approx(k_f, rel=3e-2)
    assert tr.kappa[-1] == pytest.approx(end.kappa_crit, rel=1e-9)
