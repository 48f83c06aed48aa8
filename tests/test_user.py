"""What a machining engineer meets at the command line: clean failures, locks, resume keyed
on meaning, progress off a terminal, CSV export, b_lim and the lobe summary."""
import csv
import os

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thinwall_cli.cli import main
from thinwall_cli.cli.lobes import lobe_summary
from thinwall_cli.results.export import export_csv
from thinwall_cli.results.store import read_result, result_lock
from thinwall_cli.studies.lobes import run_lobes

from .conftest import CONFIGS
from .test_lobes import loaded


@pytest.fixture(scope="module")
def small():
    """The smoke case, k = 18 SDM only, 3 speeds: a few seconds."""
    data = yaml.safe_load((CONFIGS / "examples" / "smoke.yaml").read_text())
    data["lobes"]["methods"] = ["sdm"]
    data["lobes"]["variants"] = ["no_arm"]
    return yaml.safe_dump(data)


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_out_below_a_file_fails_before_computing(small, tmp_path):
    case = tmp_path / "c.yaml"
    case.write_text(small)
    (tmp_path / "blocker").write_text("a file")
    run = invoke("lobes", case, "--out", tmp_path / "blocker" / "sub", "-q")
    assert run.exit_code == 2
    assert run.output.count("error:") == 1 and "--out" in run.output and "expected a directory" in run.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker", "c.yaml"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_out_without_permission_fails_before_computing(small, tmp_path):
    case = tmp_path / "c.yaml"
    case.write_text(small)
    locked = tmp_path / "ro"
    locked.mkdir(mode=0o500)
    run = invoke("lobes", case, "--out", locked, "-q")
    assert run.exit_code == 2 and "expected a directory" in run.output
    assert list(locked.iterdir()) == []


@pytest.mark.parametrize("edit, path", [
    ({"kappa": {"max": 50.0, "min": 100.0}}, "lobes.kappa"),
    ({"speed": {"start": 1600, "stop": 800, "count": 3}}, "lobes.speed"),
    ({"speed": {"start": 800, "stop": 1600, "count": 0}}, "lobes.speed.count"),
])
def test_ranges_are_checked_with_the_usual_message(small, tmp_path, edit, path):
    data = yaml.safe_load(small)
    data["lobes"].update(edit)
    case = tmp_path / "c.yaml"
    case.write_text(yaml.safe_dump(data))
    run = invoke("lobes", case, "--out", tmp_path / "o", "-q")
    assert run.exit_code == 2 and f"{case}: {path}" in run.output and "expected" in run.output
    assert not (tmp_path / "o").exists()


def test_a_second_writer_is_refused(small, tmp_path):
    case = tmp_path / "c.yaml"
    case.write_text(small)
    out = tmp_path / "o"
    with result_lock(out / "smoke_lobes.h5"):  # this (live) process holds the lock
        run = invoke("lobes", case, "--out", out, "-q")
    assert run.exit_code == 2 and f"process {os.getpid()}" in run.output
    assert not (out / "smoke_lobes.h5").exists()
    (out / "smoke_lobes.h5.lock").write_text("999999999")  # left by a process that is gone
    assert invoke("lobes", case, "--out", out, "-q", "--no-plots").exit_code == 0
    assert not (out / "smoke_lobes.h5.lock").exists()


def test_run_no_plots_and_normal_permissions(small, tmp_path):
    case = tmp_path / "c.yaml"
    case.write_text(small)
    old = os.umask(0o022)
    try:
        run = invoke("run", case, "--out", tmp_path / "o", "-q", "--no-plots")
    finally:
        os.umask(old)
    assert run.exit_code == 0, run.output
    assert not list((tmp_path / "o").glob("*.png"))
    assert (tmp_path / "o" / "smoke_lobes.h5").stat().st_mode & 0o777 == 0o644


def test_resume_survives_a_comment_and_is_refused_after_a_damping_change(small, tmp_path):
    path = tmp_path / "r.h5"
    run_lobes(loaded(small, tmp_path), path)
    notes, computed = [], []

    def again(text):
        notes.clear(), computed.clear()
        run_lobes(loaded(text, tmp_path), path, progress=lambda v, d, t: computed.append(d), note=notes.append)

    data = yaml.safe_load(small)
    data["description"] = "edited"
    again("# a comment\n" + yaml.safe_dump(data))
    assert computed == [3] and "resuming lobes no_arm_sdm: 3 of 3 speeds done" in notes
    data["damping"]["ratio"] = 0.03
    again(yaml.safe_dump(data))
    assert computed[0] == 0 and len(computed) == 4
    assert any("inputs changed" in n and "damping" in n for n in notes)


def test_progress_lines_on_a_pipe(small, tmp_path, monkeypatch):
    monkeypatch.setattr("thinwall_cli.studies.lobes.SLOW", -1.0)  # the slow-table warning, on this small table too
    case = tmp_path / "c.yaml"
    case.write_text(small)
    run = invoke("lobes", case, "--out", tmp_path / "o", "--no-plots")
    assert run.exit_code == 0
    assert "lobes: 1 table (no_arm_sdm) x 3 speeds" in run.stderr  # plural nouns
    assert "lobes no_arm_sdm: 3/3 speeds" in run.stderr
    # measured after 2 of 3 speeds (2 per worker), never before a speed is done
    assert "lobes no_arm_sdm: about " in run.stderr and "to go; cheaper: the exact method" in run.stderr


def test_csv_round_trip_equals_the_hdf5_table_and_b_lim_is_kappa_over_kc(small, tmp_path):
    path = tmp_path / "r.h5"
    run_lobes(loaded(small, tmp_path), path)
    (csv_file,) = export_csv(path, tmp_path / "csv")
    table = read_result(path, "lobes/no_arm_sdm")
    with open(csv_file, newline="") as f:
        notes = [line for line in f if line.startswith("#")]
        f.seek(0)
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    header, body = rows[0], rows[1:]
    assert header[:3] == ["speed_rpm [rpm]", "kappa_crit [N/m]", "b_lim_mm [mm]"]
    text = "".join(notes)
    assert "complete: all speeds computed" in text and "-1: not computed" in text and "1: unstable at kappa = 0" in text
    assert "K_c = 2000 N/mm^2" in text and "Young's modulus 2.1e+08 Pa" in text
    assert read_result(path)["@attrs"]["case_sha256"] in text
    column = {h.split(" [")[0]: [r[i] for r in body] for i, h in enumerate(header)}
    for key in ("speed_rpm", "kappa_crit", "b_lim_mm", "chatter_frequency_hz", "rho_at_zero"):
        assert np.array_equal(np.array(column[key], dtype=float), table[key]), key
    assert np.array_equal(np.array(column["certified"], dtype=int), table["certified"].astype(int))
    width = table["crossings"].shape[1]
    got = np.array([[float(r[header.index(f"crossing_{j + 1} [N/m]")] or "nan") for j in range(width)] for r in body])
    assert np.array_equal(got, table["crossings"], equal_nan=True)
    assert np.allclose(table["b_lim_mm"], 1e3 * table["kappa_crit"] / 2.0e9, rtol=1e-15)


def test_summary_names_the_limit_the_best_speeds_and_a_hint_when_empty():
    t = {"speed_rpm": np.array([100.0, 200, 300, 400, 500]), "kappa_crit": np.array([5.0, 9, 4, 7, 6]),
         "b_lim_mm": np.array([5.0, 9, 4, 7, 6]) / 2, "chatter_frequency_hz": np.full(5, 40.0),
         "status": np.zeros(5, dtype=int), "certified": np.ones(5, dtype=bool), "@attrs": {"method": "exact"}}
    lines = lobe_summary("v", t, 10.0)
    assert "absolute limit 4 N/m (b_lim 2 mm), chatter 40.0 Hz at 300 rpm" in lines[0]
    assert lines[1].endswith("200 rpm: 9 N/m = 4.5 mm; 400 rpm: 7 N/m = 3.5 mm")  # peaks, highest first
    empty = dict(t, kappa_crit=np.full(5, np.inf), status=np.full(5, 2))
    assert "raise lobes.kappa.max" in lobe_summary("v", empty, 10.0)[0]


def test_a_limit_at_the_range_end_is_flagged_unless_the_traced_one_lies_inside():
    t = {"speed_rpm": np.array([100.0, 200, 300]), "kappa_crit": np.array([5.0, 9, 4]),
         "chatter_frequency_hz": np.full(3, 40.0), "status": np.zeros(3, dtype=int), "certified": np.ones(3, dtype=bool),
         "@attrs": {"method": "exact"}}
    assert any("sits at the last grid speed" in line for line in lobe_summary("v", t, 10.0))
    traced = {**t, "minima": {"kappa": np.array([3.0])}, "cusps": {"kappa": np.array([])},
              "@attrs": {"method": "exact", "traced_absolute_limit_kappa": 3.0, "traced_absolute_limit_rpm": 150.0}}
    assert not any("sits at" in line for line in lobe_summary("v", traced, 10.0))  # the traced minimum is inside
    traced["@attrs"]["traced_absolute_limit_rpm"] = 280.0  # in the last grid interval: may be lower beyond
    assert any("sits at the last grid speed" in line for line in lobe_summary("v", traced, 10.0))


def test_a_mesh_beyond_the_dof_budget_warns_with_its_memory_before_assembly(tmp_path):
    from thinwall_cli.part.fem.mesh import TubeGeometry, size_warnings, tube_mesh

    g = TubeGeometry(0.12, 0.006, 0.3)
    assert size_warnings(tube_mesh(g, 4, 18, 1, "hex8")) == []
    (w,) = size_warnings(tube_mesh(g, 40, 180, 4, "hex8"))  # 41 × 180 × 5 = 36 900 nodes, 110 700 DOF
    assert "110700 DOF" in w and "GB" in w
    data = yaml.safe_load((CONFIGS / "paper" / "table_3_2.yaml").read_text())
    data["mesh"].update(axial=40, circumferential=180, radial=4)
    case = tmp_path / "big.yaml"
    case.write_text(yaml.safe_dump(data))
    run = invoke("validate", case)
    assert run.exit_code == 0 and "110700 DOF" in run.output


def test_a_partial_sweep_is_drawn_summarised_and_exported_as_partial(small, tmp_path):
    """A sweep stopped after 2 of 5 speeds: the summary says "over 2 of 5", the figure marks
    the 3 speeds not computed and shades nothing over them (not stable up to kappa.max),
    the CSV says INCOMPLETE."""
    from matplotlib.collections import PolyCollection

    from thinwall_cli.plots.lobes import plot_tube_lobes

    data = yaml.safe_load(small)
    data["lobes"]["speed"]["count"] = 5
    path = tmp_path / "r.h5"

    def stop(variant, done, total):
        if done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_lobes(loaded(yaml.safe_dump(data), tmp_path), path, progress=stop)
    t = read_result(path, "lobes/no_arm_sdm")
    missing = t["speed_rpm"][t["status"] < 0]
    assert len(missing) == 3 and np.all(np.isnan(t["kappa_crit"][t["status"] < 0]))
    assert "INCOMPLETE, over 2 of 5 speeds" in lobe_summary("no_arm_sdm", t, 6e5)[0]
    fig = plot_tube_lobes(read_result(path))
    ax = fig.axes[0]
    for c in ax.collections:
        if isinstance(c, PolyCollection):
            for p in c.get_paths():
                x = p.vertices[:, 0]
                assert not np.any((missing >= x.min()) & (missing <= x.max())), (missing, x.min(), x.max())
    labels = [" ".join(line.strip() for line in t.get_text().split("\n")) for leg in fig.legends for t in leg.get_texts()]
    assert any("not computed (3 speeds)" in lab for lab in labels)
    assert any("absolute limit" in lab and "over 2 of 5 speeds" in lab for lab in labels)
    (csv_file,) = export_csv(path, tmp_path / "csv")
    assert "# INCOMPLETE: 2 of 5 speeds computed" in csv_file.read_text()


def test_damaged_and_foreign_result_files_get_one_message_and_exit_2_and_nothing_is_created(small, tmp_path):
    import h5py

    good = tmp_path / "good.h5"
    run_lobes(loaded(small, tmp_path), good)
    bad = {"truncated": tmp_path / "truncated.h5", "foreign": tmp_path / "foreign.h5", "text": tmp_path / "text.h5"}
    bad["truncated"].write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with h5py.File(bad["foreign"], "w") as f:
        f["x"] = [1.0, 2.0]
    bad["text"].write_text("speed,kappa\n")
    what = {"truncated": "found a damaged HDF5 file", "foreign": "an HDF5 file thinwall did not write",
            "text": "a file that is not HDF5"}
    for kind, path in bad.items():
        for args in (("plot", path, "--out", tmp_path / f"png_{kind}"), ("export", path, "--csv", tmp_path / f"csv_{kind}")):
            run = invoke(*args)
            assert run.exit_code == 2, (args, run.output)
            lines = [line for line in run.output.splitlines() if line.strip()]
            assert len(lines) == 1 and lines[0].startswith(f"error: {path}: ") and what[kind] in lines[0], (args, lines)
            assert not (tmp_path / f"png_{kind}").exists() and not (tmp_path / f"csv_{kind}").exists()
    # a damaged file where a run would write: refused before computing, and left as it was
    case = tmp_path / "c.yaml"
    case.write_text(small)
    out = tmp_path / "out"
    out.mkdir()
    target = out / f"{yaml.safe_load(small)['name']}.h5"
    target.write_bytes(bad["truncated"].read_bytes())
    run = invoke("lobes", case, "--out", out, "-q")
    assert run.exit_code == 2 and "move it away" in run.output
    assert target.read_bytes() == bad["truncated"].read_bytes() and sorted(p.name for p in out.iterdir()) == [target.name]


def test_a_message_ends_an_open_progress_line_and_prints_no_blank_line_otherwise(capsys):
    from thinwall_cli.cli.common import Progress, warn

    p = Progress(False)
    p.tty = True  # the terminal: the count line is rewritten in place
    p("no_arm", 1, 3)
    p.note("a note")
    warn(["a warning on the terminal"])
    p("no_arm", 3, 3)
    err = capsys.readouterr().err
    assert err.count("\n") == 4 and "\n\n" not in err and "a note\nwarning: a warning on the terminal\n" in err, err
    off = Progress(False)  # a pipe: every line ends itself
    off("no_arm", 3, 3)
    off.note("a note")
    warn(["a warning in a pipe"])
    assert "\n\n" not in capsys.readouterr().err


def test_a_warning_is_printed_once_per_command(capsys):
    """`thinwall run` shows the part's warnings after its modes and again would after its
    lobes stage (which prints them for `thinwall lobes`): once is enough."""
    from thinwall_cli.cli.common import warn

    warn(["printed once per command", "printed once per command", "another of this command"])
    warn(["printed once per command"])
    assert capsys.readouterr().err == "warning: printed once per command\nwarning: another of this command\n"
