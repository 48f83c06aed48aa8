"""Loading a case with the files it names read and checked: the part's mesh, modal
or UFF file and a tool-tip UFF (`check_part_files`, passed to `case.load.parse_case`)."""
from __future__ import annotations

from pathlib import Path

from thinwall_cli.case import load as case_load
from thinwall_cli.case.checks import band_problem, frf_file_checks, modal_file_checks
from thinwall_cli.case.load import LoadedCase
from thinwall_cli.case.schema import Case
from thinwall_cli.errors import PartFileError
from thinwall_cli.part.frf import identify, read_uff, stabilisation
from thinwall_cli.part.mesh_file import placement_problems, read_mesh
from thinwall_cli.part.modal_file import read_modal_file


def frf_nodes(case: Case) -> list[int]:
    """The UFF node of each tool position (``workpiece.tool_nodes``, default 1 … P)."""
    return case.workpiece.tool_nodes or list(range(1, case.contact.positions + 1))


def check_part_files(case: Case, base: Path | None, where) -> tuple[Case, list[str]]:
    """The case with the absolute paths of the files it names, and their problems as
    messages (``where(key_path)`` names the file, key path and line)."""
    problems = []
    if not case.generated:
        case, problems = _with_part_file(case, base, where)
    if not problems and case.machining_pass is not None and case.machining_pass.parts is not None:
        case, problems = _with_pass_parts(case, base, where)
    if not problems and case.tool is not None and case.tool.frf is not None:
        case, problems = _with_tool_frf(case, base, where)
    return case, problems


def _with_pass_parts(case: Case, base: Path | None, where):
    """The case with the absolute paths of its in-process part files (``pass.parts``), each
    read and checked as the workpiece's own file is."""
    ps = case.machining_pass
    paths, problems = [], []
    for i, name in enumerate(ps.parts):
        station = case.model_copy(update={"workpiece": case.workpiece.model_copy(update={"file": name}),
                                          "machining_pass": None})
        station, found = _with_part_file(station, base, lambda path, i=i: where(("pass", "parts", i)))
        paths.append(station.workpiece.file)
        problems += found
    return case.model_copy(update={"machining_pass": ps.model_copy(update={"parts": paths})}), problems


def _resolved(base: Path | None, name: str) -> Path:
    return (Path(base) if base is not None else Path.cwd()) / name


def _with_part_file(case: Case, base: Path | None, where):
    """The case with its part file's absolute path, and the problems of the file (a modal
    file: also between the file and the case)."""
    wp = case.workpiece
    target = _resolved(base, wp.file)
    case = case.model_copy(update={"workpiece": wp.model_copy(update={"file": str(target.resolve())})})
    try:
        if wp.source == "mesh":
            mesh = read_mesh(target, wp.units, wp.axis, wp.origin)
            return case, [f"{where(('workpiece', key))}: expected {expected}; found {found}"
                          for key, expected, found in placement_problems(mesh, wp.origin)]
        if wp.source == "frf":
            frfs = read_uff(target.resolve(), frf_nodes(case), wp.arm_nodes)  # as the part is built: one identification
            checks = list(frf_file_checks(case, frfs)) or list(_mode_count_checks(case, frfs))
        else:
            checks = modal_file_checks(case, read_modal_file(target, None if case.damping is None else case.damping.ratio))
        problems = [f"{where(path)}: expected {expected}; found {found}" for path, expected, found in checks]
    except PartFileError as exc:
        return case, [f"{where(('workpiece', 'file'))}: {exc}"]
    return case, problems


def _mode_count_checks(case: Case, frfs):
    """``modes.compute`` and ``modes.keep`` of a tap-test case against the modes its FRFs give:
    first against the most its stabilisation chart can give (before the refinement), then
    against the modes identified (the identification is kept: building the part reuses it)."""
    wp = case.workpiece
    asked = [(key, value) for key, value in (("compute", case.modes.compute), ("keep", case.modes.keep))
             if key == "keep" or "compute" in case.modes.model_fields_set]
    band = f"{wp.band[0]:g}-{wp.band[1]:g} Hz"
    chart = stabilisation(frfs, wp.band, wp.max_order)
    most = chart.most_modes(len(frfs.references))
    too_many = [(("modes", key), f"at most {most} modes (the {len(chart.starts)} stable poles of the LSCF chart in "
                 f"{band}, each seen at most once per reference, {len(frfs.references)})", str(value))
                for key, value in asked if value > most]
    if too_many:
        yield from too_many
        return
    n = identify(frfs, wp.band, len(frf_nodes(case)), wp.max_order, chart).part.n_modes
    for key, value in asked:
        if value > n:
            yield (("modes", key), f"at most the {n} modes identified from {Path(frfs.file).name} in {band}", str(value))


def _with_tool_frf(case: Case, base: Path | None, where):
    """The case with its tool-tip FRF file's absolute path, and the file's problems."""
    tf = case.tool.frf
    target = _resolved(base, tf.file)
    tool = case.tool.model_copy(update={"frf": tf.model_copy(update={"file": str(target.resolve())})})
    case = case.model_copy(update={"tool": tool})
    try:
        problem = band_problem(tf.band, read_uff(target, [tf.node]).frequency_hz)
    except PartFileError as exc:
        return case, [f"{where(('tool', 'frf', 'file'))}: {exc}"]
    return case, [f"{where(('tool', 'frf', 'band'))}: expected {problem[0]}; found {problem[1]}"] if problem else []


def parse_case(text: str, file: str = "<case>", base: Path | None = None) -> Case:
    """`case.load.parse_case` with the files the case names read and checked."""
    return case_load.parse_case(text, file, base, check_part_files)


def load_case(path) -> LoadedCase:
    """`case.load.load_case` with the files the case names read and checked: what every
    command loads (`thinwall_cli.load_case`)."""
    return case_load.load_case(path, check_part_files)
