"""Case files: YAML → validated `Case` (schema.py), with cross-section checks (checks.py)
and error messages naming the file, key path, line, expectation and finding (errors.py).
`load_case` raises `CaseError`, whose message is meant for the user.
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml
from pydantic import ValidationError

from thinwall_cli.case.checks import _cross_checks, band_problem, frf_file_checks, modal_file_checks
from thinwall_cli.case.errors import CaseError, _describe, _format_error, _line_of, _relevant
from thinwall_cli.case.schema import (Arm, Calibration, Case, Checks, Clamp, Contact, Cutting, Damping, DesignSection, EstimatorSection,
                     EstimatorSweep, KappaGrid, KappaValues, Lobes, LqgWeights, LqrSweep, MaterialSection, MeshSection, Modes, PbhSection, Sdm,
                     SdofSection, Section, SpeedGrid, StaticCheck, Tube, Tune, TuneModel, TuneWeights, WorkpieceSection)

__all__ = ["Case", "CaseError", "LoadedCase", "load_case", "parse_case", "Arm", "Calibration", "Checks", "Clamp",
           "Contact", "Cutting", "Damping", "DesignSection", "LqgWeights", "EstimatorSection", "EstimatorSweep", "KappaGrid", "KappaValues", "PbhSection", "Lobes", "LqrSweep",
           "MaterialSection", "MeshSection", "Modes", "Sdm", "SdofSection", "Section", "SpeedGrid", "StaticCheck",
           "Tube", "Tune", "TuneModel", "TuneWeights", "WorkpieceSection"]


_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
_YES_NO = re.compile(r"^(y|Y|yes|Yes|YES|n|N|no|No|NO|on|On|ON|off|Off|OFF)$")


class _Strict(yaml.MarkedYAMLError):
    """A construct the case loader refuses (`_CaseLoader`)."""


class _CaseLoader(yaml.SafeLoader):
    """PyYAML's safe loader made strict where YAML 1.1 would choose silently (README,
    "Case files"): a key given twice, an anchor or alias, and an unquoted yes/no/on/off are
    errors; 1e5 (no dot) is a number, as in YAML 1.2, not the string YAML 1.1 makes of it."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent) or getattr(self.peek_event(), "anchor", None):
            mark = self.peek_event().start_mark
            raise _Strict(None, None, "expected each value written out; found an anchor or alias (&name, *name)", mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise _Strict(None, None, f"expected each key once; found {key!r} a second time (first on line {seen[key]})",
                                           key_node.start_mark)
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep)

    def construct_yaml_bool(self, node):
        if _YES_NO.match(node.value):
            raise _Strict(None, None, f"expected true or false (or a quoted string); found {node.value!r}, "
                         "which YAML 1.1 would read as a boolean", node.start_mark)
        return super().construct_yaml_bool(node)

    def construct_yaml_str(self, node):
        value = super().construct_yaml_str(node)
        if node.style is None and _NUMBER.match(value):  # unquoted 1e5: a number
            return float(value)
        return value


_CaseLoader.add_constructor("tag:yaml.org,2002:bool", _CaseLoader.construct_yaml_bool)
_CaseLoader.add_constructor("tag:yaml.org,2002:str", _CaseLoader.construct_yaml_str)


def parse_case(text: str, file: str = "<case>", base: Path | None = None) -> "Case":
    """Validate case text; raise `CaseError` with every problem found. A part file's path
    (mesh, modal or UFF; a tool-tip UFF) is taken relative to ``base`` (the case file's
    folder; default the working directory) and stored absolute; the file is read and checked."""
    tab = next((i for i, line in enumerate(text.splitlines()) if line[:len(line) - len(line.lstrip())].count("\t")), None)
    if tab is not None:
        raise CaseError(f"{file} (line {tab + 1}): expected spaces for indentation; found a tab")
    try:
        data = yaml.load(text, Loader=_CaseLoader)  # noqa: S506 (a SafeLoader)
        root = yaml.compose(text, Loader=_CaseLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        if isinstance(exc, _Strict):
            raise CaseError(f"{file}{where}: {problem}") from None
        raise CaseError(f"{file}{where}: expected valid YAML; found a syntax error: {problem}") from None
    if not isinstance(data, dict):
        raise CaseError(f"{file}: (top level): expected a mapping of sections; found {_describe(data)}")
    try:
        case = Case.model_validate(data)
    except ValidationError as exc:
        lines = [_format_error(file, root, e) for e in _relevant(exc.errors())]
        raise CaseError("\n".join(lines)) from None
    problems = [f"{_where(root, file, path)}: expected {expected}; found {found}"
                for path, expected, found in _cross_checks(case)]
    if not problems and not case.generated:
        case, problems = _with_part_file(case, root, file, base)
    if not problems and case.tool is not None and case.tool.frf is not None:
        case, problems = _with_tool_frf(case, root, file, base)
    if problems:
        raise CaseError("\n".join(problems))
    return case


def _where(root, file, path) -> str:
    line = _line_of(root, path)
    return f"{file}: {'.'.join(str(p) for p in path)}" + (f" (line {line})" if line else "")


def _resolved(base: Path | None, name: str) -> Path:
    return (Path(base) if base is not None else Path.cwd()) / name


def _with_part_file(case: Case, root, file: str, base: Path | None):
    """The case with its part file's absolute path, and the problems of the file (a modal
    file: also between the file and the case)."""
    from thinwall_cli.part.frf import FrfFileError, read_uff
    from thinwall_cli.part.mesh_file import MeshFileError, read_mesh
    from thinwall_cli.part.modal_file import ModalFileError, read_modal_file

    wp = case.workpiece
    target = _resolved(base, wp.file)
    case = case.model_copy(update={"workpiece": wp.model_copy(update={"file": str(target.resolve())})})
    try:
        if wp.source == "mesh":
            read_mesh(target, wp.units, wp.axis)
            return case, []
        if wp.source == "frf":
            checks = frf_file_checks(case, read_uff(target, frf_nodes(case), wp.arm_nodes))
        else:
            checks = modal_file_checks(case, read_modal_file(target, None if case.damping is None else case.damping.ratio))
        problems = [f"{_where(root, file, path)}: expected {expected}; found {found}" for path, expected, found in checks]
    except (ModalFileError, MeshFileError, FrfFileError) as exc:
        return case, [f"{_where(root, file, ('workpiece', 'file'))}: {exc}"]
    return case, problems


def _with_tool_frf(case: Case, root, file: str, base: Path | None):
    """The case with its tool-tip FRF file's absolute path, and the file's problems."""
    from thinwall_cli.part.frf import FrfFileError, read_uff

    tf = case.tool.frf
    target = _resolved(base, tf.file)
    tool = case.tool.model_copy(update={"frf": tf.model_copy(update={"file": str(target.resolve())})})
    case = case.model_copy(update={"tool": tool})
    try:
        problem = band_problem(tf.band, read_uff(target, [tf.node]).frequency_hz)
    except FrfFileError as exc:
        return case, [f"{_where(root, file, ('tool', 'frf', 'file'))}: {exc}"]
    return case, [f"{_where(root, file, ('tool', 'frf', 'band'))}: expected {problem[0]}; found {problem[1]}"] \
        if problem else []


def frf_nodes(case: Case) -> list[int]:
    """The UFF node of each tool position (``workpiece.tool_nodes``, default 1 … P)."""
    return case.workpiece.tool_nodes or list(range(1, case.contact.positions + 1))


class LoadedCase:
    """A validated case with its source: ``case``, ``path``, ``text`` and ``name``."""

    def __init__(self, case: Case, path: Path, text: str):
        self.case = case
        self.path = path
        self.text = text

    @property
    def name(self) -> str:
        return self.case.name or self.path.stem


def load_case(path) -> LoadedCase:
    """Read and validate a case file.

    Parameters
    ----------
    path : path
        A YAML case file (README "Case-file reference"; SI units).

    Returns
    -------
    LoadedCase
        The validated `Case`, its path, text and name (``name`` key or the file stem).

    Raises
    ------
    CaseError
        Unreadable file, invalid YAML or any schema or cross-section violation; the
        message names the file, key path, line, what was expected and what was found.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CaseError(f"{path}: expected a readable case file; found {exc.strerror}") from None
    return LoadedCase(parse_case(text, str(path), path.parent), path, text)
