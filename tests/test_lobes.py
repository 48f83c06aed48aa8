"""Lobe sweeps on the tube: boundaries, κ = 0 instability, scan density, resume, workers, dask."""

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.case import LoadedCase, parse_case
from thinwall_cli.cli import main
from thinwall_cli.machining import plant_variant
from thinwall_cli.plant.arm import ArmParameters
from thinwall_cli.runner import run_lobes
from thinwall_cli.stability.lobes import (NO_CROSSING, STABLE_TO_UNSTABLE, UNSTABLE_AT_ZERO, KappaScan,
                                          SemiDiscretized, boundary_at_speed, find_boundary)

from .conftest import CONFIGS

SET2 = ArmParameters(20.0, 0.5, 3e4, 1e6, 5e6, 1.0, 89.44, 31.62, 1e-3)


def test_find_boundary_reports_every_crossing_and_pockets():
    rho = lambda k: 0.5 + 0.6 * ((k > 10) & (k < 20)) + 0.6 * (k > 50) + 1e-3 * k / 100  # noqa: E731
    b = find_boundary(rho, KappaScan(100.0, 1.0, 200, 1e-6))
    assert b.status == STABLE_TO_UNSTABLE and b.kappa_crit == pytest.approx(10, rel=1e-3)
    assert len(b.crossings) == 3  # unstable 10–20, stable pocket 20–50, unstable from 50
    assert find_boundary(lambda k: 1.2, KappaScan(100.0, 1.0, 20)).status == UNSTABLE_AT_ZERO
    none = find_boundary(lambda k: 0.9, KappaScan(100.0, 1.0, 20))
    assert none.status == NO_CROSSING and none.kappa_crit == np.inf


def test_switching_contact_can_be_unstable_without_cutting(paper_work):
    """Set 2 at 2500 rpm: the moving stiff contact resonates parametrically at κ = 0."""
    plant = plant_variant(paper_work, "passive_arm", SET2)
    model = SemiDiscretized(plant, 1.0, 1)
    found = [rpm for rpm in np.linspace(2300, 2800, 11)
             if boundary_at_speed(model, rpm, KappaScan(1e7, 1e2, 30)).status == UNSTABLE_AT_ZERO]
    assert found
    b = boundary_at_speed(model, found[0], KappaScan(1e7, 1e2, 30))
    assert b.kappa_crit == 0.0 and b.rho_at_zero > 1.0


def test_refining_the_scan_does_not_change_the_boundary(paper_work):
    """The shipped scan density (fig 4.1/4.2: 80 points) finds the same first crossing as a
    four times denser scan, with and without the arm, at speeds including low ones."""
    for variant in ("no_arm", "passive_arm"):
        model = SemiDiscretized(plant_variant(paper_work, variant, SET2), 1.0, 1)
        for rpm in (300, 450, 900, 1450, 2100):
            a = boundary_at_speed(model, rpm, KappaScan(1e7, 1e2, 80, 1e-6))
            b = boundary_at_speed(model, rpm, KappaScan(1e7, 1e2, 320, 1e-6))
            assert a.kappa_crit == pytest.approx(b.kappa_crit, rel=1e-5), (variant, rpm)


@pytest.fixture(scope="module")
def smoke():
    text = (CONFIGS / "smoke_lobes.yaml").read_text()
    data = yaml.safe_load(text)
    data["lobes"]["methods"] = ["sdm"]
    data["lobes"]["speed"] = {"start": 900, "stop": 1500, "count": 6}
    text = yaml.safe_dump(data)
    return text


def loaded(text, tmp_path):
    path = tmp_path / "case.yaml"
    path.write_text(text)
    return LoadedCase(parse_case(text, str(path)), path, text)


def tables(path):
    with h5py.File(path) as f:
        return {v: {k: f[f"lobes/{v}/{k}"][()] for k in ("speed_rpm", "kappa_crit", "crossings", "status")}
                for v in f["lobes"]}


def assert_same(a, b):
    assert a.keys() == b.keys()
    for v in a:
        for k in a[v]:
            assert np.array_equal(a[v][k], b[v][k], equal_nan=True), (v, k)


def test_jobs_and_resume_give_identical_tables(smoke, tmp_path):
    case = loaded(smoke, tmp_path)
    one = tmp_path / "one.h5"
    run_lobes(case, one, jobs=1)
    two = tmp_path / "two.h5"
    run_lobes(case, two, jobs=2)
    assert_same(tables(one), tables(two))

    # interrupt a run after three speeds of the first variant, then resume
    part = tmp_path / "part.h5"
    calls = []

    def stop_after_three(variant, done, total):
        calls.append(done)
        if variant == "no_arm" and done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_lobes(case, part, jobs=1, progress=stop_after_three, flush_seconds=0.0)
    with h5py.File(part) as f:
        status = f["lobes/no_arm/status"][()]
        assert np.sum(status >= 0) == 2 and not f["lobes/no_arm"].attrs["complete"]
    computed = []
    run_lobes(case, part, jobs=1, progress=lambda v, d, t: computed.append((v, d)))
    assert ("no_arm", 2) == computed[0]  # resumed with two speeds already on disk
    assert_same(tables(one), tables(part))


def test_dask_local_cluster_equals_local_run(smoke, tmp_path):
    case = loaded(smoke, tmp_path)
    local = tmp_path / "local.h5"
    run_lobes(case, local, jobs=1)
    dask = tmp_path / "dask.h5"
    run_lobes(case, dask, jobs=2, backend="dask")
    assert_same(tables(local), tables(dask))


def test_lobes_cli_on_sdof_case(tmp_path):
    data = yaml.safe_load((CONFIGS / "fig_5_6.yaml").read_text())
    data["sdof"]["steps"] = [18, 36]
    del data["name"]
    data["lobes"]["speed"] = {"start": 1000, "stop": 2000, "count": 4}
    case = tmp_path / "sdof.yaml"
    case.write_text(yaml.safe_dump(data))
    run = CliRunner().invoke(main, ["lobes", str(case), "--out", str(tmp_path), "-q"])
    assert run.exit_code == 0, run.output
    with h5py.File(tmp_path / "sdof.h5") as f:
        assert set(f["lobes"]) == {"sdof_exact", "sdof_nyquist", "sdof_sdm_k18", "sdof_isolated_k18",
                                   "sdof_sdm_k36", "sdof_isolated_k36"}
        assert f["lobes/sdof_exact/kappa_crit"].shape == (4,)
        assert "nyquist" in f["sdof"]
    for stem in ("fig_5_5_nyquist", "fig_5_6_exact_lobes", "fig_5_8_convergence"):
        assert (tmp_path / f"sdof_{stem}.png").exists()


def test_lobes_without_section_is_an_input_error(tmp_path):
    run = CliRunner().invoke(main, ["lobes", str(CONFIGS / "table_3_2.yaml"), "--out", str(tmp_path / "x")])
    assert run.exit_code == 2 and "lobes" in run.output and not (tmp_path / "x").exists()


def test_stage_needs_its_section(tmp_path):
    for command, case in (("modes", "fig_7_3.yaml"), ("calibrate", "fig_5_6.yaml"), ("tune", "table_3_2.yaml")):
        run = CliRunner().invoke(main, [command, str(CONFIGS / case), "--out", str(tmp_path / command)])
        assert run.exit_code == 2 and "expected" in run.output, (command, run.output)
        assert not (tmp_path / command).exists()


def test_run_does_every_stage_and_resumes(smoke, tmp_path):
    case = tmp_path / "run.yaml"
    case.write_text(smoke)
    first = CliRunner().invoke(main, ["run", str(case), "--out", str(tmp_path), "-q", "--jobs", "2"])
    assert first.exit_code == 0, first.output
    with h5py.File(tmp_path / "smoke_lobes.h5") as f:
        assert {"mesh", "modes", "contacts", "checks", "lobes"} <= set(f)
        assert set(f["lobes"]) == {"no_arm", "passive_arm"} and f["lobes/no_arm"].attrs["complete"]
        before = f["lobes/passive_arm/kappa_crit"][()]
    assert (tmp_path / "smoke_lobes_lobes.png").exists()
    again = CliRunner().invoke(main, ["lobes", str(case), "--out", str(tmp_path), "-q", "--no-plots"])
    assert again.exit_code == 0
    with h5py.File(tmp_path / "smoke_lobes.h5") as f:
        assert np.array_equal(f["lobes/passive_arm/kappa_crit"][()], before)
