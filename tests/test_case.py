"""Case-file validation through the CLI: every kind of bad input → exit 2, key path, nothing written."""
import re

import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.cli import main
from thinwall_cli.errors import CaseError
from thinwall_cli.part.files import parse_case

from .conftest import CONFIGS

GOOD = (CONFIGS / "paper" / "table_3_2.yaml").read_text()


def edited(edit):
    data = yaml.safe_load(GOOD)
    edit(data)
    return yaml.safe_dump(data, sort_keys=False)


def _set(path, value):
    def edit(d):
        *head, last = path
        for k in head:
            d = d[k]
        d[last] = value
    return edit


def _delete(path):
    def edit(d):
        *head, last = path
        for k in head:
            d = d[k]
        del d[last]
    return edit


BAD = {
    "missing key": (edited(_delete(("tube", "length"))), "tube.length", "missing"),
    "wrong type": (edited(_set(("material", "density"), "heavy")), "material.density", "'heavy'"),
    "negative length": (edited(_set(("tube", "length"), -0.3)), "tube.length", "-0.3"),
    "zero length": (edited(_set(("tube", "length"), 0)), "tube.length", "0"),
    "poisson 0.5": (edited(_set(("material", "poisson_ratio"), 0.5)), "material.poisson_ratio", "0.5"),
    "poisson above": (edited(_set(("material", "poisson_ratio"), 0.7)), "material.poisson_ratio", "0.7"),
    "unknown key": (edited(_set(("mesh", "elements"), 4)), "mesh.elements", "unknown key"),
    "unknown section": (edited(_set(("spindle",), {"rpm": 900})), "spindle", "unknown key"),
    "bad element": (edited(_set(("mesh", "element"), "tet4")), "mesh.element", "'tet4'"),
    "keep > compute": (edited(_set(("modes", "keep"), 12)), "modes.keep", "12"),
    "damping list length": (edited(_set(("damping", "ratio"), [0.02, 0.03])), "damping.ratio", "2 values"),
    "static position": (edited(_set(("checks", "static", "position"), 19)), "checks.static.position", "19"),
    "design not finer": (edited(_set(("design",), {"target_kappa": 7e4, "speeds": [900], "design_substeps": 4})),
                         "design", "check_substeps 4, design_substeps 4"),
    "design without speeds": (edited(_set(("design",), {"target_kappa": 7e4})), "design",
                              "speeds: a list of design speeds"),
    "target neither number nor max": (edited(_set(("design",), {"target_kappa": "most", "speeds": [900]})),
                                      "design.target_kappa", "a valid number or 'max'; found 'most'"),
    "auto without the exact plant": (edited(_set(("design",), {"target_kappa": 7e4, "speeds": [900], "exact_plant": False})),
                                     "design", "it needs exact_plant true"),
    "limit curves without max": (edited(_set(("design",), {"target_kappa": 7e4, "speeds": [900],
                                                           "limit_substeps": [4]})),
                                 "design", "they need target_kappa: max (found target_kappa 70000)"),
    "malformed yaml": ("tube: [inner_radius: 0.1\nmaterial: {", "line", "syntax error"),
    "not a mapping": ("- 1\n- 2\n", "top level", "[1, 2]"),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_case_exits_2_with_key_path_and_writes_nothing(name, tmp_path):
    text, key, found = BAD[name]
    case = tmp_path / "bad.yaml"
    case.write_text(text)
    out = tmp_path / "out"
    for command in (["validate", str(case)], ["modes", str(case), "--out", str(out)],
                    ["calibrate", str(case), "--out", str(out)]):
        result = CliRunner().invoke(main, command)
        assert result.exit_code == 2, (command, result.output)
        assert str(case) in result.output and key in result.output and found in result.output
        assert "expected" in result.output
    assert not out.exists()


def test_message_gives_line_number():
    text = GOOD.replace("length: 0.3191", "length: -1")
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if "length: -1" in ln)
    with pytest.raises(CaseError, match=rf"tube\.length \(line {line}\): expected .*greater than 0.*found -1"):
        parse_case(text, "x.yaml")


def test_missing_file_exits_2(tmp_path):
    result = CliRunner().invoke(main, ["validate", str(tmp_path / "nope.yaml")])
    assert result.exit_code == 2


def test_shipped_configs_are_valid():
    for path in CONFIGS.glob("*/*.yaml"):
        assert CliRunner().invoke(main, ["validate", str(path)]).exit_code == 0, path


def test_an_omitted_mesh_is_chosen_by_convergence_and_an_empty_one_is_the_papers():
    minimal = "tube: {inner_radius: 0.12, thickness: 0.006, length: 0.3}\n" \
              "material: {density: 7800, youngs_modulus: 2.1e8, poisson_ratio: 0.3}\n" \
              "damping: {ratio: 0.02}\n"
    case = parse_case(minimal)
    assert case.mesh is None  # part/mesh_choice.py chooses it when the case runs
    assert case.clamp.jaws == 3 and case.modes.keep == 7
    case = parse_case(minimal + "mesh: {}\n")
    assert (case.mesh.axial, case.mesh.circumferential, case.mesh.radial) == (4, 18, 1)
    assert re.match("hex8", case.mesh.element)


@pytest.mark.parametrize("text, expected", [
    ("name: a\nname: b\n", "line 2, column 1): expected each key once; found 'name' a second time (first on line 1)"),
    ("name: a\nlobes:\n\tspeed: 1\n", "line 3): expected spaces for indentation; found a tab"),
    ("name: &x a\ndescription: *x\n", "expected each value written out; found an anchor or alias"),
    ("name: no\n", "expected true or false (or a quoted string); found 'no'"),
])
def test_yaml_constructs_a_loader_would_reinterpret_are_errors(text, expected):
    """A key given twice (PyYAML keeps the last silently), tabs, anchors and aliases, and
    YAML 1.1's yes/no/on/off booleans: each a clear error with its line."""
    with pytest.raises(CaseError) as err:
        parse_case(text, "case.yaml")
    assert str(err.value).startswith("case.yaml (") and expected in str(err.value)


def test_exponent_without_a_dot_is_a_number():
    """YAML 1.1 reads 1e5 as the string '1e5'; the case loader reads it as the number, as
    YAML 1.2 does (a quoted "1e5" stays a string)."""
    from thinwall_cli.case.load import _CaseLoader

    assert yaml.load("a: 1e5\nb: '1e5'\n", Loader=_CaseLoader) == {"a": 1e5, "b": "1e5"}


def test_a_max_target_needs_explicit_targets_where_it_was_the_default(tmp_path):
    """design.target_kappa: max leaves settling.kappa and robust.lqg_target (whose default is
    the design target) without a value: exit 2 naming the key, nothing written."""
    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_5.yaml").read_text())
    data["design"]["target_kappa"] = "max"
    data["design"]["settling"].pop("kappa", None)
    case = tmp_path / "max.yaml"
    case.write_text(yaml.safe_dump(data, sort_keys=False))
    result = CliRunner().invoke(main, ["design", str(case), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert "design.settling.kappa" in result.output and '"max"' in result.output
    assert not (tmp_path / "out").exists()


def test_a_mistyped_key_is_one_line_with_did_you_mean(tmp_path):
    """A misspelt required key (lobes.speed as `sped`) is one message naming the key it
    resembles, not an unknown key plus a missing one."""
    from thinwall_cli.errors import CaseError
    from thinwall_cli.part.files import parse_case

    text = (CONFIGS / "examples" / "smoke.yaml").read_text()
    assert "  speed: {" in text
    with pytest.raises(CaseError) as err:
        parse_case(text.replace("  speed: {", "  sped: {"), "smoke.yaml")
    lines = str(err.value).splitlines()
    assert len(lines) == 1 and "lobes.sped" in lines[0] and "did you mean `speed`?" in lines[0], lines
    with pytest.raises(CaseError, match="did you mean `modes`"):
        parse_case(text.replace("\nmodes:", "\nmode:"), "smoke.yaml")
    with pytest.raises(CaseError) as far:
        parse_case(text + "colour: red\n", "smoke.yaml")
    assert "did you mean" not in str(far.value)


@pytest.mark.parametrize("change, key, hint", [
    ({"tube": {"inner_radius": 45, "thickness": 2, "length": 110}}, "tube.inner_radius",
     "did you mean millimetres, inner_radius: 0.045, thickness: 0.002, length: 0.11 (m)?"),
    ({"material": {"youngs_modulus": 70000}}, "material.youngs_modulus", "did you mean 70000 MPa = 7e+10 Pa?"),
    ({"material": {"density": 2.7}}, "material.density", "did you mean 2.7 g/cm^3 = 2700 kg/m^3?"),
])
def test_a_case_in_the_wrong_units_is_refused_with_what_it_would_be(tmp_path, change, key, hint):
    """A sleeve typed in mm, E in MPa, ρ in g/cm³: refused before computing (exit 2), naming
    the key and the value in the unit meant."""
    data = yaml.safe_load((CONFIGS / "examples" / "alu_tube.yaml").read_text())
    for section, values in change.items():
        data[section].update(values)
    path = tmp_path / "slip.yaml"
    path.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["run", str(path), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and key in r.output and hint in r.output, r.output
    assert not (tmp_path / "o").exists()


def test_a_doubtful_material_is_warned_about():
    """The dissertation's tube as printed (E 2.1e8 Pa at steel's density): possible, but 1000x
    below steel's E/ρ, so `validate` and `run` say so."""
    from thinwall_cli.case.checks import plausibility_warnings

    case = parse_case((CONFIGS / "paper" / "fig_4_1.yaml").read_text())
    (w,) = plausibility_warnings(case)
    assert "E/density = 2.69e+04" in w
    assert not plausibility_warnings(parse_case((CONFIGS / "examples" / "alu_tube.yaml").read_text()))
