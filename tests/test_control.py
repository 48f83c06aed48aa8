"""The control-oriented lifted model (ch. 3.2, 4.1): scaling, minimal realisation, PBH map."""
import control
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.cli import main
from thinwall_cli.controllers.lifted import (
    STABLE,
    control_model,
    minimal_realisation,
    pbh_map,
)
from thinwall_cli.methods.sdm.lobes import SemiDiscretized

from .conftest import CONFIGS


@pytest.fixture(scope="module")
def arm_plant():
    from thinwall_cli.part.build import build_workpiece
    from thinwall_cli.part.files import load_case
    from thinwall_cli.plant.adapters import arm_of, plant_variant

    case = load_case(CONFIGS / "paper" / "fig_4_2.yaml").case
    return plant_variant(build_workpiece(case), "passive_arm", arm_of(case))


def test_minimal_realisation_keeps_every_unstable_eigenvalue_and_the_response(arm_plant):
    cm = control_model(arm_plant, 2e5, 1.0, 1450)
    assert (cm.literal_states, cm.reduced_states) == (342, 53) and cm.minimal_states <= 53
    assert cm.lifted.ninputs == cm.lifted.noutputs == 18 and cm.lifted.dt == pytest.approx(60 / 1450)
    before = np.linalg.eigvals(cm.lifted.A)
    after = np.linalg.eigvals(cm.minimal.A)
    unstable = before[np.abs(before) >= 1]
    assert unstable.size > 0
    assert all(np.min(np.abs(after - z)) < 1e-8 * abs(z) for z in unstable)
    assert np.all(np.abs(cm.removed) < 1e-6) and cm.response_error < 1e-8
    # the scaled model is O(1): a unit actuator force gives outputs of order one
    assert 1e-3 < np.abs(cm.lifted.C @ np.linalg.solve(np.eye(53) - cm.lifted.A, cm.lifted.B)).max() < 1e3


def test_minimal_realisation_removes_a_hidden_stable_mode_and_nothing_else():
    rng = np.random.default_rng(4)
    A = np.diag([0.9, -0.5, 1.2])
    G = control.ss(A, rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), np.zeros((2, 2)), dt=1.0)
    hidden = control.ss(np.block([[G.A, np.zeros((3, 1))], [np.zeros((1, 3)), 0.3 * np.eye(1)]]),
                        np.vstack([G.B, np.zeros((1, 2))]), np.hstack([G.C, rng.normal(size=(2, 1))]), G.D, dt=1.0)
    M = minimal_realisation(hidden)
    assert M.nstates == 3
    assert np.allclose(np.sort_complex(np.linalg.eigvals(M.A)), np.sort_complex(np.linalg.eigvals(A)))


def test_pbh_map_is_stable_exactly_where_the_k18_multipliers_are_inside(arm_plant):
    rpms, kappas = [700, 1450, 2300], [2e4, 8e4, 3e5]
    m = pbh_map(arm_plant, 1.0, rpms, kappas)
    for i, rpm in enumerate(rpms):
        rho = [np.abs(z).max() for z in SemiDiscretized(arm_plant, 1.0, 1).at_speed(rpm).multipliers(np.array(kappas))]
        assert list(m["status"][i] == STABLE) == [r < 1 for r in rho], (rpm, rho)
    assert np.all(m["status"] != 2) and np.all(m["margin"][m["status"] == 1] > 1e-6)


def test_pbh_cli_writes_the_map_and_refuses_a_case_without_arm(tmp_path):
    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_2.yaml").read_text())
    data.pop("lobes", None)
    data["pbh"] = {"speed": {"start": 900, "stop": 1800, "count": 2}, "kappa": {"start": 1e4, "stop": 3e5, "count": 3}}
    case = tmp_path / "p.yaml"
    case.write_text(yaml.safe_dump(data))
    run = CliRunner().invoke(main, ["pbh", str(case), "--out", str(tmp_path / "o"), "-q"])
    assert run.exit_code == 0, run.output
    assert "342 states literal (3.5), 53 reduced" in run.output
    import h5py

    with h5py.File(tmp_path / "o" / "fig_4_2.h5") as f:
        assert f["pbh/passive_arm/status"].shape == (2, 3) and f["pbh/passive_arm"].attrs["k"] == 18
    assert (tmp_path / "o" / "fig_4_2_pbh_map.png").exists()
    del data["arm"]
    case.write_text(yaml.safe_dump(data))
    bad = CliRunner().invoke(main, ["pbh", str(case), "--out", str(tmp_path / "b")])
    assert bad.exit_code == 2 and "pbh" in bad.output and "arm" in bad.output
