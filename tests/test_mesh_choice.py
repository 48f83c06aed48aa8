"""The generated tube's mesh chosen by convergence (part/mesh_choice.py): the rule against
a closed-form sequence whose error is known, and the commands on a tube without a mesh."""
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.cli import main
from thinwall_cli.part import mesh_choice
from thinwall_cli.part.files import parse_case
from thinwall_cli.part.mesh_choice import choose_mesh, hex27_dofs
from thinwall_cli.results.store import read_result

from .test_pass import alu


def sequence(ratio, c=0.3, f_inf=(2000.0, 2000.0, 3500.0)):
    """A part whose kept frequencies on M_k are f_∞ (1 + c ratio^-k) and whose tool
    compliance is converged: M_k's true error is c ratio^-k."""
    def solve(case):
        k = int(np.log2(case.mesh.axial / 4))
        f = np.array(f_inf) * (1 + c * ratio ** -k)
        omega2 = (2 * np.pi * f) ** 2
        tool = np.sqrt(omega2)[None, :] * np.ones((18, 1))  # s_i = φ²/ω² = 1 on every mesh
        return SimpleNamespace(part=SimpleNamespace(omega2=omega2, tool=tool),
                               structure=SimpleNamespace(n_dofs=hex27_dofs(case.mesh)))
    return solve


def test_the_rule_takes_the_first_mesh_whose_extrapolated_error_is_within_the_tolerance():
    case = parse_case(alu().replace("mesh: {axial: 4, circumferential: 18, radial: 1, element: hex27}\n", ""))
    assert case.mesh is None
    choice = choose_mesh(case, sequence(3.0), max_dofs=10 ** 9)
    true = 0.3 * 3.0 ** -np.arange(len(choice.meshes))
    first = int(np.flatnonzero(true / (1 + true) <= 0.01 * 0.9)[0])  # within the tolerance with a margin
    assert choice.converged and choice.chosen in (first, first + 1) and choice.chosen >= 2
    # Richardson recovers the true error of the chosen mesh (relative to the limit) to first order
    k = choice.chosen
    assert choice.estimate == pytest.approx(true[k] / (1 + true[k]), rel=0.05)
    assert choice.ratio == pytest.approx(3.0, rel=0.05)
    assert mesh_choice.choice_warning(choice) is None


def test_the_rule_stops_at_the_budget_or_where_the_changes_stop_falling_and_says_so():
    case = parse_case(alu().replace("mesh: {axial: 4, circumferential: 18, radial: 1, element: hex27}\n", ""))
    budget = choose_mesh(case, sequence(3.0, c=0.6), max_dofs=50_000)  # 16 x 72 (about 43 k DOF) is the last
    assert budget.mesh.axial == 16 and not budget.converged
    assert "estimated" in mesh_choice.choice_warning(budget) and "explicitly" in mesh_choice.choice_warning(budget)
    flat = choose_mesh(case, sequence(1.2), max_dofs=10 ** 9)  # falling by 1.2x per refinement: not trusted
    assert len(flat.meshes) == 3 and not flat.converged and np.isnan(flat.estimates[-1])
    assert "rate of convergence is unknown" in mesh_choice.choice_warning(flat)


def test_mesh_auto_is_the_omitted_mesh():
    text = alu().replace("mesh: {axial: 4, circumferential: 18, radial: 1, element: hex27}", "mesh: auto")
    assert parse_case(text).mesh is None


def test_a_tube_without_a_mesh_runs_on_the_chosen_one_stores_it_and_a_rerun_reuses_it(tmp_path, monkeypatch):
    """On the budget of 16 x 72 (the test's; the default reaches 32 x 144): the lobes run on
    the chosen mesh, whose error estimate is extrapolated from 8 x 36."""
    monkeypatch.setattr(mesh_choice, "MAX_DOFS", 50_000)
    data = yaml.safe_load(alu(name="auto"))
    data.pop("mesh")
    data["lobes"].update({"variants": ["no_arm"], "speed": {"start": 4000, "stop": 4400, "count": 3}})
    case = tmp_path / "auto.yaml"
    case.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["lobes", str(case), "--out", str(tmp_path / "o"), "--no-plots"])
    assert r.exit_code == 0, r.output
    assert "mesh: solving 16 x 72 x 1 hex27" in r.output and "the finest tried" in r.output
    f = tmp_path / "o" / "auto.h5"
    chosen = read_result(f, "mesh_choice")
    assert list(chosen["axial"]) == [4, 8, 16] and chosen["@attrs"]["chosen"] == 2
    a = read_result(f, "lobes/no_arm")["@attrs"]
    assert a["mesh_error_method"] == "richardson" and a["mesh_refined"] == "8 x 36 x 1 hex27"
    inputs = read_result(f, "lobes/no_arm")["@attrs"]["inputs"]
    assert '"axial": 16' in inputs
    r = CliRunner().invoke(main, ["lobes", str(case), "--out", str(tmp_path / "o"), "--no-plots"])
    assert r.exit_code == 0 and "mesh: solving" not in r.output, r.output
