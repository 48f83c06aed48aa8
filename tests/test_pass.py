"""The pass along the bore: stations of the in-process part, the pass map, the programme and
the form, against references we did not write (the lobes command, a tube meshed thinner
from the start, the static deflection, a time integration of the forced plant)."""
import numpy as np
import pytest
from click.testing import CliRunner
from scipy.integrate import solve_ivp

from thinwall_cli.cli import main
from thinwall_cli.methods.boundary import KappaScan, boundary_at_speed
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.methods.form import periodic_form
from thinwall_cli.part.build import build_workpiece
from thinwall_cli.part.files import parse_case
from thinwall_cli.part.stations import pass_stations, station_workpiece
from thinwall_cli.plant.adapters import arm_of, plant_variant
from thinwall_cli.results.store import read_result
from thinwall_cli.studies.passes import programme

ALU = """
name: {name}
tube: {{inner_radius: {ri}, thickness: {t}, length: 0.12}}
material: {{density: 2700, youngs_modulus: 7.0e10, poisson_ratio: 0.33}}
mesh: {{axial: 4, circumferential: 18, radial: 1, element: hex27}}
clamp: {{jaws: 3, first_jaw_deg: -50, jaw_width_deg: 20, length_fraction: 0.25}}
contact: {{distance_from_free_end: {contact}}}
modes: {{compute: 10, keep: 7}}
damping: {{ratio: 0.02}}
arm: {{m2: 20.0, K3: 1.0e6, C3: 447.2, m3: 0.5, K4: 5.0e6, C4: 158.1, K2: 5.0e3, C2: 5.0}}
cutting: {{overlap: 1.0, specific_force: aluminium_7075, static_force: 100.0}}
lobes:
  variants: [no_arm, passive_arm]
  speed: {{start: 3000, stop: 5000, count: 3}}
  kappa: {{max: 4.0e6, min: 1.0e3}}
  trace: none
"""


def alu(name="alu", ri=0.04, t=0.003, contact=0.015, extra=""):
    return ALU.format(name=name, ri=ri, t=t, contact=contact) + extra


def write(tmp_path, text, name):
    p = tmp_path / f"{name}.yaml"
    p.write_text(text)
    return p


def test_a_one_station_pass_equals_the_lobes_command_to_the_last_digit(tmp_path):
    """Depth 0, one station at the contact section's distance: the part of `thinwall lobes`."""
    case = write(tmp_path, alu(extra="pass: {stations: [0.015], depth: 0.0}\n"), "one")
    r = CliRunner().invoke(main, ["pass", str(case), "--out", str(tmp_path / "p"), "--no-plots", "--quiet"])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(main, ["lobes", str(case), "--out", str(tmp_path / "l"), "--no-plots", "--quiet"])
    assert r.exit_code == 0, r.output
    passed = read_result(tmp_path / "p" / "alu.h5", "pass/map")
    for variant in ("no_arm", "passive_arm"):
        lobes = read_result(tmp_path / "l" / "alu.h5", f"lobes/{variant}")
        for name in ("kappa_crit", "status", "certified", "chatter_frequency_hz", "crossings_checked_to"):
            assert np.array_equal(passed[variant][name][0], lobes[name], equal_nan=name != "status"), name
        assert np.array_equal(passed[variant]["b_lim_mm"][0], lobes["b_lim_mm"])


def test_a_station_machined_over_the_whole_length_is_the_thinner_tube():
    """The tool at the free end after a pass from the chuck end: the whole bore is 0.5 mm
    deeper, so the part is the tube of inner radius r_i + d and wall t - d."""
    d = 0.0005
    case = parse_case(alu(extra=f"pass: {{stations: [0.12, 0.0], depth: {d}}}\n"))
    st = pass_stations(case)[1]
    assert (st.distance, st.cut_from) == (0.0, 0.12)
    work = station_workpiece(case, st)
    thin_case = parse_case(alu(ri=0.04 + d, t=0.003 - d))
    thin = build_workpiece(thin_case.model_copy(update={"contact": thin_case.contact.model_copy(
        update={"distance_from_free_end": 0.0})}))  # the tool at the free end
    assert np.allclose(work.part.omega2, thin.part.omega2, rtol=1e-10, atol=0)
    scan = KappaScan(4e6, 1e3)
    for variant in ("no_arm", "passive_arm"):
        a = plant_variant(work, variant, arm_of(case))
        b = plant_variant(thin, variant, arm_of(case))
        for rpm in (3000.0, 4500.0):
            ka = boundary_at_speed(Exact(a), rpm, scan).kappa_crit
            kb = boundary_at_speed(Exact(b), rpm, scan).kappa_crit
            assert abs(ka / kb - 1) < 1e-12, (variant, rpm, ka, kb)


def test_stations_follow_the_cut_and_thin_the_wall():
    """A pass from the free end: the first mode of the in-process part moves from station to
    station, the wall near the tool is thinner than the nominal one, and the arm follows."""
    case = parse_case(alu(extra="pass: {start: 0.005, stop: 0.06, count: 3, depth: 0.0005, arm_offset: 0.002}\n"))
    stations = pass_stations(case)
    assert [s.distance for s in stations] == pytest.approx([0.005, 0.0325, 0.06])
    assert [s.arm_distance for s in stations] == pytest.approx([0.007, 0.0345, 0.062])
    works = [station_workpiece(case, s) for s in stations]
    row = works[2].mesh.locate(0.0, 0.12 - 0.03, 0.0)  # in the machined zone
    assert works[2].mesh.row_inner_radius(int(np.searchsorted(works[2].mesh.z_nodes, 0.09, "right") - 1)) == 0.0405
    assert row[0] >= 0
    f = [np.sqrt(w.part.omega2[2]) / (2 * np.pi) for w in works]
    assert len({round(x, 3) for x in f}) == 3  # the in-process part changes along the pass


def test_the_form_tends_to_the_static_deflection_at_low_speed():
    work = build_workpiece(parse_case(alu()))
    for variant in ("no_arm", "passive_arm"):
        plant = plant_variant(work, variant, arm_of(parse_case(alu())))
        static = np.array([plant.f[j] @ np.linalg.solve(-plant.A0[j], plant.e[j]) * 100.0
                           for j in range(plant.positions)])
        slow = periodic_form(plant, 0.0, 1.0, 60.0 / 0.01, 100.0)  # 0.01 rpm: each pass settles
        assert np.allclose(slow, static, rtol=1e-6), variant
        fast = periodic_form(plant, 0.0, 1.0, 60.0 / 6000, 100.0)
        assert not np.allclose(fast, static, rtol=1e-3)  # dynamics matter at speed


def test_the_form_is_the_steady_state_of_a_time_integration():
    """Integrate the forced plant from rest over revolutions until it repeats (an RK method
    of scipy, segment by segment) and read y at the middle of each segment."""
    case = parse_case(alu())
    plant = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
    rpm, F, kappa, mu = 4000.0, 100.0, 2e5, 0.5
    T = 60.0 / rpm
    P, tau = plant.positions, T / plant.positions
    x = np.zeros(plant.n)
    for _ in range(12):  # the slowest mode (the arm's) decays by e^-1 in well under two revolutions
        mids = []
        for j in range(P):
            A = plant.A0[j] - kappa * (1 - mu) * np.outer(plant.e[j], plant.f[j])
            sol = solve_ivp(lambda t, s, A=A, j=j: A @ s + plant.e[j] * F, (0, tau), x, method="DOP853",
                            rtol=1e-11, atol=1e-16, dense_output=True)
            mids.append(plant.f[j] @ sol.sol(tau / 2))
            x = sol.y[:, -1]
    form = periodic_form(plant, kappa, mu, T, F)
    assert np.allclose(form, mids, rtol=1e-6, atol=1e-6 * np.abs(form).max())


def test_the_programme_changes_speed_only_where_it_gains_more_than_the_threshold():
    # 6 stations x 3 speeds: speed 0 is best near the free end, speed 2 near the chuck
    k = np.array([[10, 5, 4], [10, 5, 4], [10, 5, 4], [4, 6, 12], [4, 6, 12], [4, 6, 12]], dtype=float)
    # one speed for the whole pass: speed 1 (min 5); split at 3: 10 and 12, both gain > 10 %
    assert programme(k, 0.1) == [(0, 2, 0, 10.0), (3, 5, 2, 12.0)]
    assert programme(k, 1.5) == [(0, 5, 1, 5.0)]  # a gain of 100 % is below the threshold
    flat = np.full((4, 3), 7.0)
    assert programme(flat, 0.0) == [(0, 3, 0, 7.0)]


def test_a_rerun_reuses_the_station_modes_and_the_map(tmp_path):
    case = write(tmp_path, alu(extra="pass: {start: 0.005, stop: 0.03, count: 2, depth: 0.0005, width: 0.0009}\n"),
                 "two")
    args = ["pass", str(case), "--out", str(tmp_path / "o"), "--no-plots"]
    first = CliRunner().invoke(main, args)
    assert first.exit_code == 0, first.output
    assert "2 solved, 0 from the result file" in first.output
    again = CliRunner().invoke(main, args[:-1])  # with the figure this time
    assert again.exit_code == 0, again.output
    assert (tmp_path / "o" / "alu_pass_map.png").stat().st_size > 10_000
    assert "0 solved, 2 from the result file" in again.output
    assert "resuming the pass map: 12 of 12 points done" in again.output
    assert "best single speed" in again.output and "form at" in again.output
    # the softer station (5 mm: b_lim 0.88 mm without the arm, 0.94 mm with it at 4000 rpm)
    assert "planned width of cut 0.9 mm at 4000 rpm: the (passive) arm is needed at stations 1 (5 mm)" in again.output


@pytest.mark.parametrize("extra, key", [
    ("pass: {stations: [0.01], depth: 0.003}\n", "pass.depth"),
    ("pass: {stations: [0.2]}\n", "pass.stations"),
    ("pass: {start: 0.01, stop: 0.05}\n", "pass"),
    ("pass: {stations: [0.01], arm: fixed, arm_offset: 0.01}\n", "pass.arm_offset"),
])
def test_a_pass_that_cannot_be_cut_is_refused_before_computing(tmp_path, extra, key):
    case = write(tmp_path, alu(extra=extra), "bad")
    r = CliRunner().invoke(main, ["pass", str(case), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert key in r.output
    assert not (tmp_path / "o").exists()


def test_an_imported_mesh_pass_moves_the_contact_on_the_one_part(tmp_path):
    """The generated tube written as a Gmsh file and read back as a mesh part: with depth 0
    the stations of the mesh pass are the generated pass's (the contact moving, the arm
    following 5 mm behind)."""
    import yaml

    from tests.conftest import CONFIGS
    from tests.test_workpiece import _mesh_case, _write_mesh

    gen_case = parse_case((CONFIGS / "paper" / "fig_4_1.yaml").read_text() +
                          "pass: {stations: [0.03, 0.12], arm_offset: 0.005}\n")
    nominal = build_workpiece(gen_case.model_copy(update={"machining_pass": None}))
    path = _mesh_case(tmp_path, "paper/fig_4_1.yaml", _write_mesh(nominal.mesh.skfem_mesh, tmp_path / "t.msh"))
    data = yaml.safe_load(path.read_text())
    data["pass"] = {"stations": [0.03, 0.12], "arm_offset": 0.005}
    data["lobes"] = yaml.safe_load((CONFIGS / "paper" / "fig_4_1.yaml").read_text())["lobes"]
    path.write_text(yaml.safe_dump(data))
    from thinwall_cli.part.files import load_case

    mesh_case = load_case(path).case
    for a, b in zip(pass_stations(gen_case), pass_stations(mesh_case)):
        g, m = station_workpiece(gen_case, a, nominal), station_workpiece(mesh_case, b)
        assert np.array_equal(g.part.omega2, m.part.omega2)
        for rows in ("tool", "arm"):
            x, y = getattr(g.part, rows), getattr(m.part, rows)
            assert np.max(np.abs(x - y)) < 1e-10 * np.abs(x).max(), rows


def test_the_active_arm_at_a_station_is_the_design_commands_controlled_limit(tmp_path):
    """With design.target_kappa: max, a one-station pass at the contact's distance gives the
    controlled limit `thinwall design` computes for the part (fig 4.3's case, one speed)."""
    import yaml

    from tests.conftest import CONFIGS

    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_3_limit.yaml").read_text())
    data["name"] = "limit"
    data["lobes"]["speed"] = {"start": 1100, "stop": 1100, "count": 1}
    for key in ("limit_r", "limit_substeps"):
        data["design"].pop(key)
    L = data["tube"]["length"]
    data["pass"] = {"stations": [L / 8], "width": 2e-5}
    path = tmp_path / "limit.yaml"
    path.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["pass", str(path), "--out", str(tmp_path / "p"), "--no-plots"])
    assert r.exit_code == 0, r.output
    assert "switch the active arm on at stations 1" in r.output
    d = CliRunner().invoke(main, ["design", str(path), "--out", str(tmp_path / "d"), "--no-plots"])
    assert d.exit_code == 0, d.output
    active = read_result(tmp_path / "p" / "limit.h5", "pass/active_arm")
    lim = read_result(tmp_path / "d" / "limit.h5", "lobes/controlled_limit")
    assert active["kappa_limit"][0] == lim["kappa_limit"][0, 0]
    assert active["uncontrolled_kappa_crit"][0] == lim["uncontrolled_kappa_crit"][0]


def test_a_one_station_pass_with_process_damping_equals_the_damped_lobes(tmp_path):
    """Process damping reaches the pass map: a one-station pass at the contact section's
    distance gives `thinwall lobes`'s damped table (not its regenerative twin)."""
    text = alu(extra="pass: {stations: [0.015]}\n").replace(
        "specific_force: aluminium_7075,", "specific_force: aluminium_7075, process_damping: {coefficient: 2.0e3},")
    text = text.replace("variants: [no_arm, passive_arm]", "variants: [no_arm]").replace(
        "speed: {start: 3000, stop: 5000, count: 3}", "speed: {start: 800, stop: 1000, count: 2}")
    text += "checks: {mesh_error: false}\n"
    case = write(tmp_path, text, "damped")
    for command in ("pass", "lobes"):
        r = CliRunner().invoke(main, [command, str(case), "--out", str(tmp_path / command), "--no-plots", "--quiet"])
        assert r.exit_code == 0, r.output
    passed = read_result(tmp_path / "pass" / "alu.h5", "pass/map/no_arm")
    damped = read_result(tmp_path / "lobes" / "alu.h5", "lobes/no_arm")
    plain = read_result(tmp_path / "lobes" / "alu.h5", "lobes/no_arm_regenerative")
    assert np.array_equal(passed["kappa_crit"][0], damped["kappa_crit"])
    assert np.all(damped["kappa_crit"] > plain["kappa_crit"])


def test_the_station_form_is_fig_4_4s_cut_surface_with_the_controller_off():
    """Fig 4.4's cut surface (`controllers.lqg.cut_surface`: the lifted closed loop's steady
    offset under F_c0, sensor read at the start of each pass) with a zero controller on the
    plant of the pass's station 0 at fig 4.3's contact: at κ = 0 the lift holds the force
    exactly, so the two agree to rounding; at κ > 0 the lift's semi-discretized delay term
    converges to the exact form at second order in the sub-steps."""
    from pathlib import Path

    from thinwall_cli.controllers.lifted import control_model
    from thinwall_cli.controllers.lqg import Controller, cut_surface

    text = (Path(__file__).resolve().parents[1] / "configs" / "paper" / "fig_4_3.yaml").read_text()
    length = parse_case(text).tube.length
    case = parse_case(text + f"pass: {{stations: [{length / 8}], depth: 0.0}}\n")
    plant = plant_variant(station_workpiece(case, pass_stations(case)[0]), "passive_arm", arm_of(case))
    rpm, force, mu, k = 1500.0, case.cutting.static_force, case.cutting.overlap, plant.positions
    for kappa in (0.0, 3e4):
        model = control_model(plant, max(kappa, 1.0), mu, rpm)
        off = Controller(np.zeros((1, 1)), np.zeros((1, k)), np.zeros((k, 1)), np.zeros((k, k)), 60.0 / rpm,
                         None, None, np.nan, np.nan, model)
        form = periodic_form(plant, kappa, mu, 60.0 / rpm, force, at=0.0)
        errors = [np.abs(cut_surface(plant, off, kappa, mu, rpm, force, m) - form).max() / np.abs(form).max()
                  for m in (4, 8, 16, 32)]
        if kappa == 0.0:
            assert max(errors) < 1e-12, errors
        else:
            ratios = np.array(errors[:-1]) / np.array(errors[1:])
            assert np.all((ratios > 3.5) & (ratios < 4.5)) and errors[-1] < 5e-5, errors
