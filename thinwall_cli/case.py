"""Case files: YAML → validated `Case` (pydantic v2).

Every section is a strict model: unknown keys, wrong types and out-of-range values are
errors. `load_case` raises `CaseError`, whose message names the file, the key path (and the
line, where the YAML parser knows it), what was expected and what was found. Later stages
add their own optional sections here; see README "Case-file reference".
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveInt = Annotated[int, Field(ge=1)]


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class Tube(Section):
    """Tube dimensions (m). Table 3.1: inner diameter 24 cm, wall 6 mm; length not given."""

    inner_radius: PositiveFloat
    thickness: PositiveFloat
    length: PositiveFloat


class MaterialSection(Section):
    """Isotropic material (SI). Table 3.1: 7800 kg/m³, 21e7 Pa, ν = 0.3."""

    density: PositiveFloat
    youngs_modulus: PositiveFloat
    poisson_ratio: Annotated[float, Field(gt=-1.0, lt=0.5, allow_inf_nan=False)]


class MeshSection(Section):
    """Structured tube mesh; the dissertation's is 4 × 18 × 1 hex8 (fig 3.2)."""

    axial: PositiveInt = 4
    circumferential: Annotated[int, Field(ge=3)] = 18
    radial: PositiveInt = 1
    element: Literal["hex8", "hex27"] = "hex8"
    first_element_deg: FiniteFloat = -90.0


class Clamp(Section):
    """Chuck jaws at the z = 0 end: nodes within `length` of the chuck end and within half a
    jaw width of a jaw centre are encastred (default: three jaws 120° apart, each one paper
    element wide and one paper element row long)."""

    jaws: Annotated[int, Field(ge=0)] = 3
    first_jaw_deg: FiniteFloat = -90.0
    jaw_width_deg: Annotated[float, Field(gt=0, le=360, allow_inf_nan=False)] = 20.0
    length_fraction: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] = 0.25


class Contact(Section):
    """Contact positions of the tool (inner face) and arm (outer face) over one revolution."""

    positions: Annotated[int, Field(ge=1)] = 18
    first_deg: FiniteFloat = -90.0
    distance_from_free_end: PositiveFloat | None = None


class Modes(Section):
    """`compute` modes are solved and stored; the plant keeps the first `keep` (2.12)."""

    compute: PositiveInt = 10
    keep: PositiveInt = 7


class Damping(Section):
    """Modal damping ratio ξ: one value for all modes or one per computed mode (3.1)."""

    ratio: NonNegativeFloat | list[NonNegativeFloat]


class StaticCheck(Section):
    """Static radial load check (table 3.3): force (N, outward positive) at a contact
    position (1-based, as the paper's element numbers), on the tool (inner) or arm face.
    Optional reference columns (m) are compared with ours in the result."""

    force: FiniteFloat = 8.0
    position: PositiveInt = 1
    face: Literal["inner", "outer"] = "inner"
    reference_fem_y: list[FiniteFloat] | None = None
    reference_modal_y: list[FiniteFloat] | None = None


class Checks(Section):
    static: StaticCheck | None = None


class Calibration(Section):
    """Model updating: fit the tube length (and optionally E) to target ω² (rad²/s²)."""

    target_omega2: Annotated[list[PositiveFloat], Field(min_length=1)]
    fit: list[Literal["length", "youngs_modulus"]] = ["length"]
    length_bounds: tuple[PositiveFloat, PositiveFloat] = (0.05, 2.0)

    @field_validator("fit")
    @classmethod
    def _fit_has_length(cls, v):
        if "length" not in v:
            raise ValueError("fit must include 'length'")
        return v

    @field_validator("length_bounds")
    @classmethod
    def _ordered(cls, v):
        if not v[0] < v[1]:
            raise ValueError(f"length_bounds [low, high] with low < high (found {v[0]:g}, {v[1]:g})")
        return v


class Arm(Section):
    """Two-mass robot arm with piezo actuator (fig 2.4a, (2.13), (2.14)); SI units."""

    m2: PositiveFloat
    m3: PositiveFloat
    K2: NonNegativeFloat
    K3: PositiveFloat
    K4: PositiveFloat
    C2: NonNegativeFloat
    C3: NonNegativeFloat
    C4: NonNegativeFloat
    precompression: FiniteFloat = 0.0


class Cutting(Section):
    """Cutting law (2.15): overlap μ ∈ [0, 1] and static force F_c0 (N). ``static_force``
    enters the cut-surface simulation of the control stage (ch. 4.3); the lobes do not
    depend on it. ``specific_force``: K_c (N/m²) or a material name of
    `plant.cutting.SPECIFIC_FORCE`; with it the lobes are also given as the limiting width
    of cut b_lim = κ_crit / K_c (mm)."""

    overlap: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 1.0
    static_force: FiniteFloat = 0.0
    specific_force: PositiveFloat | str | None = None

    @field_validator("specific_force", mode="before")
    @classmethod
    def _known_material(cls, v):
        from .plant.cutting import SPECIFIC_FORCE

        if isinstance(v, str) and v not in SPECIFIC_FORCE:
            raise ValueError(f"a K_c in N/m² or one of {', '.join(SPECIFIC_FORCE)}")
        return v


class Sdm(Section):
    """Semi-discretization (methods `sdm`, `isolated`): sub-steps m per element pass
    (k = positions · m), or "auto": Richardson on m and 2m, doubled until the estimated
    relative error of κ_crit is below `tolerance` (at most `max_substeps`); delayed-state
    weights (2.22)."""

    substeps: PositiveInt | Literal["auto"] = "auto"
    tolerance: Annotated[float, Field(gt=0, lt=0.5, allow_inf_nan=False)] = 1e-3
    max_substeps: PositiveInt = 64
    weights: tuple[NonNegativeFloat, NonNegativeFloat] = (0.5, 0.5)

    @field_validator("weights")
    @classmethod
    def _sum_to_one(cls, v):
        if abs(v[0] + v[1] - 1.0) > 1e-12:
            raise ValueError("weights must sum to 1")
        return v


class SpeedGrid(Section):
    """Spindle speeds (rpm): ``count`` values evenly spaced from ``start`` to ``stop``."""

    start: PositiveFloat
    stop: PositiveFloat
    count: PositiveInt

    @model_validator(mode="after")
    def _ordered(self):
        if self.count > 1 and not self.stop > self.start:
            raise ValueError(f"stop > start when count > 1 (found start {self.start:g}, stop {self.stop:g})")
        if self.count == 1 and self.stop != self.start:
            raise ValueError(f"stop = start when count = 1 (found start {self.start:g}, stop {self.stop:g})")
        return self


class KappaGrid(Section):
    """κ range (N/m) of the certified search: ``scan_points`` initial evaluations from 0 to
    ``max`` (linear below ``min``, geometric above), refined by eigenvalue-sensitivity step
    control; each crossing to relative tolerance ``rtol``."""

    max: PositiveFloat = 2e6
    min: PositiveFloat = 1e2
    scan_points: Annotated[int, Field(ge=2)] = 40
    rtol: Annotated[float, Field(gt=0, lt=0.1)] = 1e-4

    @model_validator(mode="after")
    def _ordered(self):
        if not self.min < self.max:
            raise ValueError(f"min < max (found min {self.min:g}, max {self.max:g})")
        return self


class Lobes(Section):
    """Stability-lobe sweeps of the tube (`variants` × `methods`) or of the 1-DOF model."""

    variants: list[Literal["no_arm", "passive_arm"]] = ["no_arm"]
    methods: list[Literal["exact", "sdm", "isolated"]] = ["exact"]
    speed: SpeedGrid
    kappa: KappaGrid = KappaGrid()


class SdofSection(Section):
    """The 1-DOF reference of ch. 5.2 (5.19): mass (kg), stiffness (N/m), damping ratio;
    ``steps`` are the k of the semi-discretized lobes of fig 5.8; ``nyquist_rpm`` the speed
    of the Nyquist plot of fig 5.5."""

    mass: PositiveFloat
    stiffness: PositiveFloat
    damping_ratio: Annotated[float, Field(gt=0, lt=1, allow_inf_nan=False)]
    steps: list[Annotated[int, Field(ge=2)]] = [18, 36, 72, 144]
    nyquist_rpm: PositiveFloat = 400.0

    @field_validator("steps")
    @classmethod
    def _even(cls, v):
        if any(k % 2 for k in v):
            raise ValueError("steps must be even numbers")
        return v


Matrix = Annotated[list[list[FiniteFloat]], Field(min_length=1)]


class TuneModel(Section):
    """A user's plant: continuous (ρ = d/dt) or discrete z-domain matrices with sampling
    time ``dt`` (converted to the delta domain by (7.15))."""

    domain: Literal["continuous", "discrete"]
    A: Matrix
    B: Matrix
    C: Matrix
    dt: PositiveFloat | None = None


class TuneWeights(Section):
    """Weights of (6.16): Q0 diagonal (plant states, then integrator states), R on u …
    ρ^{p−1}u, R_v on v = ρ^p u, W on y … ρ^N y (one value per derivative order)."""

    Q0: list[NonNegativeFloat]
    R_inputs: list[PositiveFloat]
    R_v: PositiveFloat
    W: list[NonNegativeFloat]


class LqrSweep(Section):
    """One regulator sweep: ``W`` (entry ``index``, 0 = y), ``Q0_identity`` (Q0 = β I) or
    ``Q0_output`` (Q0 = β CᵀC) on the plant states, the integrator weights kept.
    ``base_Q0_output``: this sweep's base has Q0 = β CᵀC on the plant states instead of the
    case's Q0 (fig 7.8: the derivative weights on the conventional base). ``figure``: sweeps
    with the same figure name are drawn in one figure (default: the sweep's name)."""

    name: str
    parameter: Literal["W", "Q0_identity", "Q0_output"]
    index: Annotated[int, Field(ge=0)] = 0
    values: Annotated[list[NonNegativeFloat], Field(min_length=1)]
    observer: bool = False
    base_Q0_output: NonNegativeFloat | None = None
    figure: str | None = None
    title: str | None = None


class EstimatorSection(Section):
    """The dual Kalman design (6.4): x⁺ = A x + B1 w, y = C x + D21 w (z-domain), weights W
    on the noise channels and optional W_derivative on their δ-derivatives; impulse tests
    on the estimation error of state ``state`` (0-based)."""

    B1: Matrix
    D21: Matrix
    W: list[PositiveFloat]
    W_derivative: list[NonNegativeFloat] | None = None
    state: Annotated[int, Field(ge=0)] = 0
    steps: Annotated[int, Field(ge=10)] = 400


class EstimatorSweep(Section):
    """One estimator sweep over ``W`` or ``W_derivative`` entries ``indices`` (set together),
    with unit noise impulses ``impulses`` = [[time (s), channel], ...]."""

    name: str
    parameter: Literal["W", "W_derivative"]
    indices: Annotated[list[Annotated[int, Field(ge=0)]], Field(min_length=1)]
    values: Annotated[list[NonNegativeFloat], Field(min_length=2)]
    impulses: list[tuple[NonNegativeFloat, Annotated[int, Field(ge=0)]]]


class Tune(Section):
    """`thinwall tune`: output-derivative LQR (and its Kalman dual) for a user's model."""

    model: TuneModel
    integrator: bool = True
    output_order: Annotated[int, Field(ge=0)]
    input_order: PositiveInt = 1
    weights: TuneWeights
    t_final: PositiveFloat
    samples: Annotated[int, Field(ge=10)] = 2001
    sweeps: list[LqrSweep] = []
    estimator: EstimatorSection | None = None
    estimator_sweeps: list[EstimatorSweep] = []
    observer_initial_state: list[FiniteFloat] | None = None
    step_reference: Annotated[int, Field(ge=0)] = 0  # the reference stepped (others 0) and the output measured


class Case(Section):
    """A whole case file: the tube sections, or an ``sdof`` section for the 1-DOF model."""

    name: str | None = None
    description: str | None = None
    tube: Tube | None = None
    material: MaterialSection | None = None
    mesh: MeshSection = MeshSection()
    clamp: Clamp = Clamp()
    contact: Contact = Contact()
    modes: Modes = Modes()
    damping: Damping | None = None
    checks: Checks = Checks()
    calibration: Calibration | None = None
    arm: Arm | None = None
    cutting: Cutting = Cutting()
    sdm: Sdm = Sdm()
    lobes: Lobes | None = None
    sdof: SdofSection | None = None
    tune: Tune | None = None

    @property
    def has_tube(self) -> bool:
        return self.tube is not None


def _tune_checks(t: Tune):
    m = t.model
    n = len(m.A)
    shapes = {"A": (n, n), "B": (n, None), "C": (None, n)}
    for key, (rows, cols) in shapes.items():
        M = getattr(m, key)
        widths = {len(r) for r in M}
        if len(widths) != 1 or (rows and len(M) != rows) or (cols and widths != {cols}):
            yield (("tune", "model", key), f"a {rows or 'q'} x {cols or 'm'} matrix consistent with A ({n} x {n})",
                   f"{len(M)} rows of lengths {sorted(widths)}")
            return
    if m.domain == "discrete" and m.dt is None:
        yield (("tune", "model", "dt"), "the sampling time of the discrete model", "nothing")
    q = len(m.C)
    nq = n + (q if t.integrator else 0)
    w = t.weights
    if len(w.Q0) != nq:
        yield (("tune", "weights", "Q0"), f"{nq} diagonal entries (plant states then integrators)", f"{len(w.Q0)}")
    if len(w.R_inputs) != t.input_order:
        yield (("tune", "weights", "R_inputs"), f"{t.input_order} values (u ... rho^(p-1) u)", f"{len(w.R_inputs)}")
    if len(w.W) != t.output_order + 1:
        yield (("tune", "weights", "W"), f"{t.output_order + 1} values (y ... rho^N y)", f"{len(w.W)}")
    for i, s in enumerate(t.sweeps):
        if s.parameter == "W" and s.index > t.output_order:
            yield (("tune", "sweeps", i, "index"), f"at most output_order = {t.output_order}", str(s.index))
    if t.estimator_sweeps and t.estimator is None:
        yield (("tune", "estimator_sweeps"), "an estimator section", "none")
    if t.estimator is not None and m.domain != "discrete":
        yield (("tune", "estimator"), "a discrete model (the dual Kalman design is discrete-time, 6.4.1)",
               f"a {m.domain} model")
    if t.step_reference >= q:
        yield (("tune", "step_reference"), f"a reference index below the {q} outputs", str(t.step_reference))
    if any(s.observer for s in t.sweeps) and t.estimator is None:
        yield (("tune", "sweeps"), "an estimator section for observer-based sweeps", "none")


def _cross_checks(case: Case):
    """Constraints between sections: yields (key path, expected, found)."""
    if case.tune is not None:
        yield from _tune_checks(case.tune)
    missing = [key for key in ("tube", "material", "damping") if getattr(case, key) is None]
    if case.sdof is None and case.tune is None:
        for key in missing:
            yield ((key,), "a value (required unless the case is a 1-DOF `sdof` case)",
                   "nothing (key missing)")
    if missing:
        return
    if case.lobes is not None and "passive_arm" in case.lobes.variants and case.arm is None:
        yield (("lobes", "variants"), "an `arm` section for the passive_arm variant", "no arm section")
    if case.modes.keep > case.modes.compute:
        yield (("modes", "keep"), f"at most modes.compute = {case.modes.compute}", str(case.modes.keep))
    r = case.damping.ratio
    if isinstance(r, list) and len(r) != case.modes.compute:
        yield (("damping", "ratio"), f"one value per computed mode ({case.modes.compute})",
               f"{len(r)} values")
    sc = case.checks.static
    n = case.contact.positions
    if sc is not None:
        if sc.position > n:
            yield (("checks", "static", "position"),
                   f"a contact position between 1 and contact.positions = {n}", str(sc.position))
        for key in ("reference_fem_y", "reference_modal_y"):
            ref = getattr(sc, key)
            if ref is not None and len(ref) != n:
                yield (("checks", "static", key), f"one value per contact position ({n})",
                       f"{len(ref)} values")


class CaseError(Exception):
    """A case file that cannot be used; ``str()`` is the message for the user."""


def _line_of(root, path) -> int | None:
    """1-based line of the YAML node at key path ``path`` (None when unknown)."""
    node = root
    line = None
    for key in path:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if k.value == str(key):
                    line = k.start_mark.line + 1
                    node = v
                    break
            else:
                return line
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            node = node.value[key]
            line = node.start_mark.line + 1
        else:
            return line
    return line


def _describe(value) -> str:
    if isinstance(value, dict):
        return "a mapping" if value else "an empty mapping"
    if value is None:
        return "nothing (null)"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


_TYPE_TAGS = {"float", "int", "str", "bool", "list", "tuple", "dict"}


def _key_path(err: dict) -> tuple:
    """The user's key path: pydantic's location without union-member and validator tags."""
    return tuple(p for p in err["loc"] if isinstance(p, int)
                 or not ("-" in p or "[" in p or p in _TYPE_TAGS))


def _expected(msg: str) -> str:
    msg = msg.removeprefix("Value error, ").split(", unable to parse")[0]
    rest = msg.removeprefix("Input should be ")
    if rest != msg and rest.startswith(("greater", "less")):
        return "a value " + rest
    return rest[0].lower() + rest[1:] if rest else rest


def _relevant(errors: list[dict]) -> list[dict]:
    """One error per key path; for a union (number or list) keep the most specific member."""
    paths = [_key_path(e) for e in errors]
    keep, seen = [], set()
    for e, p in zip(errors, paths):
        deeper = any(len(q) > len(p) and q[: len(p)] == p for q in paths)
        if p not in seen and not deeper:
            keep.append(e)
            seen.add(p)
    return keep


def _format_error(file: str, root, err: dict) -> str:
    loc = _key_path(err)
    path = ".".join(str(p) for p in loc) or "(top level)"
    line = _line_of(root, loc) if root is not None else None
    where = f"{file}: {path}" + (f" (line {line})" if line else "")
    kind = err["type"]
    if kind == "missing":
        return f"{where}: expected a value, found nothing (key missing)"
    if kind == "extra_forbidden":
        return f"{where}: expected no such key (unknown key), found {_describe(err['input'])}"
    return f"{where}: expected {_expected(err['msg'])}; found {_describe(err['input'])}"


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
    """Read and validate a case file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CaseError(f"{path}: expected a readable case file; found {exc.strerror}") from None
    return LoadedCase(parse_case(text, str(path)), path, text)

