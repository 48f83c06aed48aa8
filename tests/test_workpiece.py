"""Workpiece sources (issue 19): a modal file round trip gives the generated tube's numbers
exactly; bad modal files and cases that mix a modal file with a tube are clear errors; a
flexible tool in series with the wall gives the 1-DOF closed form where it must."""
import dataclasses

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.case import CaseError, load_case
from thinwall_cli.cli import main
from thinwall_cli.fem.modal import static_modal
from thinwall_cli.machining import lobe_models
from thinwall_cli.plant.periodic import ToolModes, tube_plant
from thinwall_cli.stability.lobes import Exact, KappaScan, speed_result
from thinwall_cli.stability.sdof import Sdof, closed_form_kappa
from thinwall_cli.store import read_result
from thinwall_cli.workpiece import build_workpiece
from thinwall_cli.workpiece.modal_file import ModalFileError, read_modal_file, write_modal_file

from .conftest import CONFIGS

GENERATED_ONLY = ("tube", "material", "mesh", "clamp", "damping", "calibration", "checks")


def _modal_case(tmp_path, file, **changes):
    """configs/fig_4_1.yaml with its tube replaced by ``file``; ``changes`` update sections."""
    data = yaml.safe_load((CONFIGS / "fig_4_1.yaml").read_text())
    data = {k: v for k, v in data.items() if k not in GENERATED_ONLY}
    data["name"] = "modal"
    data["workpiece"] = {"source": "modal", "file": str(file)}
    data.update(changes)
    path = tmp_path / "modal.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def tube():
    loaded = load_case(CONFIGS / "fig_4_1.yaml")
    return loaded.case, build_workpiece(loaded.case)


@pytest.mark.parametrize("suffix", [".npz", ".h5", ".csv"])
def test_modal_file_round_trip_is_exact(tube, tmp_path, suffix):
    _, work = tube
    path = write_modal_file(tmp_path / f"tube{suffix}", work.part)
    back = read_modal_file(path)
    for key in ("omega2", "damping_ratio", "tool", "arm", "angle_deg"):
        a, b = getattr(work.part, key), getattr(back, key)
        assert a.shape == b.shape and np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(a)), key


def test_lobes_from_the_modal_file_equal_the_generated_tube(tube, tmp_path):
    case, work = tube
    path = write_modal_file(tmp_path / "tube.npz", work.part)
    modal = load_case(_modal_case(tmp_path, path.name)).case  # relative to the case file
    assert modal.workpiece.file == str(path.resolve())
    scan = KappaScan(6e5, 1e2, 40, 1e-4, crossings="first")
    gen, mod = lobe_models(case, work), lobe_models(modal)
    for name in ("no_arm", "passive_arm"):
        for rpm in (900.0, 1500.0):
            a, b = speed_result(gen[name], rpm, scan), speed_result(mod[name], rpm, scan)
            assert a.kappa_crit == b.kappa_crit and np.isfinite(a.kappa_crit), (name, rpm)


def test_tool_receptance_at_zero_is_the_static_modal_compliance(tube):
    _, work = tube
    c = work.contacts[0]
    force = np.asarray(c.gamma_tool.T @ c.radial).ravel()  # a unit radial force at the tool
    static = c.tool_row() @ static_modal(work.modes, force, work.keep)
    G0 = work.kept_modes.tool_receptance(np.array([0.0]))[0]
    assert abs(G0.imag) < 1e-12 * abs(G0.real) and G0.real == pytest.approx(static, rel=1e-10)


def test_cli_export_modal_then_a_modal_case(tmp_path):
    run = CliRunner().invoke(main, ["modes", str(CONFIGS / "table_3_2.yaml"), "--out", str(tmp_path), "--no-plots"])
    assert run.exit_code == 0, run.output
    res = tmp_path / "table_3_2.h5"
    out = CliRunner().invoke(main, ["export", str(res), "--modal", str(tmp_path / "part.csv")])
    assert out.exit_code == 0, out.output
    case = _modal_case(tmp_path, "part.csv", lobes=None, cutting={"overlap": 1.0})
    val = CliRunner().invoke(main, ["validate", str(case)])
    assert val.exit_code == 0 and "10 modes" in val.output and "18 contact positions" in val.output, val.output
    run = CliRunner().invoke(main, ["modes", str(case), "--out", str(tmp_path / "m")])
    assert run.exit_code == 0, run.output
    back, orig = read_result(tmp_path / "m" / "modal.h5"), read_result(res)
    assert np.array_equal(back["modes"]["omega2"], orig["modes"]["omega2"])
    assert np.array_equal(back["contacts"]["tool_radial_modal"], orig["contacts"]["tool_radial_modal"])
    assert "mesh" not in back and (tmp_path / "m" / "modal_tool_frf.png").exists()


def _error(path) -> str:
    with pytest.raises(CaseError) as exc:
        load_case(path)
    return str(exc.value)


def test_a_modal_case_that_also_describes_a_tube_is_refused(tube, tmp_path):
    write_modal_file(tmp_path / "tube.npz", tube[1].part)
    msg = _error(_modal_case(tmp_path, "tube.npz", tube={"inner_radius": 0.1, "thickness": 0.01, "length": 0.3},
                             contact={"first_deg": 0.0}))
    assert "modal.yaml: tube" in msg and "contact.first_deg" in msg and "ignored" in msg


@pytest.mark.parametrize("change, where, words", [
    ({"modes": {"keep": 11}}, "modes.keep", "at most the 10 modes"),
    ({"modes": {"compute": 12, "keep": 7}}, "modes.compute", "at most the 10 modes of the modal file"),
    ({"contact": {"positions": 12}}, "contact.positions", "the modal file's 18 positions"),
    ({"damping": {"ratio": [0.02, 0.03]}}, "workpiece.file", "one value per mode of the file (10)"),
])
def test_a_case_that_does_not_fit_its_modal_file_is_refused(tube, tmp_path, change, where, words):
    write_modal_file(tmp_path / "tube.npz", tube[1].part)
    msg = _error(_modal_case(tmp_path, "tube.npz", **change))
    assert f"modal.yaml: {where}" in msg and words in msg, msg


def test_bad_modal_files_name_the_key(tube, tmp_path):
    part = tube[1].part
    cases = {
        "missing.npz": None,
        "no_arm.npz": dict(omega2=part.omega2, damping_ratio=part.damping_ratio, tool_radial=part.tool),
        "shape.npz": dict(omega2=part.omega2, damping_ratio=part.damping_ratio, tool_radial=part.tool[:, :3]),
        "order.npz": dict(omega2=part.omega2[::-1], damping_ratio=part.damping_ratio, tool_radial=part.tool),
        "extra.npz": dict(omega2=part.omega2, damping_ratio=part.damping_ratio, tool_radial=part.tool, phi=part.tool),
        "nan.npz": dict(omega2=part.omega2, damping_ratio=part.damping_ratio, tool_radial=part.tool * np.nan),
        "hz.npz": dict(omega2=part.omega2, frequency_hz=part.omega, damping_ratio=part.damping_ratio,
                       tool_radial=part.tool),
    }
    expected = {"missing.npz": "no such file", "no_arm.npz": "arm_radial rows", "shape.npz": "tool_radial: expected (P, 10)",
                "order.npz": "ascending", "extra.npz": "phi: expected only the keys", "nan.npz": "finite values",
                "hz.npz": "frequency_hz: expected (2 pi frequency_hz)^2 = omega2"}
    for name, data in cases.items():
        if data is not None:
            np.savez(tmp_path / name, **data)
        msg = _error(_modal_case(tmp_path, name))
        assert "modal.yaml: workpiece.file" in msg and expected[name] in msg, (name, msg)
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(ModalFileError, match="expected a readable H5 modal file"):
        read_modal_file(tmp_path / "text.h5")


def test_the_cli_reports_a_bad_modal_case_with_exit_code_2(tmp_path):
    case = _modal_case(tmp_path, "nowhere.npz")
    out = CliRunner().invoke(main, ["run", str(case), "--out", str(tmp_path / "r")])
    assert out.exit_code == 2 and "workpiece.file" in out.output and "no such file" in out.output
    assert not (tmp_path / "r" / "modal.h5").exists()


# --- a flexible tool (issue 19, item 5) ---

TOOL = ToolModes(np.array([60.0]), np.array([0.03]), np.array([2e5]))  # a soft boring bar: 60 Hz, k 2e5 N/m
TOOL_ALONE = Sdof(2e5 / (2 * np.pi * 60.0) ** 2, 2e5, 0.03)
SPEEDS = (500.0, 800.0, 1000.0, 1300.0, 2000.0)


def test_a_flexible_tool_on_a_decoupled_wall_is_the_one_dof_closed_form(tube):
    """Wall rows zero: only the tool is cut, so the exact lobes are the 1-DOF closed form
    of ch. 5.2 (the sign of the tool's force and of the relative displacement)."""
    km = tube[1].kept_modes
    plant = tube_plant(km, 0 * km.tool, None, None, TOOL)
    scan = KappaScan(6e5, 1e2, 40, 1e-6, crossings="first")
    for rpm in SPEEDS:
        kc = speed_result(Exact(plant), rpm, scan).kappa_crit
        assert kc == pytest.approx(closed_form_kappa(TOOL_ALONE, 60.0 / rpm), rel=1e-5), rpm


def test_a_soft_tool_on_a_stiff_wall_drops_the_lobes_to_the_tools(tube):
    """The paper tube 1000x stiffer (modes 1.5-4.9 kHz): with a rigid tool its kappa_crit is
    above 1e7 N/m; with the 60 Hz tool the lobes fall to the tool's closed form (0.1 %)."""
    km = tube[1].kept_modes
    stiff = dataclasses.replace(km, omega2=1000.0 * km.omega2)
    rigid, flexible = (tube_plant(stiff, stiff.tool, None, None, t) for t in (None, TOOL))
    for rpm in SPEEDS:
        ref = closed_form_kappa(TOOL_ALONE, 60.0 / rpm)
        wall = speed_result(Exact(rigid), rpm, KappaScan(1e9, 1e2, 40, 1e-4, crossings="first")).kappa_crit
        both = speed_result(Exact(flexible), rpm, KappaScan(6e5, 1e2, 40, 1e-5, crossings="first")).kappa_crit
        assert wall > 500 * ref and both == pytest.approx(ref, rel=1e-3), (rpm, wall, both, ref)


def test_the_shipped_modal_file_is_the_fig_4_1_tube(tube):
    part = read_modal_file(CONFIGS / "parts" / "paper_tube.csv")
    ref = tube[1].part
    for key in ("omega2", "tool", "arm"):
        assert np.allclose(getattr(part, key), getattr(ref, key), rtol=1e-8, atol=1e-8 * np.abs(getattr(ref, key)).max())
    assert load_case(CONFIGS / "modal_tube.yaml").case.workpiece.file == str((CONFIGS / "parts" / "paper_tube.csv").resolve())


def test_the_semi_discretization_takes_the_tool_states(tube):
    """SDM on the soft tube with the tool converges to the exact kappa_crit (Richardson)."""
    from thinwall_cli.stability.lobes import Fixed, SemiDiscretized

    km = tube[1].kept_modes
    plant = tube_plant(km, km.tool, None, None, TOOL)
    scan = KappaScan(6e5, 1e2, 40, 1e-6, crossings="first")
    exact = speed_result(Exact(plant), 1000.0, scan).kappa_crit
    k8, k16 = (speed_result(SemiDiscretized(plant, 1.0, Fixed(m)), 1000.0, scan).kappa_crit for m in (8, 16))
    assert abs(k16 / exact - 1) < 0.5 * abs(k8 / exact - 1) + 1e-6 and abs(k16 / exact - 1) < 5e-3, (exact, k8, k16)
