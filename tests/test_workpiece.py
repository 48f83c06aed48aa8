"""Workpiece sources: a modal file and a mesh file round trip give the generated
tube's numbers; modes identified from noisy FRFs give its lobes to 2 %; bad files and cases
that mix a part file with a tube are clear errors; a flexible tool in series with the wall
gives the 1-DOF closed form where it must."""
import dataclasses
import re

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.cli import main
from thinwall_cli.errors import CaseError, MeshFileError
from thinwall_cli.methods.boundary import KappaScan, speed_result
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.methods.sdof import Sdof, closed_form_kappa
from thinwall_cli.part.build import build_workpiece
from thinwall_cli.part.fem.modal import static_modal
from thinwall_cli.part.files import load_case
from thinwall_cli.part.frf import FrfFileError, read_uff, simulated_frfs, write_uff
from thinwall_cli.part.modal_file import (
    ModalFileError,
    read_modal_file,
    write_modal_file,
)
from thinwall_cli.part.modes import ToolModes
from thinwall_cli.plant.adapters import arm_of
from thinwall_cli.plant.periodic import tube_plant
from thinwall_cli.results.store import read_result
from thinwall_cli.studies.lobes import lobe_models

from .conftest import CONFIGS


def _part_case(tmp_path, config, name, source, file, drop, **changes):
    """``config`` with the sections ``drop`` removed and its part from ``file`` (``source``);
    ``changes`` update sections; written as ``<name>.yaml``."""
    data = yaml.safe_load((CONFIGS / config).read_text())
    data = {k: v for k, v in data.items() if k not in drop}
    data["name"] = name
    data["workpiece"] = {"source": source, "file": str(file)}
    data.update(changes)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _modal_case(tmp_path, file, **changes):
    """configs/paper/fig_4_1.yaml with its tube replaced by the modal ``file``."""
    drop = ("tube", "material", "mesh", "clamp", "damping", "calibration", "checks")
    return _part_case(tmp_path, "paper/fig_4_1.yaml", "modal", "modal", file, drop, **changes)


@pytest.fixture(scope="module")
def tube():
    loaded = load_case(CONFIGS / "paper" / "fig_4_1.yaml")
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
    run = CliRunner().invoke(main, ["modes", str(CONFIGS / "paper" / "table_3_2.yaml"), "--out", str(tmp_path), "--no-plots"])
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


# --- a flexible tool ---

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
    part = read_modal_file(CONFIGS / "examples" / "parts" / "paper_tube.csv")
    ref = tube[1].part
    for key in ("omega2", "tool", "arm"):
        assert np.allclose(getattr(part, key), getattr(ref, key), rtol=1e-8, atol=1e-8 * np.abs(getattr(ref, key)).max())
    shipped = CONFIGS / "examples" / "parts" / "paper_tube.csv"
    assert load_case(CONFIGS / "examples" / "modal_part.yaml").case.workpiece.file == str(shipped.resolve())


def test_the_semi_discretization_takes_the_tool_states(tube):
    """SDM on the soft tube with the tool converges to the exact kappa_crit (Richardson)."""
    from thinwall_cli.methods.boundary import Fixed
    from thinwall_cli.methods.sdm.lobes import SemiDiscretized

    km = tube[1].kept_modes
    plant = tube_plant(km, km.tool, None, None, TOOL)
    scan = KappaScan(6e5, 1e2, 40, 1e-6, crossings="first")
    exact = speed_result(Exact(plant), 1000.0, scan).kappa_crit
    k8, k16 = (speed_result(SemiDiscretized(plant, 1.0, Fixed(m)), 1000.0, scan).kappa_crit for m in (8, 16))
    assert abs(k16 / exact - 1) < 0.5 * abs(k8 / exact - 1) + 1e-6 and abs(k16 / exact - 1) < 5e-3, (exact, k8, k16)


# --- a mesh file ---

def _mesh_case(tmp_path, config, file, **changes):
    """``config`` with its tube replaced by the mesh ``file`` (no lobes or design)."""
    drop = ("tube", "mesh", "calibration", "checks", "lobes", "design")
    return _part_case(tmp_path, config, "meshed", "mesh", file, drop, **changes)


def _write_mesh(skfem_mesh, path):
    import meshio
    from skfem.io.meshio import to_meshio

    meshio.write(path, to_meshio(skfem_mesh, encode_cell_data=False), file_format="gmsh" if path.suffix == ".msh" else None)
    return path


@pytest.mark.parametrize("config, suffixes", [("paper/fig_4_1.yaml", (".msh", ".vtu", ".inp")),
                                              ("examples/alu_tube.yaml", (".msh", ".vtu"))])
def test_the_generated_tube_read_back_from_a_mesh_file(tmp_path, config, suffixes):
    """hex8 (Gmsh, VTK, Abaqus) and hex27 (Gmsh, VTK): the same clamp, ω² to 1e-10, modal rows
    to 1e-10 of their largest, the tool points where the generated tube has them."""
    gen = build_workpiece(load_case(CONFIGS / config).case)
    for suffix in suffixes:
        mesh = build_workpiece(load_case(_mesh_case(tmp_path, config, _write_mesh(gen.mesh.skfem_mesh,
                                                                                tmp_path / f"tube{suffix}"))).case)
        assert np.array_equal(mesh.fixed_nodes, gen.fixed_nodes), suffix
        assert np.max(np.abs(mesh.part.omega2 / gen.part.omega2 - 1)) < 1e-10, suffix
        for key in ("tool", "arm"):
            a, b = getattr(mesh.part, key), getattr(gen.part, key)
            assert np.max(np.abs(a - b)) < 1e-10 * np.abs(b).max(), (suffix, key)
        assert np.max([np.abs(a.tool_point - b.tool_point).max() for a, b in zip(mesh.contacts, gen.contacts)]) < 1e-12


def test_lobes_from_the_mesh_file_equal_the_generated_tube(tube, tmp_path):
    case, work = tube
    mesh_file = _write_mesh(work.mesh.skfem_mesh, tmp_path / "t.msh").name
    meshed = load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", mesh_file)).case
    scan = KappaScan(6e5, 1e2, 40, 1e-4, crossings="first")
    gen, mod = lobe_models(case, work), lobe_models(meshed.model_copy(update={"lobes": case.lobes}))
    for name in ("no_arm", "passive_arm"):
        for rpm in (900.0, 1500.0):
            a, b = speed_result(gen[name], rpm, scan).kappa_crit, speed_result(mod[name], rpm, scan).kappa_crit
            assert b == pytest.approx(a, rel=1e-12), (name, rpm)


def test_contact_points_anywhere_on_a_curved_face(tmp_path):
    """Positions between the hex27 tube's face centres (first_deg -83): each tool point is on
    the ray (angle θ, the contact height), on the curved bore (radius within 1e-4 of 40 mm:
    a quadratic face spans 20° of the circle),
    the isoparametric map sends its reference point there, and γ is a partition of unity."""
    from thinwall_cli.part.build import mesh_part
    from thinwall_cli.part.fem.shape import mapped_point

    gen = build_workpiece(load_case(CONFIGS / "examples" / "alu_tube.yaml").case)
    path = _mesh_case(tmp_path, "examples/alu_tube.yaml", _write_mesh(gen.mesh.skfem_mesh, tmp_path / "t.vtu"),
                      contact={"positions": 18, "first_deg": -83.0})
    case = load_case(path).case
    mesh, fixed, hits = mesh_part(case)
    work = build_workpiece(case)
    for (theta, inner, outer), c in zip(hits, work.contacts):
        for (e, X, p), radius in ((inner, 0.040), (outer, 0.043)):
            assert np.arctan2(p[1], p[0]) == pytest.approx(np.angle(np.exp(1j * theta)), abs=1e-12)
            assert p[2] == pytest.approx(0.12 * 7 / 8, abs=1e-12)
            assert np.hypot(p[0], p[1]) == pytest.approx(radius, rel=1e-4)
            assert np.abs(mapped_point(mesh, e, X) - p).max() < 1e-12
        rows = np.asarray(c.gamma_tool.sum(axis=1)).ravel()
        assert np.allclose(rows, 1.0, atol=1e-12)


def test_quadratic_tets_are_read_and_linear_tets_refused(tube, tmp_path):
    import skfem

    tet = tube[1].mesh.skfem_mesh.to_meshtet()
    work = build_workpiece(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml",
                                                _write_mesh(skfem.MeshTet2.from_mesh(tet), tmp_path / "t10.msh"))).case)
    assert work.mesh.element == "tet10" and work.part.tool.shape == (18, 10)
    # quadratic tets on the paper's 4 x 18 x 1 grid do not lock: the first ω² is that of hex27
    # on the same grid (23 189) to 10 %, not the locking hex8's (83 888, 3.6x higher)
    case, _ = tube
    hex27 = build_workpiece(case.model_copy(update={"mesh": case.mesh.model_copy(update={"element": "hex27"})}))
    assert work.part.omega2[0] == pytest.approx(hex27.part.omega2[0], rel=0.1)
    msg = _error(_mesh_case(tmp_path, "paper/fig_4_1.yaml", _write_mesh(tet, tmp_path / "t4.msh")))
    assert "meshed.yaml: workpiece.file" in msg and "found 4-node tetrahedra: linear tetrahedra lock in bending" in msg, msg


def test_a_mesh_case_that_misses_the_part_is_refused(tube, tmp_path):
    from thinwall_cli.part.build import mesh_part

    path = _write_mesh(tube[1].mesh.skfem_mesh, tmp_path / "t.msh")
    with pytest.raises(CaseError, match="clamp: expected nodes within"):  # 1° jaws between the nodes (20° apart)
        mesh_part(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", path.name, clamp={
            "jaws": 3, "first_jaw_deg": -90.0, "jaw_width_deg": 1.0})).case)
    with pytest.raises(CaseError, match="expected a clamp .* rigid-body modes"):
        mesh_part(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", path.name, clamp={"jaws": 0})).case)
    with pytest.raises(CaseError, match="workpiece.axis.*did you mean `axis: z`"):  # the tube's axis is z, not x
        mesh_part(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", path.name, workpiece={
            "source": "mesh", "file": path.name, "axis": "x"})).case)
    with pytest.raises(CaseError, match="contact: expected the ray from the axis"):
        mesh_part(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", path.name, contact={"distance_from_free_end": 1.0})).case)
    msg = _error(_mesh_case(tmp_path, "paper/fig_4_1.yaml", path.name, tube={"inner_radius": 0.1, "thickness": 0.01,
                                                                       "length": 0.3}))
    assert "meshed.yaml: tube" in msg and "ignored" in msg
    out = CliRunner().invoke(main, ["validate", str(_mesh_case(tmp_path, "paper/fig_4_1.yaml", path.name,
                                                               contact={"distance_from_free_end": 1.0}))])
    assert out.exit_code == 2 and "contact: expected the ray" in out.output


# --- measured FRFs ---

REFERENCES = (0, 3, 6)  # hammer at tool positions 1, 4, 7
LINES = np.arange(30.0, 140.0001, 0.2)


def _tap_case(tmp_path, uff, **workpiece):
    data = yaml.safe_load((CONFIGS / "examples" / "tap_test.yaml").read_text())
    data["name"] = "tap"
    data["workpiece"] = {**data["workpiece"], "file": str(uff), **workpiece}
    data.pop("lobes")
    path = tmp_path / "tap.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_modes_identified_from_noisy_frfs_give_the_fe_lobes(tube, tmp_path):
    """The FE tube's FRFs over its first 7 modes at the 18 tool and arm positions from three
    references, 2 % relative noise (seed 0), written as UFF 58 and identified back: every mode
    the radial FRFs see (the 99 Hz mode's radial rows are 0.6 % of the others': it is not seen)
    within 0.5 % in frequency and 10 % in damping; exact kappa_crit within 2 % of the FE model's
    at 6 speeds, without and with the arm."""
    case, work = tube
    fe = work.part.truncate(7)
    frfs = simulated_frfs(fe, REFERENCES, LINES, noise=0.02, seed=0)
    uff = write_uff(tmp_path / "tap.uff", frfs, range(1, 19), range(101, 119))
    ident = build_workpiece(load_case(_tap_case(tmp_path, uff.name)).case)
    f_fe, f_id = fe.omega / (2 * np.pi), ident.part.omega / (2 * np.pi)
    seen = np.abs(fe.tool).max(axis=0) > 0.05 * np.abs(fe.tool).max()
    assert seen.sum() == 6 and ident.part.n_modes == 6
    for j in np.flatnonzero(seen):
        k = int(np.argmin(np.abs(f_id / f_fe[j] - 1)))
        assert abs(f_id[k] / f_fe[j] - 1) < 0.005 and abs(ident.part.damping_ratio[k] / fe.damping_ratio[j] - 1) < 0.1
    assert list(ident.identification.multiplicity) == [2, 2, 1, 1]  # the repeated pairs of the three-jaw tube
    scan = KappaScan(6e5, 1e2, 40, 1e-4, crossings="first")
    arm = arm_of(case)
    for variant in ("no_arm", "passive_arm"):
        a = arm if variant == "passive_arm" else None
        plants = [tube_plant(p, p.tool, p.arm, a) for p in (fe, ident.part)]
        for rpm in (500.0, 900.0, 1300.0, 1700.0, 2100.0, 2500.0):
            k_fe, k_id = (speed_result(Exact(p), rpm, scan).kappa_crit for p in plants)
            assert abs(k_id / k_fe - 1) < 0.02, (variant, rpm, k_fe, k_id)


def test_the_shipped_tap_test_is_its_script(tube):
    shipped = read_uff(CONFIGS / "examples" / "parts" / "paper_tube_tap.uff", range(1, 19), range(101, 119))
    fresh = simulated_frfs(tube[1].part.truncate(7), REFERENCES, LINES, noise=0.02, seed=0)
    assert np.allclose(shipped.data, fresh.data, rtol=1e-6, atol=1e-6 * np.abs(fresh.data).max())


def test_bad_tap_tests_name_what_is_missing(tube, tmp_path):
    frfs = simulated_frfs(tube[1].part.truncate(7), (0,), LINES)
    uff = write_uff(tmp_path / "one.uff", frfs, range(1, 19), range(101, 119))
    msg = _error(_tap_case(tmp_path, uff.name, tool_nodes=list(range(1, 20))))
    assert "tap.yaml: workpiece.file" in msg and "a response at every tool node" in msg and "[19]" in msg, msg
    msg = _error(_tap_case(tmp_path, uff.name, band=[10.0, 140.0]))
    assert "workpiece.band" in msg and "within the FRFs' lines (30-140 Hz)" in msg, msg
    path = _tap_case(tmp_path, uff.name)
    text = path.read_text() + "damping: {ratio: 0.02}\n"
    path.write_text(text)
    assert "tap.yaml: damping" in _error(path)
    out = CliRunner().invoke(main, ["identify", str(CONFIGS / "paper" / "fig_4_1.yaml")])
    assert out.exit_code == 2 and "workpiece.source: expected frf" in out.output


def test_chatter_near_the_top_of_an_imported_band_is_warned():
    from thinwall_cli.part.build import band_warnings

    case = load_case(CONFIGS / "examples" / "tap_test.yaml").case  # band 30-140 Hz
    near = {"no_arm": {"chatter_frequency_hz": np.array([50.0, 131.0]), "speed_rpm": np.array([300.0, 2400.0])}}
    inside = {"no_arm": {"chatter_frequency_hz": np.array([50.0, np.nan]), "speed_rpm": np.array([300.0, 2400.0])}}
    msg = band_warnings(case, near)
    assert len(msg) == 1 and "131 Hz (2400 rpm)" in msg[0] and "workpiece.band (140 Hz)" in msg[0]
    assert band_warnings(case, inside) == [] and band_warnings(load_case(CONFIGS / "paper" / "fig_4_1.yaml").case, near) == []


def test_a_tool_identified_from_its_tip_frf(tube, tmp_path):
    """Two tool modes (60 Hz, k 2e5 N/m; 150 Hz, k 1e6 N/m; ζ 0.03), their driving-point
    receptance with 2 % noise as UFF, identified back through `tool.frf`: f within 0.5 %,
    ζ within 10 %, k within 3 %; the exact lobes with it within 2 % of the given tool's."""
    from thinwall_cli.part.modes import PartModes
    from thinwall_cli.plant.adapters import tool_of

    f, k, z = np.array([60.0, 150.0]), np.array([2e5, 1e6]), np.array([0.03, 0.03])
    w2 = (2 * np.pi * f) ** 2
    tip = PartModes(w2, z, np.sqrt(w2 / k)[None, :], None, np.zeros(1))
    uff = write_uff(tmp_path / "tip.uff", simulated_frfs(tip, (0,), np.arange(20.0, 250.0001, 0.2), 0.02, seed=3),
                    [7])
    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_1.yaml").read_text())
    data["tool"] = {"frf": {"file": uff.name, "band": [30.0, 240.0], "node": 7}}
    (tmp_path / "bar.yaml").write_text(yaml.safe_dump(data))
    case = load_case(tmp_path / "bar.yaml").case
    got = tool_of(case)
    assert np.allclose(got.frequency_hz, f, rtol=5e-3) and np.allclose(got.damping_ratio, z, rtol=0.1)
    assert np.allclose(got.stiffness, k, rtol=0.03), got
    km = tube[1].kept_modes
    scan = KappaScan(6e5, 1e2, 40, 1e-4, crossings="first")
    for rpm in (500.0, 1000.0, 1500.0, 2000.0, 2500.0):
        given, ident = (speed_result(Exact(tube_plant(km, km.tool, None, None, t)), rpm, scan).kappa_crit
                        for t in (ToolModes(f, z, k), got))
        assert ident == pytest.approx(given, rel=0.02), rpm
    data["tool"]["frf"]["node"] = 8
    (tmp_path / "bar.yaml").write_text(yaml.safe_dump(data))
    assert "bar.yaml: tool.frf.file" in _error(tmp_path / "bar.yaml")


def test_the_reduced_refinement_gives_the_poles_of_the_direct_least_squares(tube):
    """The pole refinement on reduced normal equations (one product over the lines, then
    q × q blocks per FRF) against the refinement it replaced: MINPACK's Levenberg-Marquardt
    on the full residual, one real least-squares solve per FRF and call, from the same LSCF
    starts and weights on the fig 4.1 tube's 108 FRFs (2 % noise): the same poles to 1e-7."""
    from scipy.optimize import least_squares

    from thinwall_cli.part.frf import _basis, _refined_poles, stabilisation

    frfs = simulated_frfs(tube[1].part.truncate(7), REFERENCES, LINES, noise=0.02, seed=1)
    starts = stabilisation(frfs, (30.0, 140.0), 40).starts
    H = frfs.data
    weights = 1.0 / np.abs(H)
    w, z, w_out, _ = _refined_poles(LINES, H, weights, starts, True, (30.0, 140.0))
    assert w_out.size == 0

    def residual(x):
        n = x.size // 2
        D = _basis(LINES, np.exp(x[:n]), np.exp(x[n:]), True)
        out = []
        for k in range(H.shape[0]):
            A, b = D * weights[k][:, None], H[k] * weights[k]
            A, b = np.vstack([A.real, A.imag]), np.concatenate([b.real, b.imag])
            out.append(A @ np.linalg.lstsq(A, b, rcond=None)[0] - b)
        return np.concatenate(out)

    x0 = np.log(np.concatenate([2 * np.pi * np.array([s[0] for s in starts]), [s[1] for s in starts]]))
    direct = least_squares(residual, x0, method="lm", x_scale=np.full(x0.size, 1e-2), xtol=1e-12, ftol=1e-12)
    n = len(starts)
    assert n == w.size == 4
    assert np.allclose(np.sort(np.exp(direct.x[:n])), w, rtol=1e-7)
    assert np.allclose(np.exp(direct.x[n:])[np.argsort(direct.x[:n])], z, rtol=1e-6)


@pytest.fixture(scope="module")
def steel_tube():
    """configs/examples/steel_tube.yaml: a stiff chucked tube as a shop brings to a tap test,
    its 24 FE modes (1.07-6.8 kHz; the 11 kept in 900-4100 Hz, the band of the tap test)."""
    return build_workpiece(load_case(CONFIGS / "examples" / "steel_tube.yaml").case).part


STEEL_BAND = (900.0, 4100.0)


def test_a_stiff_tubes_108_frfs_at_2_hz_lines_identify_in_seconds(steel_tube):
    """The tap test of issue 35: 18 tool and 18 arm positions from three references (108
    FRFs), 2 Hz lines over 900-4100 Hz (1601 lines), 2 % noise, the steel tube's modes
    (those above the band too) in the FRFs: identified within the issue's 30 s (the
    refinement on the full residual took 66 s here)."""
    import time

    from thinwall_cli.part.frf import identify

    frfs = simulated_frfs(steel_tube, REFERENCES, np.arange(900.0, 4100.0001, 2.0), noise=0.02, seed=1)
    assert frfs.data.shape == (108, 1601)
    start = time.perf_counter()
    identify(frfs, STEEL_BAND, 18)
    assert time.perf_counter() - start < 30.0


def _fe_groups(part, band, references):
    """The FE modes in ``band`` as the tap test can see them: modes within 0.5 % of each
    other are one pole; a pole is seen when its peak receptance φ²/ω² reaches 0.5 % of the
    largest in the band; its multiplicity is the rank of its rows at the references."""
    f = part.omega / (2 * np.pi)
    inside = np.flatnonzero((f >= band[0]) & (f <= band[1]))
    groups = [[inside[0]]]
    for r in inside[1:]:
        (groups[-1].append(r) if f[r] < f[groups[-1][-1]] * 1.005 else groups.append([r]))
    peak = np.array([np.max(part.tool[:, g] ** 2 / part.omega2[g]) for g in groups])
    out = []
    for g, p in zip(groups, peak):
        s = np.linalg.svd(part.tool[list(references)][:, g], compute_uv=False)
        out.append((float(np.mean(f[g])), float(np.mean(part.damping_ratio[g])), int(np.sum(s > 0.05 * s[0])),
                    bool(p > 0.005 * peak.max())))
    return out


def test_a_strong_mode_above_the_band_does_not_take_a_pole_from_it(steel_tube):
    """The steel tube's n = 4 pair at 4272 Hz, 4 % above the band and its strongest modes:
    the residual terms cannot fit it, and the refinement took the 3656 Hz pair's pole out
    of the band for it (one pole at 4286 Hz of multiplicity 3, the 3656 Hz pair lost). Now
    that pole stays in the fit outside the band and the start it left is refined again:
    every FE pole seen in the band is identified within 0.1 % in frequency and 5 % in
    damping, with the multiplicity of its rows at the references, nothing else."""
    from thinwall_cli.part.frf import identify

    frfs = simulated_frfs(steel_tube, REFERENCES, np.arange(900.0, 4100.0001, 2.0), noise=0.02, seed=0)
    ident = identify(frfs, STEEL_BAND, 18)
    f_id = np.unique(np.round(ident.part.omega / (2 * np.pi), 6))
    z_id = [ident.part.damping_ratio[np.argmin(np.abs(ident.part.omega / (2 * np.pi) - f))] for f in f_id]
    seen = [g for g in _fe_groups(steel_tube, STEEL_BAND, REFERENCES) if g[3]]
    assert len(seen) == f_id.size == len(ident.multiplicity[ident.multiplicity > 0]) == 6, (seen, f_id)
    for (f, z, rank, _), fi, zi, m in zip(seen, f_id, z_id, ident.multiplicity[ident.multiplicity > 0]):
        assert abs(fi / f - 1) < 1e-3 and abs(zi / z - 1) < 0.05 and m == rank, (f, fi, z, zi, rank, m)
    above = steel_tube.omega[steel_tube.omega > 2 * np.pi * STEEL_BAND[1]] / (2 * np.pi)
    assert ident.outside_hz.size and abs(ident.outside_hz[0] / above[0] - 1) < 0.01, ident.outside_hz


def test_every_pole_the_chart_holds_starts_the_refinement(steel_tube):
    """The steel tube from references at tool positions 1, 5, 8 (seed 0): the 3344 Hz mode's
    stable poles spread over 0.8 % (3322-3348 Hz); a left-to-right sweep of 0.5 % cut them
    into two clusters too thin to count, the mode had no start and the refinement took the
    3181 Hz pole for it (κ_crit 3.2 % off). Each FE pole seen in the band now has a start
    within 0.5 %, and nothing else does."""
    from thinwall_cli.part.frf import identify, resampled, stabilisation

    refs = (0, 4, 7)
    frfs = simulated_frfs(steel_tube, refs, np.arange(900.0, 4100.0001, 2.0), noise=0.02, seed=0)
    seen = np.array([g[0] for g in _fe_groups(steel_tube, STEEL_BAND, refs) if g[3]])
    # a bootstrap sample of it (the model's FRFs with 2.5 % noise): the 3344 Hz mode's poles
    # are stable in frequency at 15 orders, in damping (5 %) too at 8 only, below the
    # quarter of 40 orders: the starts count poles stable in frequency
    again = resampled(identify(frfs, STEEL_BAND, 18), 1000)
    for data in (frfs, again):
        starts = np.array([s[0] for s in stabilisation(data, STEEL_BAND, 40).starts])
        assert starts.size == seen.size and np.all(np.abs(starts / seen - 1) < 0.005), (starts, seen)


def test_a_mode_the_chart_misses_is_found_in_what_the_fit_leaves(steel_tube):
    """The steel tube's tap test at 4 % noise (references 1, 5, 8, seed 1), its chart without
    the start of the 3344 Hz mode (a chart that holds a mode at too few orders for a start,
    as in 1 of 80 bootstrap samples at 2.5 %: whether one sample's chart holds it turns on
    the last digits of the FRFs). The chart of the residual FRFs after the first refinement
    holds it: every FE pole seen is identified within 0.5 %, with its FE multiplicity."""
    import dataclasses

    from thinwall_cli.part.frf import identify, stabilisation

    refs = (0, 4, 7)
    sample = simulated_frfs(steel_tube, refs, np.arange(900.0, 4100.0001, 2.0), noise=0.04, seed=1)
    seen = [g for g in _fe_groups(steel_tube, STEEL_BAND, refs) if g[3]]
    chart = stabilisation(sample, STEEL_BAND, 40)
    chart = dataclasses.replace(chart, starts=tuple(s for s in chart.starts if abs(s[0] / 3344.0 - 1) > 0.01))
    assert len(chart.starts) < len(seen)
    ident = identify(sample, STEEL_BAND, 18, chart=chart)
    f_id = np.unique(np.round(ident.part.omega / (2 * np.pi), 6))
    assert f_id.size == len(seen) and [g[2] for g in seen] == list(ident.multiplicity[ident.multiplicity > 0])
    assert all(abs(fi / g[0] - 1) < 0.005 for fi, g in zip(f_id, seen)), (f_id, seen)


def test_more_modes_kept_than_a_tap_test_gives_fail_when_the_case_is_loaded(tube, tmp_path, monkeypatch):
    """`modes.keep` above the modes identified is a case error naming the case file, the key
    and its line, what the FRFs give and what was asked (exit code 2), when the case is
    loaded (`validate`), not after the lobes' stage has built the part. Above what the
    stabilisation chart can give at all (stable poles × references) it fails before the
    refinement runs."""
    from thinwall_cli.part import frf

    frfs = simulated_frfs(tube[1].part.truncate(7), REFERENCES, LINES, noise=0.02, seed=2)
    uff = write_uff(tmp_path / "tap.uff", frfs, range(1, 19), range(101, 119))
    path = _tap_case(tmp_path, uff.name)
    n = build_workpiece(load_case(path).case).part.n_modes
    path.write_text(path.read_text().replace("keep: 6", f"keep: {n + 1}"))
    line = 1 + next(i for i, t in enumerate(path.read_text().splitlines()) if t.strip().startswith("keep:"))
    msg = _error(path)
    assert f"tap.yaml: modes.keep (line {line}): expected at most the {n} modes identified from tap.uff in 30-140 Hz; " \
           f"found {n + 1}" in msg, msg
    out = CliRunner().invoke(main, ["validate", str(path)])
    assert out.exit_code == 2 and "modes.keep" in out.output
    poles = len(frf.stabilisation(frfs, (30.0, 140.0), 40).starts)

    def no_fit(*args, **kwargs):
        raise AssertionError("the refinement ran")

    monkeypatch.setattr(frf, "_refined_poles", no_fit)
    path.write_text(path.read_text().replace(f"keep: {n + 1}", f"keep: {3 * poles + 1}"))
    msg = _error(path)
    assert f"modes.keep (line {line}): expected at most {3 * poles} modes (the {poles} stable poles" in msg, msg


def test_a_pair_whose_partner_has_nodes_at_every_reference_is_warned(steel_tube, tube):
    """The steel tube's n = 3 pair at 2212/2218 Hz: references at tool positions 1, 4, 7
    (0°, 60°, 120°: 3 · 60° = 180°) sit on the nodes of one combination of the pair, so the
    pole is seen once and the model lacks a mode: κ_crit off by more than 1 %. That is
    warned, with a tool position where the FE pair's rows at the references and there have
    rank 2. References at positions 1, 5, 8 (the docs' advice) see every FE pole with its
    FE multiplicity, give κ_crit within 0.2 % of the FE in-band modes' at 3 speeds (+0.2 …
    +0.4 % before a pole started above the band for its strong n = 4 pair), and no warning;
    nor has the shipped tap test of the fig 4.1 tube one."""
    from thinwall_cli.part.build import pair_warnings
    from thinwall_cli.part.frf import blind_waves, identify, unseen_partners
    from thinwall_cli.part.modes import PartModes

    f = steel_tube.omega / (2 * np.pi)
    inside = np.flatnonzero((f >= STEEL_BAND[0]) & (f <= STEEL_BAND[1]))
    fe = PartModes(steel_tube.omega2[inside], steel_tube.damping_ratio[inside], steel_tube.tool[:, inside],
                   None, steel_tube.angle_deg)
    pair = inside[np.abs(f[inside] / 2215.0 - 1) < 0.005]
    waves = int(np.argmax(np.abs(np.fft.rfft(steel_tube.tool[:, pair[0]]))))
    assert pair.size == 2 and waves == 3 and blind_waves(steel_tube.angle_deg, REFERENCES) == (3, 6)
    scan = KappaScan(4e7, 1e3, 40, 1e-4, crossings="first")
    rpms = (1000.0, 3000.0, 6000.0)
    k_fe = np.array([speed_result(Exact(tube_plant(fe, fe.tool, None, None)), r, scan).kappa_crit for r in rpms])
    lines = np.arange(900.0, 4100.0001, 2.0)
    errors = {}
    for refs in (REFERENCES, (0, 4, 7)):
        ident = identify(simulated_frfs(steel_tube, refs, lines, noise=0.02, seed=0), STEEL_BAND, 18)
        part = ident.part
        k = np.array([speed_result(Exact(tube_plant(part, part.tool, None, None)), r, scan).kappa_crit for r in rpms])
        errors[refs] = np.abs(k / k_fe - 1)
        unseen = unseen_partners(ident)
        if refs == REFERENCES:
            assert [u.waves for u in unseen] == [3] and abs(unseen[0].frequency_hz / f[pair].mean() - 1) < 0.005
            rows = steel_tube.tool[list(refs) + [unseen[0].positions[0]]][:, pair]
            s = np.linalg.svd(rows, compute_uv=False)
            assert s[1] > 0.2 * s[0], s
            msg = pair_warnings(ident)
            assert len(msg) == 1 and "2213.8 Hz mode (3 waves around" in msg[0] and "tool positions 1, 4, 7" in msg[0]
        else:
            assert unseen == [] and pair_warnings(ident) == []
            seen = [g for g in _fe_groups(steel_tube, STEEL_BAND, refs) if g[3]]
            assert [g[2] for g in seen] == list(ident.multiplicity[ident.multiplicity > 0])
    assert errors[REFERENCES].max() > 0.01 and errors[(0, 4, 7)].max() < 0.002, errors
    assert unseen_partners(build_workpiece(load_case(CONFIGS / "examples" / "tap_test.yaml").case).identification) == []


def test_a_mesh_clamped_by_a_named_set_and_contacted_at_listed_points(tube, tmp_path):
    """Abaqus NSET / ELSET clamps (the generated tube's jaw nodes; the nodes of its first
    element row's cells) and a contact path given as points (the generated tool points): the
    generated tube's clamp and modal rows back."""
    import meshio
    from skfem.io.meshio import to_meshio

    work = tube[1]
    m = to_meshio(work.mesh.skfem_mesh, encode_cell_data=False)
    row = np.arange(18)  # the chuck-end element row (axial index 0)
    m.point_sets = {"jaws": work.fixed_nodes}
    m.cell_sets = {"chuck_row": [row]}
    meshio.write(tmp_path / "t.inp", m)
    points = [[float(v) for v in c.tool_point] for c in work.contacts]
    got = build_workpiece(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", "t.inp", clamp={"group": "jaws"},
                                               contact={"points": points})).case)
    assert np.array_equal(got.fixed_nodes, work.fixed_nodes)
    assert np.max(np.abs(got.part.tool - work.part.tool)) < 1e-10 * np.abs(work.part.tool).max()
    ring = build_workpiece(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", "t.inp", clamp={"group": "chuck_row"})).case)
    assert np.array_equal(ring.fixed_nodes, np.unique(work.mesh.cells[row]))
    msg = _error(_mesh_case(tmp_path, "paper/fig_4_1.yaml", "t.inp", clamp={"group": "jaws", "jaws": 3}))
    assert "clamp" in msg and "a clamp group replaces the jaws: jaws would be ignored" in msg, msg
    with pytest.raises(CaseError, match="a named set 'chuck'.*found the sets chuck_row, jaws"):
        build_workpiece(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", "t.inp", clamp={"group": "chuck"})).case)
    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_1.yaml").read_text())
    data["contact"] = {"points": points}
    (tmp_path / "gen.yaml").write_text(yaml.safe_dump(data))
    assert "gen.yaml: contact.points" in _error(tmp_path / "gen.yaml")


def test_cli_export_mesh_then_a_mesh_case(tmp_path):
    run = CliRunner().invoke(main, ["modes", str(CONFIGS / "paper" / "fig_4_1.yaml"), "--out", str(tmp_path), "--no-plots"])
    assert run.exit_code == 0, run.output
    out = CliRunner().invoke(main, ["export", str(tmp_path / "fig_4_1.h5"), "--mesh", str(tmp_path / "t.msh")])
    assert out.exit_code == 0 and (tmp_path / "t.msh").exists(), out.output
    work = build_workpiece(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", "t.msh")).case)
    assert np.array_equal(work.part.omega2, read_result(tmp_path / "fig_4_1.h5")["modes"]["omega2"])
    bad = CliRunner().invoke(main, ["export", str(tmp_path / "fig_4_1.h5"), "--mesh", str(tmp_path / "t.xyz")])
    assert bad.exit_code == 2 and "--mesh" in bad.output and not (tmp_path / "t.xyz").exists()


def test_the_shipped_gmsh_mesh_clamped_by_its_physical_group(tmp_path):
    """configs/examples/parts/ringed_tube.msh has the physical group "chuck" (the end face z = 0):
    clamp.group selects exactly the nodes on that face."""
    from thinwall_cli.part.build import mesh_part

    path = CONFIGS / "examples" / "parts" / "ringed_tube.msh"
    mesh, fixed, hits = mesh_part(load_case(_mesh_case(tmp_path, "examples/mesh_part.yaml", path, clamp={"group": "chuck"})).case)
    on_face = np.flatnonzero(np.abs(mesh.points[:, 2]) < 1e-12)
    assert fixed.size > 100 and np.array_equal(fixed, on_face)


def test_uff_accelerance_and_reversed_directions_are_read_as_receptance(tube, tmp_path):
    """The same FRFs written as accelerance (ordinate type 12) with the response direction
    reversed (-2, the data negated) read back as the receptances; an unknown ordinate type
    (0) is refused."""
    import pyuff

    frfs = simulated_frfs(tube[1].part.truncate(7), (0,), LINES)
    w = 2 * np.pi * frfs.frequency_hz
    path = tmp_path / "acc.uff"
    uff = pyuff.UFF(str(path))
    for k in range(len(frfs.face)):
        node = frfs.position[k] + (1 if frfs.face[k] == "tool" else 101)
        uff.write_sets(pyuff.prepare_58(binary=0, func_type=4, rsp_node=int(node), rsp_dir=-2, ref_node=1, ref_dir=2,
                                        ordinate_spec_data_type=12, orddenom_spec_data_type=13, abscissa_spec_data_type=18,
                                        data=(w ** 2) * frfs.data[k],  # -(-w² H)
                                        x=frfs.frequency_hz), mode="add")
    back = read_uff(path, range(1, 19), range(101, 119))
    assert np.allclose(back.data, frfs.data, rtol=1e-10, atol=0)
    raw = pyuff.UFF(str(path)).read_sets()
    bad = tmp_path / "unknown.uff"
    out = pyuff.UFF(str(bad))
    for s in raw:
        out.write_sets(pyuff.prepare_58(binary=0, func_type=4, rsp_node=int(s["rsp_node"]), rsp_dir=2,
                                        ref_node=int(s["ref_node"]), ref_dir=2, ordinate_spec_data_type=0,
                                        orddenom_spec_data_type=13, abscissa_spec_data_type=18,
                                        data=s["data"], x=s["x"]), mode="add")
    with pytest.raises(FrfFileError, match="ordinate type 0"):
        read_uff(bad, range(1, 19), range(101, 119))


def test_the_receptance_check_shows_a_flexible_tool(tube):
    from thinwall_cli.case.schema import ToolSection
    from thinwall_cli.results.layout import frf_check

    case, work = tube
    tooled = case.model_copy(update={"tool": ToolSection(modes=[{"frequency_hz": 60.0, "damping_ratio": 0.03,
                                                                 "stiffness": 2e5}])})
    g = frf_check(work, tooled)
    assert g["tool_receptance_real"][0] == pytest.approx(1 / 2e5, rel=1e-12) and g["tool_receptance_imag"][0] == 0
    assert g["frequency_hz"][-1] == pytest.approx(2 * work.kept_modes.omega[-1] / (2 * np.pi))  # the wall's top
    assert "tool_receptance_real" not in frf_check(work, case)


def test_named_sets_as_real_tools_write_them(tube, tmp_path):
    """Gmsh 2.2 physical groups (no cell sets: field_data names and gmsh:physical tags) clamp
    as Gmsh 4 ones do; an Abaqus set written upper-case (as the CAE writes it) is found by
    its name in any case; a set that exists but is empty is said to be empty."""
    import meshio
    from skfem.io.meshio import to_meshio

    from thinwall_cli.part.mesh_file import group_nodes, read_mesh

    work = tube[1]
    m = to_meshio(work.mesh.skfem_mesh, encode_cell_data=False)
    row = np.arange(18)  # the chuck-end element row
    tags = np.ones(len(m.cells[0].data), dtype=int)
    tags[row] = 2
    g22 = meshio.Mesh(m.points, m.cells, cell_data={"gmsh:physical": [tags], "gmsh:geometrical": [tags]},
                      field_data={"part": np.array([1, 3]), "chuck_row": np.array([2, 3])})
    meshio.write(tmp_path / "t22.msh", g22, file_format="gmsh22", binary=False)
    mesh = read_mesh(tmp_path / "t22.msh")
    assert np.array_equal(np.sort(mesh.points[group_nodes(mesh, "chuck_row")], axis=0),
                          np.sort(work.mesh.points[np.unique(work.mesh.cells[row])], axis=0))
    m.point_sets = {"JAWS": work.fixed_nodes, "EMPTY": np.zeros(0, dtype=int)}
    meshio.write(tmp_path / "t.inp", m)
    got = build_workpiece(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", "t.inp", clamp={"group": "jaws"})).case)
    assert np.array_equal(got.fixed_nodes, work.fixed_nodes)
    with pytest.raises(CaseError, match="nodes in the named set 'EMPTY'; found the set exists but is empty"):
        build_workpiece(load_case(_mesh_case(tmp_path, "paper/fig_4_1.yaml", "t.inp", clamp={"group": "EMPTY"})).case)


def test_20_node_bricks_round_trip_and_converge_with_the_27_node_ones(tmp_path):
    """The generated aluminium tube's hex27 mesh written with its 20 serendipity nodes only,
    as Abaqus C3D20R and as Gmsh 20-node hexahedra: both read back to the same part, whose
    modes approach the hex27 ones as the mesh is refined (4 × 18: within 3 %; 8 × 36: the
    gap at least halved, within 1.1 %)."""
    import meshio
    from skfem.io.meshio import to_meshio

    from thinwall_cli.part.build import refined_case

    case = load_case(CONFIGS / "examples" / "alu_tube.yaml").case
    gaps = []
    for c in (case, refined_case(case, 2)):
        work = build_workpiece(c)
        m = to_meshio(work.mesh.skfem_mesh, encode_cell_data=False)
        h20 = meshio.Mesh(m.points, [("hexahedron20", m.cells[0].data[:, :20])])
        meshio.write(tmp_path / "t.inp", h20)
        text, n = re.subn(r"(?i)type=C3D20\w*", "TYPE=C3D20R", (tmp_path / "t.inp").read_text())
        assert n == 1
        (tmp_path / "t.inp").write_text(text)
        meshio.write(tmp_path / "t.msh", h20, file_format="gmsh")
        parts = [build_workpiece(load_case(_mesh_case(tmp_path, "examples/alu_tube.yaml", tmp_path / name)).case)
                 for name in ("t.inp", "t.msh")]
        assert parts[0].mesh.element == "hex20"
        assert np.allclose(parts[0].part.omega2, parts[1].part.omega2, rtol=1e-10)
        f20, f27 = np.sqrt(parts[0].part.omega2[:7]), np.sqrt(work.part.omega2[:7])
        gaps.append(np.abs(f20 / f27 - 1).max())
    assert gaps[0] < 0.03 and gaps[1] < 0.011 and gaps[1] < gaps[0] / 2, gaps


ABAQUS_CAE = """*Heading
*Part, name=TUBE
*Node
      1,           0.,           0.,           0.
      2,           1.,           0.,           0.
      3,           1.,           1.,           0.
      4,           0.,           1.,           0.
      5,           0.,           0.,           1.
      6,           1.,           0.,           1.
      7,           1.,           1.,           1.
      8,           0.,           1.,           1.
*Element, type={element}
1, 1, 2, 3, 4, 5, 6, 7, 8
*Nset, nset=CHUCK
 1, 2, 3, 4
*End Part
*Assembly, name=Assembly
*Instance, name=TUBE-1, part=TUBE
*End Instance
*Node
      1,          0.5,          0.5,           2.
*Nset, nset=RP-1
 1,
*Surface, type=NODE, name=RP-1_CNS_, internal
RP-1, 1.
*End Assembly
"""


def test_an_abaqus_input_as_the_cae_writes_it(tmp_path):
    """A reference point in the assembly (its node, set and surface) is left out, not read over
    the part's nodes; C3D4H is refused in Abaqus' words with the reason and the kinds read."""
    from thinwall_cli.part.mesh_file import read_mesh

    (tmp_path / "rp.inp").write_text(ABAQUS_CAE.format(element="C3D8R"))
    mesh = read_mesh(tmp_path / "rp.inp")
    assert mesh.n_nodes == 8 and sorted(mesh.groups) == ["CHUCK"]
    assert np.allclose(np.sort(mesh.groups["CHUCK"][:, 2]), 0.0)
    (tmp_path / "h.inp").write_text(ABAQUS_CAE.format(element="C3D4H").replace("1, 1, 2, 3, 4, 5, 6, 7, 8", "1, 1, 2, 3, 5"))
    with pytest.raises(MeshFileError, match=r"kinds C3D8/C3D8R, C3D20/C3D20R, C3D10; found C3D4/C3D4H: linear "
                                            r"tetrahedra lock in bending"):
        read_mesh(tmp_path / "h.inp")


def test_the_stages_of_a_command_share_one_solved_part(tmp_path):
    """`thinwall run` builds the part for its modes and its lobes stage: the second build is
    the first one (a mesh solved once); a changed part file is solved again."""
    case = load_case(CONFIGS / "paper" / "fig_4_1.yaml").case
    assert build_workpiece(case) is build_workpiece(case)
    work = build_workpiece(case)
    path = _mesh_case(tmp_path, "paper/fig_4_1.yaml", _write_mesh(work.mesh.skfem_mesh, tmp_path / "t.msh"))
    first = build_workpiece(load_case(path).case)
    assert build_workpiece(load_case(path).case) is first
    skm = work.mesh.skfem_mesh
    _write_mesh(type(skm)(skm.p * np.array([[1.0], [1.0], [1.01]]), skm.t), tmp_path / "t.msh")  # a longer tube
    again = build_workpiece(load_case(path).case)
    assert again is not first and again.part.omega2[0] < first.part.omega2[0]


def test_an_analysers_accelerance_from_0_hz_identifies_as_the_band_alone(tube, tmp_path):
    """Lines from 0 Hz, as every analyser exports them, in accelerance (the receptance is not
    finite at 0 Hz): the identification uses the band's lines only, and gives the modes of
    the same FRFs written over the band alone, to the last digit."""
    import pyuff

    from thinwall_cli.part.frf import identify, read_uff, simulated_frfs, write_uff

    part = tube[1].part.truncate(7)
    full = np.arange(0.0, 140.0001, 0.2)
    frfs = simulated_frfs(part, (0, 2, 5), full, noise=0.01)
    path = tmp_path / "acc.uff"
    uff = pyuff.UFF(str(path))
    w = 2 * np.pi * frfs.frequency_hz
    for k in range(len(frfs.face)):
        node = frfs.position[k] + (1 if frfs.face[k] == "tool" else 101)
        uff.write_sets(pyuff.prepare_58(binary=0, func_type=4, rsp_node=int(node), rsp_dir=2, ref_node=int(frfs.reference[k] + 1),
                                        ref_dir=2, ordinate_spec_data_type=12, orddenom_spec_data_type=13,
                                        abscissa_spec_data_type=18, data=-(w ** 2) * frfs.data[k], x=frfs.frequency_hz),
                       mode="add")
    band = full >= 30.0 - 1e-9
    trimmed = dataclasses.replace(frfs, frequency_hz=full[band], data=frfs.data[:, band])
    write_uff(tmp_path / "band.uff", trimmed, range(1, 19), range(101, 119))
    a = identify(read_uff(path, range(1, 19), range(101, 119)), (30, 140), 18)
    b = identify(read_uff(tmp_path / "band.uff", range(1, 19), range(101, 119)), (30, 140), 18)
    assert a.part.n_modes == b.part.n_modes >= 6
    assert np.allclose(a.part.omega2, b.part.omega2, rtol=1e-9)


def test_a_mesh_in_mm_read_as_metres_or_off_its_axis_is_refused(tmp_path):
    """The shipped ringed tube written in mm but read as metres: "did you mean units: mm?";
    moved 20 mm off the axis: the origin that puts it back, which then reads as the original."""
    import meshio

    src = CONFIGS / "examples" / "parts" / "ringed_tube.msh"
    m = meshio.read(src)
    same = {"point_data": m.point_data, "cell_data": m.cell_data, "field_data": m.field_data, "cell_sets": m.cell_sets}
    mm = meshio.Mesh(m.points * 1e3, m.cells, **same)
    meshio.write(tmp_path / "mm.msh", mm, file_format="gmsh")
    msg = _error(_mesh_case(tmp_path, "examples/mesh_part.yaml", tmp_path / "mm.msh"))
    assert "workpiece.units" in msg and "did you mean `units: mm`?" in msg, msg
    off = meshio.Mesh(m.points + np.array([0.02, 0.0, 0.0]), m.cells, **same)
    meshio.write(tmp_path / "off.msh", off, file_format="gmsh")
    msg = _error(_mesh_case(tmp_path, "examples/mesh_part.yaml", tmp_path / "off.msh"))
    assert "workpiece.origin" in msg and "did you mean `origin: [0.02, 0, 0]`?" in msg, msg
    case = load_case(_mesh_case(tmp_path, "examples/mesh_part.yaml", tmp_path / "off.msh", workpiece={
        "source": "mesh", "file": str(tmp_path / "off.msh"), "origin": [0.02, 0.0, 0.0]})).case
    from thinwall_cli.part.mesh_file import read_mesh

    back, ref = read_mesh(tmp_path / "off.msh", origin=case.workpiece.origin), read_mesh(src)
    assert np.allclose(back.points, ref.points, atol=1e-12)


@pytest.mark.parametrize("config", ["paper/fig_4_1.yaml", "examples/alu_tube.yaml"])
def test_a_mesh_file_refined_once_is_the_same_part_on_nested_spaces(tmp_path, config):
    """`refined_mesh` (each element split into 8, the new nodes on the parent's map): the
    quadratic geometry keeps its volume (skfem's own refinement of a quadratic mesh does
    not), and with the whole chuck-end face clamped the coarse space lies in the fine one,
    so by Rayleigh-Ritz every fine eigenvalue is at most the coarse one."""
    import skfem

    from thinwall_cli.part.build import mesh_workpiece
    from thinwall_cli.part.mesh_file import read_mesh, refined_mesh

    gen = build_workpiece(load_case(CONFIGS / config).case)
    face = {"jaws": 1, "first_jaw_deg": 0.0, "jaw_width_deg": 360.0, "length_fraction": 1e-6}
    case = load_case(_mesh_case(tmp_path, config, _write_mesh(gen.mesh.skfem_mesh, tmp_path / "t.msh"),
                                clamp=face)).case
    coarse = read_mesh(case.workpiece.file)
    fine = refined_mesh(coarse)
    assert fine.skfem_mesh.t.shape[1] == 8 * coarse.skfem_mesh.t.shape[1]

    def volume(m):
        return skfem.Basis(m, m.elem(), intorder=6).dx.sum()

    assert volume(fine.skfem_mesh) == pytest.approx(volume(coarse.skfem_mesh), rel=1e-13)
    if isinstance(coarse.skfem_mesh, skfem.MeshHex2):
        naive = coarse.skfem_mesh.refined()
        assert abs(volume(naive) / volume(coarse.skfem_mesh) - 1) > 1e-6
    w2_coarse = mesh_workpiece(case).part.omega2[:case.modes.keep]
    w2_fine = mesh_workpiece(case, fine).part.omega2[:case.modes.keep]
    assert np.all(w2_fine <= w2_coarse * (1 + 1e-10)) and np.any(w2_fine < w2_coarse * (1 - 1e-4))


def test_lobes_on_a_mesh_file_carry_the_error_estimate_of_its_refinement(tmp_path):
    gen = build_workpiece(load_case(CONFIGS / "paper/fig_4_1.yaml").case)
    lobes = {"variants": ["no_arm"], "speed": {"start": 1000, "stop": 1400, "count": 3},
             "kappa": {"max": 6.0e5, "min": 1.0e2}, "trace": "none"}
    path = _mesh_case(tmp_path, "paper/fig_4_1.yaml", _write_mesh(gen.mesh.skfem_mesh, tmp_path / "t.msh"),
                      lobes=lobes)
    r = CliRunner().invoke(main, ["lobes", str(path), "--out", str(tmp_path / "o"), "--no-plots"])
    assert r.exit_code == 0, r.output
    a = read_result(tmp_path / "o" / "meshed.h5", "lobes/no_arm")["@attrs"]
    assert a["mesh_error_method"] == "finer" and a["mesh_refined"].startswith("every element of t.msh split into 8")
    assert a["mesh_error_estimate"] > 0.01 and "warning: lobes no_arm: the absolute limit is estimated" in r.output


def test_reading_a_gmsh_file_prints_nothing_on_standard_output(capsys):
    """meshio prints every format it tries and fails for .msh (an empty line for ANSYS):
    the summary on standard output starts with the summary."""
    from thinwall_cli.part.mesh_file import read_mesh

    read_mesh(CONFIGS / "examples" / "parts" / "ringed_tube.msh")
    assert capsys.readouterr().out == ""


def test_lobes_from_a_tap_test_carry_the_spread_of_its_noise_and_a_conservative_limit(tube, tmp_path):
    """Bootstrap identifications of the FE tube's noisy tap test (`studies.identification`):
    the band of the absolute limit brackets the reported one's neighbourhood, the
    conservative value is the band's lower end or the reported limit, and it is at or below
    the FE part's own limit there (the truth the FRFs were made from) to 0.3 %."""
    case, work = tube
    frfs = simulated_frfs(work.part.truncate(7), REFERENCES, LINES, noise=0.02, seed=0)
    uff = write_uff(tmp_path / "tap.uff", frfs, range(1, 19), range(101, 119))
    data = yaml.safe_load(_tap_case(tmp_path, uff.name).read_text())
    data["lobes"] = {"variants": ["no_arm"], "speed": {"start": 1000, "stop": 1050, "count": 3},
                     "kappa": {"max": 6.0e5, "min": 1.0e2}, "trace": "none"}
    data["checks"] = {"identification_samples": 4}
    path = tmp_path / "tap.yaml"
    path.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["lobes", str(path), "--out", str(tmp_path / "o"), "--no-plots"])
    assert r.exit_code == 0, r.output
    t = read_result(tmp_path / "o" / "tap.h5", "lobes/no_arm")
    a = t["@attrs"]
    lo, hi = a["identification_band_kappa"]
    reported = np.nanmin(t["kappa_crit"])
    assert a["identification_samples"] == 4 and lo <= hi and hi / lo - 1 < 0.02
    assert a["identification_conservative_kappa"] == min(lo, reported)
    rpm = t["speed_rpm"][np.nanargmin(t["kappa_crit"])]
    fe = speed_result(Exact(tube_plant(work.part.truncate(7), work.part.truncate(7).tool, None, None)), rpm,
                      KappaScan(6e5, 1e2, 40, 1e-4, crossings="first")).kappa_crit
    assert a["identification_conservative_kappa"] <= fe * 1.003, (a["identification_conservative_kappa"], fe)
    assert "tap test: over 4 bootstrap identifications" in r.output
