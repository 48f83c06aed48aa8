"""Calibration recovers a known length (and modulus) from synthetic eigenvalues."""
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.cli import main
from thinwall_cli.part.build import build_workpiece, calibrate_case
from thinwall_cli.part.files import parse_case

from .conftest import CONFIGS


def synthetic_case(true_length, scale, fit):
    data = yaml.safe_load((CONFIGS / "paper" / "table_3_2.yaml").read_text())
    data["tube"]["length"] = true_length
    truth = build_workpiece(parse_case(yaml.safe_dump(data))).modes.omega2[:8] * scale
    data["tube"]["length"] = 0.5  # a wrong starting value: calibration must not depend on it
    data["calibration"] = {"target_omega2": truth.tolist(), "fit": fit, "length_bounds": [0.1, 1.0]}
    return data


def test_recovers_length():
    res = calibrate_case(parse_case(yaml.safe_dump(synthetic_case(0.27, 1.0, ["length"]))))
    assert res.length == pytest.approx(0.27, rel=1e-4)
    assert np.abs(res.relative_error).max() < 1e-3


def test_recovers_length_and_modulus(tmp_path):
    data = synthetic_case(0.23, 1.3, ["length", "youngs_modulus"])
    res = calibrate_case(parse_case(yaml.safe_dump(data)))
    assert res.length == pytest.approx(0.23, rel=1e-4)
    assert res.modulus_scale == pytest.approx(1.3, rel=1e-3)
    case = tmp_path / "c.yaml"
    case.write_text(yaml.safe_dump(data))
    run = CliRunner().invoke(main, ["calibrate", str(case), "--out", str(tmp_path)])
    assert run.exit_code == 0 and "fitted length = 0.23" in run.output


def test_calibrate_without_targets_is_an_input_error(tmp_path):
    data = yaml.safe_load((CONFIGS / "paper" / "table_3_2.yaml").read_text())
    del data["calibration"]
    case = tmp_path / "c.yaml"
    case.write_text(yaml.safe_dump(data))
    run = CliRunner().invoke(main, ["calibrate", str(case), "--out", str(tmp_path / "o")])
    assert run.exit_code == 2 and "calibration" in run.output
