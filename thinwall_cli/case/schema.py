"""The case-file schema: one strict pydantic v2 model per section (unknown keys, wrong types
and out-of-range values are errors). Later stages add their optional sections here; the
README's "Case-file reference" documents every key."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from thinwall_cli.case.materials import SPECIFIC_FORCE

__all__ = [
    "Section",
    "WorkpieceSection",
    "ToolMode",
    "ToolFrf",
    "ToolSection",
    "Tube",
    "MaterialSection",
    "MeshSection",
    "Clamp",
    "Contact",
    "Modes",
    "Damping",
    "StaticCheck",
    "Checks",
    "Calibration",
    "Arm",
    "Cutting",
    "Sdm",
    "SpeedGrid",
    "KappaGrid",
    "Lobes",
    "KappaValues",
    "PbhSection",
    "LqgWeights",
    "DesignSection",
    "SdofSection",
    "TuneModel",
    "TuneWeights",
    "LqrSweep",
    "EstimatorSection",
    "EstimatorSweep",
    "Tune",
    "Case",
]

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveInt = Annotated[int, Field(ge=1)]


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class WorkpieceSection(Section):
    """Where the part's modal model comes from: ``generated`` (the tube of the tube, material,
    mesh, clamp and contact sections), ``mesh`` (a volume mesh file read with meshio, with the
    material, clamp and contact sections) or ``modal`` (a modal file from any FE code,
    docs/file-format.md "Modal file"). A file's path is relative to the case file's folder."""

    source: Literal["generated", "mesh", "modal", "frf"] = "generated"
    file: str | None = None
    units: Literal["m", "mm"] = "m"    # mesh: the unit of the mesh file's coordinates
    axis: Literal["x", "y", "z"] = "z"  # mesh: the part's axis of revolution
    band: tuple[NonNegativeFloat, PositiveFloat] | None = None   # frf: identification band (Hz)
    tool_nodes: list[int] | None = None  # frf: UFF node of each tool position (default 1 … contact.positions)
    arm_nodes: list[int] | None = None   # frf: UFF node of each arm position (needed with an arm)
    max_order: Annotated[int, Field(ge=4, le=200)] = 40  # frf: highest LSCF order

    @model_validator(mode="after")
    def _file_for_source(self):
        if self.source != "generated" and not self.file:
            raise ValueError(f"source: {self.source} needs a file (its path)")
        if self.source == "generated" and self.file:
            raise ValueError("a file belongs to source: mesh, modal or frf (the generated tube reads none)")
        own = {"mesh": ("units", "axis"), "frf": ("band", "tool_nodes", "arm_nodes", "max_order")}
        for source, keys in own.items():
            extra = [k for k in keys if k in self.model_fields_set]
            if self.source != source and extra:
                raise ValueError(f"{', '.join(extra)} belong(s) to source: {source}")
        if self.source == "frf" and self.band is None:
            raise ValueError("source: frf needs band: [low, high] (Hz), the identification band")
        if self.band is not None and self.band[0] >= self.band[1]:
            raise ValueError("band: expected low < high")
        return self


class ToolMode(Section):
    """One radial tool-tip mode of a flexible tool: f (Hz), ζ, modal stiffness k (N/m)."""

    frequency_hz: PositiveFloat
    damping_ratio: NonNegativeFloat
    stiffness: PositiveFloat


class ToolFrf(Section):
    """A tool-tip FRF: the radial driving-point receptance of the tool in a UFF file (path
    relative to the case file's folder), identified as the workpiece's FRFs are."""

    file: str
    band: tuple[NonNegativeFloat, PositiveFloat]   # Hz, the identification band
    node: int = 1                                   # the UFF node of the tool tip
    max_order: Annotated[int, Field(ge=4, le=200)] = 20

    @field_validator("band")
    @classmethod
    def _ordered(cls, v):
        if v[0] >= v[1]:
            raise ValueError("expected low < high")
        return v


class ToolSection(Section):
    """A flexible tool (e.g. a boring bar) in series with the wall: the chip follows the
    relative tool–wall displacement; its radial modes given (``modes``) or identified from a
    tool-tip FRF (``frf``). Without this section the tool is rigid (the dissertation)."""

    modes: Annotated[list[ToolMode], Field(min_length=1)] | None = None
    frf: ToolFrf | None = None

    @model_validator(mode="after")
    def _one_source(self):
        if (self.modes is None) == (self.frf is None):
            raise ValueError("expected either modes (f, zeta, k of each tool mode) or frf (a tool-tip FRF), not "
                             + ("both" if self.modes else "neither"))
        return self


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
    group: str | None = None   # mesh source: clamp the nodes of this named set (a Gmsh physical group, an Abaqus NSET/ELSET)

    @model_validator(mode="after")
    def _group_or_jaws(self):
        jaw_keys = [k for k in ("jaws", "first_jaw_deg", "jaw_width_deg", "length_fraction") if k in self.model_fields_set]
        if self.group is not None and jaw_keys:
            raise ValueError(f"a clamp group replaces the jaws: {', '.join(jaw_keys)} would be ignored")
        return self


class Contact(Section):
    """Contact positions of the tool (inner face) and arm (outer face) over one revolution."""

    positions: Annotated[int, Field(ge=1)] = 18
    first_deg: FiniteFloat = -90.0
    distance_from_free_end: PositiveFloat | None = None
    points: Annotated[list[tuple[FiniteFloat, FiniteFloat, FiniteFloat]], Field(min_length=2)] | None = None
    # mesh source: the contact path as points (x, y, z in m, axis z) in the order the tool meets them; each
    # gives the ray from the axis at its height and angle

    @model_validator(mode="after")
    def _points_or_circle(self):
        circle = [k for k in ("positions", "first_deg", "distance_from_free_end") if k in self.model_fields_set]
        if self.points is not None and circle:
            raise ValueError(f"contact points replace the circle: {', '.join(circle)} would be ignored")
        return self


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
    """Two-mass robot arm with piezo actuator (fig 2.4a, (2.13), (2.14)); SI units.
    ``precompression`` (α1, m) enters the cut-surface simulation of the control stage
    (ch. 4.3); the lobes do not depend on it."""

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
    `case.materials.SPECIFIC_FORCE`; with it the lobes are also given as the limiting width
    of cut b_lim = κ_crit / K_c (mm)."""

    overlap: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 1.0
    static_force: FiniteFloat = 0.0
    specific_force: PositiveFloat | str | None = None

    @field_validator("specific_force", mode="before")
    @classmethod
    def _known_material(cls, v):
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
    # the edges of the stable set up to kappa.max, every crossing (the count function), or only the
    # first loss of stability
    crossings: Literal["edges", "all", "first"] = "edges"
    # exact tables: the lobe curve between grid speeds traced by continuation (branches, cusps,
    # minima; the absolute limit the lowest traced minimum). auto: intervals wider than two lobes
    # are traced to their first lobe minimum only; all: every interval whole; none: grid only
    trace: Literal["auto", "all", "none"] = "auto"


class KappaValues(Section):
    """``count`` κ values (N/m) from ``start`` to ``stop``, geometric (``log``) or linear."""

    start: PositiveFloat
    stop: PositiveFloat
    count: PositiveInt
    spacing: Literal["log", "linear"] = "log"

    @model_validator(mode="after")
    def _ordered(self):
        if self.count > 1 and not self.stop > self.start:
            raise ValueError(f"stop > start when count > 1 (found start {self.start:g}, stop {self.stop:g})")
        return self


class PbhSection(Section):
    """`thinwall pbh`: stabilisability of the lifted passive-arm model through the actuator
    (ch. 4.1) over a grid of speeds (rpm) and κ (N/m), sampled ``substeps`` times per element
    pass (1: the dissertation's sensor reading once per pass, k = 18)."""

    speed: SpeedGrid
    kappa: KappaValues
    substeps: PositiveInt = 1


class LqgWeights(Section):
    """LQR: Q = q_y CᵀC + q_x I, R = r I; Kalman: input noise w I, sensor noise v I, all on
    the scaled lifted model (design/lqg.py)."""

    q_y: NonNegativeFloat = 1.0
    q_x: PositiveFloat = 1e-6
    r: PositiveFloat = 1e-2
    w: PositiveFloat = 1.0
    v: PositiveFloat = 1e-2
    q_i: PositiveFloat = 1.0  # on the integrator states of the integral-action controller


class SettlingSection(Section):
    """The fast-settling design of ch. 4.3 (fig 4.5) at one ``speed`` (rpm) and ``kappa``
    (N/m; default the design target): the output-derivative LQR of ch. 6 with integral
    action, cost (4.6), weights for the unscaled signals (y in m, u in N; table 4.1 by
    default), the closed loop's response from rest to F_c0 over ``duration`` s, settled
    when every reading stays within ``band`` × its peak."""

    speed: PositiveFloat
    kappa: PositiveFloat | None = None
    W1: NonNegativeFloat = 6e5
    W2: NonNegativeFloat = 2e-2
    W3: NonNegativeFloat = 2e-3
    R: PositiveFloat = 1e-4
    R_d: PositiveFloat = 1e-4
    q_i: PositiveFloat = 2.1e9
    duration: PositiveFloat = 40.0
    band: Annotated[float, Field(gt=0, lt=1)] = 0.02
    # s: also tune R, R_d, W1-W3 (in that order) until the settling time on the plant meets
    # it (design/lqg.tune_settling), starting from the weights above; none: no tuning
    target_s: PositiveFloat | None = None


class DesignSection(Section):
    """`thinwall design`: an LQG controller per design speed (rpm) for ``target_kappa``
    (N/m) on the lifted passive-arm model (7 kept modes, one sample per element pass), and
    the κ range each keeps stable on the design model, on the plant with ``check_modes``
    modes (spillover) and on the plant semi-discretized ``check_substeps`` times finer with
    the same samples (the converged plant; its error estimated from half the sub-steps).
    Also the steady cut-surface offset at the target under ``cutting.static_force``, without
    and with integral action in the lifted domain (fig 4.4)."""

    # N/m; "max": the controlled lobe diagram (`thinwall design`'s /lobes/controlled_limit):
    # per speed the highest target whose LQG holds [0, target] on the exact closed loop
    target_kappa: PositiveFloat | Literal["max"]
    # rpm; with target_kappa "max" the default is the lobe grid (lobes.speed)
    speeds: Annotated[list[PositiveFloat], Field(min_length=1)] | None = None
    # with target_kappa "max": the limit also for these LQR control weights r (the envelope)
    limit_r: list[PositiveFloat] = []
    # with target_kappa "max": the limit also for the case's weights on design models of these
    # steps per pass (the envelope; each curve costs about m times the first: the lifted design
    # model and the controller grow with m)
    limit_substeps: list[Annotated[int, Field(ge=1, le=8)]] = []
    # with target_kappa "max": the bracket on the target is narrowed to this ratio
    limit_rtol: Annotated[float, Field(gt=0, le=0.5)] = 0.01
    weights: LqgWeights = LqgWeights()
    kappa: KappaGrid = KappaGrid(max=2e6, rtol=1e-3)
    check_modes: PositiveInt | None = None
    check_substeps: Annotated[int, Field(ge=2)] = 4
    # the LQG design model resolved this many steps per pass (the controller's 18 samples
    # unchanged); 1 is the dissertation's k = 18 ("as published"). auto: the published design
    # and beside it the resolved one, the smallest m of 1, 2, 4, 8 whose controller's range on
    # its design model agrees with its range on the exact closed loop to 1 % (design/lqg.py
    # resolved_design; needs exact_plant). The settling design and target_kappa max use 1 then
    design_substeps: Annotated[int, Field(ge=1, le=8)] | Literal["auto"] = "auto"
    # the ranges also on the exact closed loop of the plant (floquet/closed_loop.py; no
    # discretization of the plant): the range a user can trust. false skips it (the m-sub-step
    # plant with its error estimate is then the only check; it is on the unsafe side by 1-12 %)
    exact_plant: bool = True
    settling: SettlingSection | None = None

    @property
    def limit(self) -> bool:
        return self.target_kappa == "max"

    @property
    def limit_curves(self) -> list[tuple[float, int]]:
        """The controlled limit's rows in order, (LQR weight r, design model's steps per pass):
        the case's weights, each of ``limit_r``, then the case's weights on each of
        ``limit_substeps``."""
        m, r = self.published_substeps, self.weights.r
        return [(r, m), *((x, m) for x in self.limit_r), *((r, k) for k in self.limit_substeps)]

    @property
    def published_substeps(self) -> int:
        """The design model's steps per pass of the (first) design: 1 under auto."""
        return 1 if self.design_substeps == "auto" else self.design_substeps

    @model_validator(mode="after")
    def _finer_check(self):
        if self.speeds is None and not self.limit:
            raise ValueError("speeds: a list of design speeds (rpm) for a numeric target_kappa "
                             "(only target_kappa: max defaults to the lobe grid)")
        if not self.limit and (self.limit_r or self.limit_substeps):
            raise ValueError(f"limit_r and limit_substeps are curves of the controlled lobe diagram: they need "
                             f"target_kappa: max (found target_kappa {self.target_kappa:g})")
        if not self.check_substeps > self.published_substeps:
            raise ValueError(f"check_substeps > design_substeps: the converged plant must be finer than the design "
                             f"model (found check_substeps {self.check_substeps}, design_substeps {self.design_substeps})")
        if self.design_substeps == "auto" and not self.exact_plant and not self.limit:
            raise ValueError("design_substeps auto compares the design model with the exact closed loop: it needs "
                             "exact_plant true (found exact_plant false; or give design_substeps a number, 1: as published)")
        return self


class RobustWeightsSection(Section):
    """Weights of the generalised plant (design/robust.py), on the scaled signals: ``y`` on
    the readings ỹ, ``lam`` on the cutting force λ̃, ``force`` on the actuator forces,
    ``noise`` on the sensor noise, ``disturbance`` on the cutting-force disturbance."""

    y: PositiveFloat = 0.01
    lam: PositiveFloat = 0.001
    force: PositiveFloat = 0.001
    noise: PositiveFloat = 0.01
    disturbance: PositiveFloat = 1.0


class RobustSection(Section):
    """`thinwall robust`: μ-synthesis by D-K iteration (constant scales) at ``speed`` (rpm)
    for each κ range [low, high] (N/m) of ``ranges`` on the κ-isolated lift of the
    passive-arm model, resolved ``design_substeps`` times finer than one step per pass (the
    controller's 18 samples unchanged); each controller certified by the κ sweep on the design model and on
    the plant with ``check_substeps`` sub-steps per pass (the converged plant), reduced to
    the Hankel tolerance ``reduce_tol`` and certified again; beside it, the LQG controller
    of the design section for ``lqg_target`` (N/m) at the same speed. ``published``: also
    the "as published" design of each range (the k = 18 model, design_substeps 1) with its
    intervals on the exact plant and its design model, for the side-by-side figure (nothing
    is added when design_substeps is already 1)."""

    speed: PositiveFloat
    ranges: Annotated[list[Annotated[list[NonNegativeFloat], Field(min_length=2, max_length=2)]],
                      Field(min_length=1)]
    iterations: Annotated[int, Field(ge=1, le=20)] = 3
    design_substeps: Annotated[int, Field(ge=1, le=8)] = 1
    weights: RobustWeightsSection = RobustWeightsSection()
    kappa: KappaGrid = KappaGrid(max=1e6, rtol=1e-3)
    check_substeps: Annotated[int, Field(ge=2)] = 4
    reduce_tol: Annotated[float, Field(gt=0, lt=1)] = 1e-6
    lqg_target: PositiveFloat | None = None
    exact_plant: bool = True  # the intervals also on the exact closed loop (as design.exact_plant)
    published: bool = False  # also the k = 18 ("as published") design of each range, on the exact plant

    @field_validator("ranges")
    @classmethod
    def _ordered(cls, v):
        for lo, hi in v:
            if not lo < hi:
                raise ValueError(f"each range needs low < high, found [{lo:g}, {hi:g}]")
        return v

    @model_validator(mode="after")
    def _published_on_the_plant(self):
        if self.published and not self.exact_plant:
            raise ValueError("published compares the as-published design with the configured one on the exact "
                             "closed loop: it needs exact_plant true (found exact_plant false)")
        return self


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
    workpiece: WorkpieceSection = WorkpieceSection()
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
    tool: ToolSection | None = None
    cutting: Cutting = Cutting()
    sdm: Sdm = Sdm()
    lobes: Lobes | None = None
    pbh: PbhSection | None = None
    design: DesignSection | None = None
    robust: RobustSection | None = None
    sdof: SdofSection | None = None
    tune: Tune | None = None

    @property
    def has_part(self) -> bool:
        """A part with contacts (a generated tube or a modal file), not a 1-DOF or tuning case."""
        return self.tube is not None or self.workpiece.source != "generated"

    def modes_used(self, available: int) -> int:
        """How many of a part file's ``available`` modes the case uses: ``modes.compute``
        when given, else all of them."""
        return self.modes.compute if "compute" in self.modes.model_fields_set else available

    @property
    def meshed(self) -> bool:
        """The part has an FE model of ours (a generated tube or an imported mesh)."""
        return self.workpiece.source in ("generated", "mesh")

    @property
    def generated(self) -> bool:
        """The part is the tube thinwall meshes itself (FE checks, calibration, mode shapes)."""
        return self.workpiece.source == "generated"
