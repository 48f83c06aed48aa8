"""Golden regression values: a refactor that stays self-consistent but changes an answer
fails here. These are not proofs of correctness (those are the closed-form, published-number,
RK4 and second-implementation tests elsewhere); they pin answers that those tests verified,
as thinwall 0.1 computes them (numpy/scipy of pyproject.toml)."""
import numpy as np
import pytest

from thinwall_cli.methods.boundary import boundary_at_speed
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.part.build import build_workpiece
from thinwall_cli.part.files import load_case
from thinwall_cli.plant.adapters import arm_of, plant_variant
from thinwall_cli.studies.lobes import kappa_scan
from thinwall_cli.studies.tune import tune_tree

from .conftest import CONFIGS

# configs/paper/table_3_2.yaml: ω² (rad²/s²) of the 4 × 18 × 1 hex8 paper mesh (table 3.2 itself is
# matched within the calibration's stated residual, tests/test_tube.py)
OMEGA2 = [83887.96888670663, 83887.96888683552, 139355.6536092109, 139355.65360927978, 389327.4344550612,
          535567.590899817, 555708.6421363662, 692462.6559654139, 930155.5517867142, 930155.5517868237]

# configs/paper/fig_4_1.yaml, passive arm, exact method: κ_crit (N/m) (RK4 agrees at 0.99/1.01
# κ_crit at 1450 and 2100 rpm, tests/test_floquet.py)
KAPPA_CRIT = {1000: 21792.868744279043, 1500: 30138.507753769878, 2100: 53120.60043710297}

# configs/paper/fig_7_3.yaml: the base output-derivative LQI gain (equal to python-control's LQR
# with the cross terms, tests/test_tuning.py)
K_BASE = [19.035475532421252, 22.29990466564107, 11.948546392771853, 25.600576067401715,
          -9.999999999999876, 14.353181326583798, 5.450354360329905]


def test_paper_mesh_eigenvalues():
    w = build_workpiece(load_case(CONFIGS / "paper" / "table_3_2.yaml").case)
    assert np.allclose(w.modes.omega2, OMEGA2, rtol=1e-9, atol=0)


@pytest.mark.parametrize("rpm", sorted(KAPPA_CRIT))
def test_fig_4_1_exact_kappa_crit(rpm):
    case = load_case(CONFIGS / "paper" / "fig_4_1.yaml").case
    plant = plant_variant(build_workpiece(case), "passive_arm", arm_of(case))
    b = boundary_at_speed(Exact(plant, case.cutting.overlap), rpm, kappa_scan(case))
    assert b.certified and b.kappa_crit == pytest.approx(KAPPA_CRIT[rpm], rel=1e-8)


def test_fig_7_3_base_gain():
    from thinwall_cli.part.files import parse_case

    K = tune_tree(parse_case((CONFIGS / "paper" / "fig_7_3.yaml").read_text()).tune)["tune/base"]["K"]
    assert np.allclose(K.ravel(), K_BASE, rtol=1e-9, atol=1e-12)
