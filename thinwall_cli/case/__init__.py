"""Case files: YAML → validated `Case` (schema.py), with cross-section checks (checks.py)
and error messages naming the file, key path, line, expectation and finding (errors.py).
`load_case` raises `CaseError`, whose message is meant for the user.
"""
from __future__ import annotations

from pathlib import Path

import yaml
from pydantic import ValidationError

from .checks import _cross_checks
from .errors import CaseError, _describe, _format_error, _line_of, _relevant
from .schema import (Arm, Calibration, Case, Checks, Clamp, Contact, Cutting, Damping, DesignSection, EstimatorSection,
                     EstimatorSweep, KappaGrid, KappaValues, Lobes, LqgWeights, LqrSweep, MaterialSection, MeshSection, Modes, PbhSection, Sdm,
                     SdofSection, Section, SpeedGrid, StaticCheck, Tube, Tune, TuneModel, TuneWeights)

__all__ = ["Case", "CaseError", "LoadedCase", "load_case", "parse_case", "Arm", "Calibration", "Checks", "Clamp",
           "Contact", "Cutting", "Damping", "DesignSection", "LqgWeights", "EstimatorSection", "EstimatorSweep", "KappaGrid", "KappaValues", "PbhSection", "Lobes", "LqrSweep",
           "MaterialSection", "MeshSection", "Modes", "Sdm", "SdofSection", "Section", "SpeedGrid", "StaticCheck",
           "Tube", "Tune", "TuneModel", "TuneWeights"]


def parse_case(text: str, file: str = "<case>") -> "Case":
    """Validate case text; raise `CaseError` with every problem found."""
    try:
        data = yaml.safe_load(text)
        root = yaml.compose(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise CaseError(f"{file}{where}: expected valid YAML; found a syntax error: {problem}") from None
    if not isinstance(data, dict):
        raise CaseError(f"{file}: (top level): expected a mapping of sections; found {_describe(data)}")
    try:
        case = Case.model_validate(data)
    except ValidationError as exc:
        lines = [_format_error(file, root, e) for e in _relevant(exc.errors())]
        raise CaseError("\n".join(lines)) from None
    problems = []
    for path, expected, found in _cross_checks(case):
        line = _line_of(root, path)
        where = f"{file}: {'.'.join(str(p) for p in path)}" + (f" (line {line})" if line else "")
        problems.append(f"{where}: expected {expected}; found {found}")
    if problems:
        raise CaseError("\n".join(problems))
    return case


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
    return LoadedCase(parse_case(text, str(path)), path, text)
