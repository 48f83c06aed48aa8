"""End to end: the CLI writes the documented result layout; store writes are atomic."""
import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from thinwall_cli.cli import main
from thinwall_cli.results.store import read_result, write_result

from .conftest import CONFIGS


@pytest.fixture(scope="module")
def modes_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("modes")
    result = CliRunner().invoke(main, ["modes", str(CONFIGS / "paper" / "table_3_2.yaml"), "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out / "table_3_2.h5", result


def test_modes_writes_documented_layout(modes_run):
    path, run = modes_run
    with h5py.File(path) as f:
        assert f["mesh/points"].shape == (180, 3)
        assert f["mesh/cells"].shape == (72, 8)
        assert f["mesh/fixed_nodes"].shape == (24,)
        for key in ("density", "youngs_modulus", "poisson_ratio", "length", "element"):
            assert key in f["mesh"].attrs
        assert f["modes/omega2"].shape == (10,)
        assert f["modes/phi"].shape == (468, 10)
        assert f["modes/damping_ratio"].shape == (10,)
        assert f["modes"].attrs["keep"] == 7
        assert f["checks/static/fem_y"].shape == (18,)
        assert f["contacts/gamma_tool"].shape == (18, 3, 468)
        assert f["checks/frf/receptance_real"].shape == f["checks/frf/frequency_hz"].shape
        assert "case_text" in f.attrs and "numpy_version" in f.attrs and "thinwall_version" in f.attrs
        assert f["modes"].attrs["case_sha256"] == f.attrs["case_sha256"]
    assert "wrote" in run.output
    for stem in ("mode_shapes", "eigenvalues", "static_check", "tool_frf"):
        assert (path.parent / f"table_3_2_{stem}.png").stat().st_size > 10_000


def test_plot_rereads_the_file(modes_run, tmp_path):
    path, _ = modes_run
    result = CliRunner().invoke(main, ["plot", str(path), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert len(list(tmp_path.glob("*.png"))) == 4


def test_plot_rejects_non_hdf5(tmp_path):
    bad = tmp_path / "x.h5"
    bad.write_text("not hdf5")
    assert CliRunner().invoke(main, ["plot", str(bad)]).exit_code == 2


def test_write_keeps_other_groups_and_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "r.h5"
    write_result(path, {"a": {"x": np.arange(3)}}, "case: 1", "c.yaml")
    write_result(path, {"b": {"y": np.ones(2), "@attrs": {"k": 5}}}, "case: 2", "c.yaml")
    tree = read_result(path)
    assert np.array_equal(tree["a"]["x"], np.arange(3)) and tree["b"]["@attrs"]["k"] == 5
    assert tree["a"]["@attrs"]["case_sha256"] != tree["b"]["@attrs"]["case_sha256"]

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    import thinwall_cli.results.store as store

    monkeypatch.setattr(store, "_write_tree", boom)
    with pytest.raises(RuntimeError):
        write_result(path, {"a": {"x": np.zeros(3)}}, "case: 3", "c.yaml")
    assert np.array_equal(read_result(path)["a"]["x"], np.arange(3))  # old file untouched
    assert [p.name for p in tmp_path.iterdir()] == ["r.h5"]  # no temporary left behind


def test_top_level_help_lists_every_command_with_a_whole_phrase():
    from thinwall_cli.cli import SHORT_HELP

    run = CliRunner().invoke(main, ["--help"])
    text = " ".join(run.output.split())
    assert sorted(SHORT_HELP) == sorted(main.commands)
    for name, short in SHORT_HELP.items():
        assert f"{name} {short}" in text, name


def test_validate_refine_compares_the_kept_modes_with_a_finer_mesh(tmp_path):
    """The paper's 4x18x1 hex8 mesh: every kept mode moves by far more than 2 % on an
    8x36x2 mesh (the locking documented in docs/assumptions.md); the printed frequencies
    are those of the same tube written with the finer mesh by hand."""
    import re

    import yaml

    from thinwall_cli.part.build import kept_frequencies
    from thinwall_cli.part.files import load_case

    run = CliRunner().invoke(main, ["validate", str(CONFIGS / "paper" / "table_3_2.yaml"), "--refine"])
    assert run.exit_code == 0, run.output
    rows = [line.split() for line in run.output.splitlines() if re.match(r"^\s+\d+\s+[\d.]+\s+[\d.]+\s+-?[\d.]+%$", line)]
    data = yaml.safe_load((CONFIGS / "paper" / "table_3_2.yaml").read_text())
    data["mesh"].update(axial=8, circumferential=36, radial=2)
    (tmp_path / "fine.yaml").write_text(yaml.safe_dump(data))
    fine = kept_frequencies(load_case(tmp_path / "fine.yaml").case)
    assert len(rows) == len(fine) == data["modes"]["keep"]
    assert np.allclose([float(r[2]) for r in rows], fine, rtol=1e-4)
    assert "the mesh is not converged for the kept modes" in run.output and "hex27" in run.output
