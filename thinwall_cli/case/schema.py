"""The case-file schema: one strict pydantic v2 model per section (unknown keys, wrong types
and out-of-range values are errors). Every field carries a description; reference.py renders
them, with the section docstrings, as docs/case-file.md."""
from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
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
    "ProcessDamping",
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
    material, clamp and contact sections), ``modal`` (a modal file from any FE code,
    docs/result-file.md "Modal file") or ``frf`` (a tap test: measured FRFs in a UFF file,
    whose modes are identified). A file's path is relative to the case file's folder."""

    source: Literal["generated", "mesh", "modal", "frf"] = Field(
        "generated",
        description="Where the part's modal model comes from: generated (the tube built from the tube, material, "
                    "mesh, clamp and contact sections), mesh (a volume mesh file), modal (a modal file written by any "
                    "FE code) or frf (tap-test FRFs in a UFF file).")
    file: str | None = Field(
        None,
        description="The part file, relative to the case file's folder; required by the sources mesh (Gmsh .msh, "
                    "Abaqus .inp, VTK .vtu ... read with meshio), modal (.npz, .h5/.hdf5 or .csv) and frf (UFF "
                    "type-58 FRFs), not allowed with generated.")
    units: Literal["m", "mm"] = Field(
        "m", description="Source mesh only: the unit of the mesh file's coordinates, m or mm.")
    axis: Literal["x", "y", "z"] = Field(
        "z",
        description="Source mesh only: the part's axis of revolution, x, y or z (x and y are turned onto z "
                    "cyclically). The chuck end is the mesh's lowest axial coordinate, the free end its highest.")
    origin: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.0, 0.0, 0.0),
        description="Source mesh only: a point on the part's axis, [x, y, z] in the mesh file's coordinates and "
                    "units (default the origin): the mesh is shifted by minus it before the axis is turned onto z.")
    band: tuple[NonNegativeFloat, PositiveFloat] | None = Field(
        None,
        description="Source frf only, and required there: the identification band [low, high] in Hz, low < high, "
                    "within the FRFs' lines.")
    tool_nodes: list[int] | None = Field(
        None,
        description="Source frf only: the UFF node of each tool position, in position order "
                    "(default 1 ... contact.positions).")
    arm_nodes: list[int] | None = Field(
        None,
        description="Source frf only: the UFF node of each arm position, one per tool position; needed when the "
                    "case has an arm section.")
    max_order: Annotated[int, Field(ge=4, le=200)] = Field(
        40, description="Source frf only: the highest LSCF model order of the stabilisation chart.")

    @model_validator(mode="after")
    def _file_for_source(self):
        if self.source != "generated" and not self.file:
            raise ValueError(f"source: {self.source} needs a file (its path)")
        if self.source == "generated" and self.file:
            raise ValueError("a file belongs to source: mesh, modal or frf (the generated tube reads none)")
        own = {"mesh": ("units", "axis", "origin"), "frf": ("band", "tool_nodes", "arm_nodes", "max_order")}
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

    frequency_hz: PositiveFloat = Field(description="Natural frequency of the mode, Hz.")
    damping_ratio: NonNegativeFloat = Field(description="Modal damping ratio ζ of the mode (dimensionless).")
    stiffness: PositiveFloat = Field(description="Modal stiffness of the mode at the tool tip, N/m.")


class ToolFrf(Section):
    """A tool-tip FRF: the radial driving-point receptance of the tool in a UFF file (path
    relative to the case file's folder), identified as the workpiece's FRFs are."""

    file: str = Field(
        description="UFF file (type-58 FRFs, SI) holding the tool tip's radial driving-point FRF, relative to the "
                    "case file's folder.")
    band: tuple[NonNegativeFloat, PositiveFloat] = Field(
        description="The identification band [low, high] in Hz, low < high, within the FRF's lines.")
    node: int = Field(1, description="The UFF node of the tool tip.")
    max_order: Annotated[int, Field(ge=4, le=200)] = Field(
        20, description="The highest LSCF model order of the stabilisation chart.")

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

    modes: Annotated[list[ToolMode], Field(min_length=1)] | None = Field(
        None, description="The tool's radial tool-tip modes, at least one; give either modes or frf.")
    frf: ToolFrf | None = Field(
        None,
        description="A tool-tip FRF from which the tool's modes are identified (k_j = ω_j² / φ_j²), instead of "
                    "modes.")

    @model_validator(mode="after")
    def _one_source(self):
        if (self.modes is None) == (self.frf is None):
            raise ValueError("expected either modes (f, zeta, k of each tool mode) or frf (a tool-tip FRF), not "
                             + ("both" if self.modes else "neither"))
        return self


class Tube(Section):
    """Dimensions of the generated tube (m), clamped at its z = 0 end. Table 3.1: inner
    diameter 24 cm, wall 6 mm; length not given."""

    inner_radius: PositiveFloat = Field(description="Inner (bore) radius of the tube, m.")
    thickness: PositiveFloat = Field(description="Wall thickness, m.")
    length: PositiveFloat = Field(description="Axial length from the chuck end (z = 0) to the free end, m.")


class MaterialSection(Section):
    """Isotropic linear-elastic material of the part (SI). Table 3.1: 7800 kg/m³, 21e7 Pa,
    ν = 0.3."""

    density: PositiveFloat = Field(description="Mass density, kg/m^3.")
    youngs_modulus: PositiveFloat = Field(description="Young's modulus E, Pa.")
    poisson_ratio: Annotated[float, Field(gt=-1.0, lt=0.5, allow_inf_nan=False)] = Field(
        description="Poisson's ratio ν (dimensionless).")


class MeshSection(Section):
    """Structured mesh of the generated tube; the dissertation's is 4 × 18 × 1 hex8 (fig 3.2)."""

    axial: PositiveInt = Field(4, description="Element rows along the axis.")
    circumferential: Annotated[int, Field(ge=3)] = Field(18, description="Elements around the circumference.")
    radial: PositiveInt = Field(1, description="Elements through the wall thickness.")
    element: Literal["hex8", "hex27"] = Field(
        "hex8", description="Element type: hex8 (trilinear, faceted) or hex27 (triquadratic, curved).")
    first_element_deg: FiniteFloat = Field(
        -90.0, description="Angle of the centre of element 1, degrees (-90: the -y side).")


class Clamp(Section):
    """Chuck jaws at the chuck end (z = 0 of the generated tube, the lowest axial coordinate of
    an imported mesh): nodes within ``length_fraction`` of the part's length from the chuck end
    and within half a jaw width of a jaw centre are encastred (default: three jaws 120° apart,
    each one paper element wide and one paper element row long). An imported mesh may name a
    node set instead (``group``)."""

    jaws: Annotated[int, Field(ge=0)] = Field(
        3, description="Number of jaws, equally spaced around the part (0: a free part; an imported mesh must be "
                       "clamped).")
    first_jaw_deg: FiniteFloat = Field(-90.0, description="Centre angle of the first jaw, degrees.")
    jaw_width_deg: Annotated[float, Field(gt=0, le=360, allow_inf_nan=False)] = Field(
        20.0, description="Angular width of each jaw, degrees.")
    length_fraction: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] = Field(
        0.25, description="Axial extent of the jaws from the chuck end, as a fraction of the part's length.")
    group: str | None = Field(
        None,
        description="Source mesh only, instead of the jaws: clamp the nodes of this named set of the mesh file "
                    "(a Gmsh physical group, an Abaqus NSET or ELSET).")

    @model_validator(mode="after")
    def _group_or_jaws(self):
        jaw_keys = [k for k in ("jaws", "first_jaw_deg", "jaw_width_deg", "length_fraction") if k in self.model_fields_set]
        if self.group is not None and jaw_keys:
            raise ValueError(f"a clamp group replaces the jaws: {', '.join(jaw_keys)} would be ignored")
        return self


class Contact(Section):
    """Contact positions of the tool (inner face) and arm (outer face) over one revolution: a
    circle of equally spaced angles at one axial position, or on an imported mesh a path of
    points. The tool point of a position is where the ray from the axis at its height and
    angle first meets the part (the bore), the arm point where it last leaves it."""

    positions: Annotated[int, Field(ge=1)] = Field(
        18,
        description="Number of contact positions, equally spaced over one revolution (18: one per element of the "
                    "paper mesh); with a modal or frf part it must equal the file's.")
    first_deg: FiniteFloat = Field(-90.0, description="Angle of position 1, degrees.")
    distance_from_free_end: PositiveFloat | None = Field(
        None,
        description="Axial distance of the contact circle from the free end, m (default: 1/8 of the part's "
                    "length, the face centres of the paper mesh's free-end row).")
    points: Annotated[list[tuple[FiniteFloat, FiniteFloat, FiniteFloat]], Field(min_length=2)] | None = Field(
        None,
        description="Source mesh only, instead of the circle: the contact path as points [x, y, z] (m, axis z) in "
                    "the order the tool meets them; each gives the ray from the axis at its height and angle.")

    @model_validator(mode="after")
    def _points_or_circle(self):
        circle = [k for k in ("positions", "first_deg", "distance_from_free_end") if k in self.model_fields_set]
        if self.points is not None and circle:
            raise ValueError(f"contact points replace the circle: {', '.join(circle)} would be ignored")
        return self


class Modes(Section):
    """`compute` modes are solved and stored; the plant keeps the first `keep` (2.12)."""

    compute: PositiveInt = Field(
        10,
        description="Number of modes solved and stored (a modal or frf part: default all of the file's or "
                    "identified modes).")
    keep: PositiveInt = Field(7, description="Number of lowest modes the plant keeps, at most compute.")


class Damping(Section):
    """Modal damping ratio ξ: one value for all modes or one per computed mode (3.1)."""

    ratio: NonNegativeFloat | list[NonNegativeFloat] = Field(
        description="Modal damping ratio ξ (dimensionless): one number for all modes, or a list of one per "
                    "computed mode (modes.compute). With a modal file it replaces the file's ratios.")


class StaticCheck(Section):
    """Static radial load check (table 3.3): force (N, outward positive) at a contact
    position (1-based, as the paper's element numbers), on the tool (inner) or arm face.
    Optional reference columns (m) are compared with ours in the result."""

    force: FiniteFloat = Field(8.0, description="Radial load, N, outward positive.")
    position: PositiveInt = Field(
        1, description="The contact position loaded, 1-based (as the paper's element numbers), at most "
                       "contact.positions.")
    face: Literal["inner", "outer"] = Field("inner", description="The face loaded: inner (the tool's) or outer (the arm's).")
    reference_fem_y: list[FiniteFloat] | None = Field(
        None,
        description="Reference global y displacements, m, one per contact position (table 3.3: the Abaqus "
                    "column), compared with ours in the result.")
    reference_modal_y: list[FiniteFloat] | None = Field(
        None,
        description="Reference global y displacements of the modal model, m, one per contact position (table 3.3: "
                    "the Matlab column), compared with ours in the result.")


class Checks(Section):
    """Checks of the generated tube's FE model, stored in the result file."""

    static: StaticCheck | None = Field(
        None, description="A static radial load check (table 3.3); generated tube only.")
    mesh_error: bool = Field(
        True,
        description="Generated tube or mesh file: estimate the discretisation error of each exact lobe table's "
                    "absolute limit on the mesh one refinement finer (a mesh file's elements split into 8 on its own "
                    "geometry, up to 300000 DOF, jaw clamps), or, on a mesh chosen by convergence, extrapolated from "
                    "the previous mesh of its sequence (stored with the table, printed, warned above 1 %).")
    identification_samples: Annotated[int, Field(ge=0, le=100)] = Field(
        10,
        description="Tap test (workpiece.source: frf): bootstrap identifications of the FRFs resampled with the "
                    "fit's own noise, whose spread of each exact lobe table's absolute limit is stored and printed "
                    "with a conservative value (the lowest); 0: none.")


class Calibration(Section):
    """Model updating: fit the tube length (and optionally E) to target ω² (rad²/s²)."""

    target_omega2: Annotated[list[PositiveFloat], Field(min_length=1)] = Field(
        description="Target eigenvalues ω², rad^2/s^2, ascending.")
    fit: list[Literal["length", "youngs_modulus"]] = Field(
        ["length"], description="The parameters fitted: [length] or [length, youngs_modulus].")
    length_bounds: tuple[PositiveFloat, PositiveFloat] = Field(
        (0.05, 2.0), description="Bounds [low, high] of the fitted tube length, m, low < high.")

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
    ``precompression`` (α1, m) enters the cut-surface simulation of the design study
    (ch. 4.3); the lobes do not depend on it."""

    m2: PositiveFloat = Field(description="Effective mass of the robot arm (frame), kg.")
    m3: PositiveFloat = Field(description="Equivalent mass of the actuator (piezo stack), kg.")
    K2: NonNegativeFloat = Field(description="Contact (roller) stiffness to the workpiece, N/m.")
    K3: PositiveFloat = Field(description="Robot stiffness to ground, N/m.")
    K4: PositiveFloat = Field(description="Actuator stiffness, N/m.")
    C2: NonNegativeFloat = Field(description="Contact damping to the workpiece, N s/m.")
    C3: NonNegativeFloat = Field(description="Robot damping to ground, N s/m.")
    C4: NonNegativeFloat = Field(description="Actuator damping, N s/m.")
    precompression: FiniteFloat = Field(
        0.0,
        description="Contact precompression α1, m; used by the cut-surface simulation of the design study "
                    "(ch. 4.3), not by the lobes.")


class ProcessDamping(Section):
    """Process damping (indentation model; docs/methods/process-damping.md): at low surface
    speed the tool's flank rubs the wavy surface and damps chatter, a radial force
    F_pd = −C_i (b/V) ẏ on the workpiece, b the width of cut, V = 2πRn/60 the surface speed
    at the cutting radius R, ẏ the rate of the chip's displacement y. With κ = K_c b it adds
    −κν ẏ to the cutting law, ν = C_i/(K_c V) s: needs ``cutting.specific_force``. Used by the
    lobes (exact, sdm, isolated); the regenerative-only table is stored beside each lobe table
    for comparison (`/lobes/<variant>_regenerative`). Not modelled by the controller studies
    (pbh, design, robust: a case error). There is no default C_i: it depends on the tool's
    clearance face, edge and wear as much as on the material; identify it for your tool and
    material (docs/assumptions.md)."""

    coefficient: NonNegativeFloat = Field(
        description="Indentation coefficient C_i, N/m (force per unit width of cut per unit slope ẏ/V of the "
                    "wavy surface); 0 leaves the regenerative law alone.")
    radius: PositiveFloat | None = Field(
        None,
        description="Cutting radius R, m, of the surface speed V = 2πRn/60 (default: the contact circle's radius: "
                    "the generated tube's inner radius, an imported mesh's mean radius of its tool points; "
                    "required for a modal-file or tap-test part).")


class Cutting(Section):
    """Cutting law (2.15): overlap μ ∈ [0, 1] and static force F_c0 (N). ``static_force``
    enters the cut-surface simulation of the design study (ch. 4.3); the lobes do not
    depend on it. The cutting stiffness is κ = K_c · b (the specific cutting force times the
    chip width); with ``specific_force`` the lobes are also given as the limiting width of
    cut b_lim = κ_crit / K_c (mm). ``process_damping`` adds the flank's indentation force of
    low surface speeds."""

    overlap: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = Field(
        1.0, description="Overlap factor μ of successive cuts (1: full overlap, the worst case).")
    static_force: FiniteFloat = Field(
        0.0,
        description="Static cutting force F_c0, N; used by the cut-surface simulation of the design study "
                    "(ch. 4.3), not by the lobes.")
    specific_force: PositiveFloat | str | None = Field(
        None,
        description="Specific cutting force K_c, N/m^2, or a material name for a typical handbook K_c (a measured "
                    "K_c is better): "
                    + ", ".join(f"{name} ({value / 1e9:g}e9)" for name, value in SPECIFIC_FORCE.items())
                    + " N/m^2.")

    @field_validator("specific_force", mode="before")
    @classmethod
    def _known_material(cls, v):
        if isinstance(v, str) and v not in SPECIFIC_FORCE:
            raise ValueError(f"a K_c in N/m² or one of {', '.join(SPECIFIC_FORCE)}")
        return v

    process_damping: ProcessDamping | None = Field(
        None, description="Process damping of low surface speeds (needs specific_force); none: the regenerative law "
                          "alone.")

    @property
    def damped(self) -> bool:
        """Process damping is on (a section with a non-zero coefficient)."""
        return self.process_damping is not None and self.process_damping.coefficient > 0


class Sdm(Section):
    """Semi-discretization (methods `sdm`, `isolated`; not used by `exact`): sub-steps m per
    element pass (k = positions · m), or "auto": Richardson on m and 2m, doubled until the
    estimated relative error of κ_crit is below `tolerance` (at most `max_substeps`);
    delayed-state weights (2.22)."""

    substeps: PositiveInt | Literal["auto"] = Field(
        "auto",
        description="Sub-steps m per element pass (k = positions · m), or auto: m doubled from 2 steps per period "
                    "of the plant's fastest mode, with Richardson extrapolation on m and 2m, until the estimated "
                    "relative error of κ_crit is below tolerance.")
    tolerance: Annotated[float, Field(gt=0, lt=0.5, allow_inf_nan=False)] = Field(
        1e-3, description="Substeps auto: the relative error of κ_crit to reach.")
    max_substeps: PositiveInt = Field(64, description="Substeps auto: the largest m tried.")
    weights: tuple[NonNegativeFloat, NonNegativeFloat] = Field(
        (0.5, 0.5), description="Delayed-state weights [w_a, w_b] of (2.22), summing to 1.")

    @field_validator("weights")
    @classmethod
    def _sum_to_one(cls, v):
        if abs(v[0] + v[1] - 1.0) > 1e-12:
            raise ValueError("weights must sum to 1")
        return v


class SpeedGrid(Section):
    """Spindle speeds (rpm): ``count`` values evenly spaced from ``start`` to ``stop``."""

    start: PositiveFloat = Field(description="First spindle speed, rpm.")
    stop: PositiveFloat = Field(
        description="Last spindle speed, rpm: above start when count > 1, equal to start when count is 1.")
    count: PositiveInt = Field(description="Number of speeds, evenly spaced from start to stop.")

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

    max: PositiveFloat = Field(2e6, description="Upper end of the search, N/m; crossings are reported up to it.")
    min: PositiveFloat = Field(
        1e2, description="κ below which the initial scan is linear and above which it is geometric, N/m; below max.")
    scan_points: Annotated[int, Field(ge=2)] = Field(40, description="Number of initial evaluations from 0 to max.")
    rtol: Annotated[float, Field(gt=0, lt=0.1)] = Field(
        1e-4, description="Relative tolerance to which each crossing is located.")

    @model_validator(mode="after")
    def _ordered(self):
        if not self.min < self.max:
            raise ValueError(f"min < max (found min {self.min:g}, max {self.max:g})")
        return self


class Lobes(Section):
    """Stability-lobe sweeps of the tube (`variants` × `methods`) or of the 1-DOF model: the
    critical cutting stiffness κ_crit at each speed of the grid."""

    variants: list[Literal["no_arm", "passive_arm"]] = Field(
        ["no_arm"],
        description="The plants swept: no_arm (the part alone) and passive_arm (with the robot arm; needs an arm "
                    "section).")
    methods: list[Literal["exact", "sdm", "isolated"]] = Field(
        ["exact"],
        description="The methods: exact (Floquet, no discretization error), sdm (the semi-discretization of "
                    "ch. 2) and isolated (the κ-isolated discretization of ch. 5).")
    speed: SpeedGrid = Field(description="The spindle-speed grid, rpm.")
    kappa: KappaGrid = Field(KappaGrid(), description="The certified κ search at each speed, N/m.")
    crossings: Literal["edges", "all", "first"] = Field(
        "edges",
        description="The crossings stored: edges (the edges of the stable set up to kappa.max), all (every "
                    "crossing: the count function) or first (up to the first loss of stability, with any crossing "
                    "found within 5 % above it).")
    trace: Literal["auto", "all", "none"] = Field(
        "auto",
        description="Exact tables: the lobe curve between grid speeds traced by continuation (branches, cusps, "
                    "minima; the absolute limit is the lowest traced minimum). auto: intervals wider than two "
                    "lobes traced to their first lobe minimum only; all: every interval whole; none: the grid only.")


class KappaValues(Section):
    """``count`` κ values (N/m) from ``start`` to ``stop``, geometric (``log``) or linear."""

    start: PositiveFloat = Field(description="First κ, N/m.")
    stop: PositiveFloat = Field(description="Last κ, N/m; above start when count > 1.")
    count: PositiveInt = Field(description="Number of κ values.")
    spacing: Literal["log", "linear"] = Field("log", description="Spacing of the values: log (geometric) or linear.")

    @model_validator(mode="after")
    def _ordered(self):
        if self.count > 1 and not self.stop > self.start:
            raise ValueError(f"stop > start when count > 1 (found start {self.start:g}, stop {self.stop:g})")
        return self


class PbhSection(Section):
    """`thinwall pbh`: stabilisability of the lifted passive-arm model through the actuator
    (ch. 4.1) over a grid of speeds (rpm) and κ (N/m), sampled ``substeps`` times per element
    pass (1: the dissertation's sensor reading once per pass, k = 18). Needs an arm section."""

    speed: SpeedGrid = Field(description="The spindle-speed grid, rpm.")
    kappa: KappaValues = Field(description="The κ values, N/m.")
    substeps: PositiveInt = Field(
        1, description="Steps per element pass of the lift (1: the sensor read once per pass, k = 18).")


class LqgWeights(Section):
    """LQR: Q = q_y CᵀC + q_x I, R = r I; Kalman: input noise w I, sensor noise v I, all on
    the scaled lifted model."""

    q_y: NonNegativeFloat = Field(1.0, description="LQR weight q_y on the outputs, in Q = q_y CᵀC + q_x I.")
    q_x: PositiveFloat = Field(1e-6, description="LQR weight q_x on every state, in Q = q_y CᵀC + q_x I.")
    r: PositiveFloat = Field(1e-2, description="LQR control weight, R = r I.")
    w: PositiveFloat = Field(1.0, description="Kalman input-noise intensity, w I.")
    v: PositiveFloat = Field(1e-2, description="Kalman sensor-noise intensity, v I.")
    q_i: PositiveFloat = Field(1.0, description="Weight on the integrator states of the integral-action controller.")


class SettlingSection(Section):
    """The fast-settling design of ch. 4.3 (fig 4.5) at one ``speed`` (rpm) and ``kappa``
    (N/m; default the design target): the output-derivative LQR of ch. 6 with integral
    action, cost (4.6), weights for the unscaled signals (y in m, u in N; table 4.1 by
    default), the closed loop's response from rest to F_c0 over ``duration`` s, settled
    when every reading stays within ``band`` × its peak."""

    speed: PositiveFloat = Field(description="Spindle speed, rpm.")
    kappa: PositiveFloat | None = Field(
        None, description="Cutting stiffness κ, N/m (default: design.target_kappa; needed when that is max).")
    W1: NonNegativeFloat = Field(6e5, description="Weight on the readings y (m).")
    W2: NonNegativeFloat = Field(
        2e-2, description="Weight on dy/dt, the delta-domain derivative over a revolution.")
    W3: NonNegativeFloat = Field(2e-3, description="Weight on d²y/dt², the second delta-domain derivative.")
    R: PositiveFloat = Field(1e-4, description="Weight on the actuator force u (N).")
    R_d: PositiveFloat = Field(1e-4, description="Weight on du/dt.")
    q_i: PositiveFloat = Field(2.1e9, description="Weight on the integrator of y.")
    duration: PositiveFloat = Field(40.0, description="Length of the response from rest to F_c0, s.")
    band: Annotated[float, Field(gt=0, lt=1)] = Field(
        0.02, description="Settled when every reading stays within band × its peak.")
    target_s: PositiveFloat | None = Field(
        None,
        description="Settling time to reach, s: R, R_d, W1-W3 are then tuned in that order (× 0.1 ... 1e-4, 10, "
                    "100 each), starting from the weights above, until the settling time on the plant meets it "
                    "(default: no tuning).")


class DesignSection(Section):
    """`thinwall design`: an LQG controller per design speed (rpm) for ``target_kappa``
    (N/m) on the lifted passive-arm model (7 kept modes, one sample per element pass), and
    the κ range each keeps stable on the design model, on the plant with ``check_modes``
    modes (spillover) and on the plant semi-discretized ``check_substeps`` times finer with
    the same samples (the converged plant; its error estimated from half the sub-steps).
    Also the steady cut-surface offset at the target under ``cutting.static_force``, without
    and with integral action in the lifted domain (fig 4.4). Needs an arm section."""

    target_kappa: PositiveFloat | Literal["max"] = Field(
        description="The design target κ, N/m, or max: the controlled lobe diagram (per speed the highest target "
                    "whose LQG holds all of [0, target] on the exact closed loop).")
    speeds: Annotated[list[PositiveFloat], Field(min_length=1)] | None = Field(
        None,
        description="The design speeds, rpm; required with a numeric target_kappa (with max the default is the "
                    "lobe grid, lobes.speed).")
    limit_r: list[PositiveFloat] = Field(
        [], description="target_kappa max only: the limit also for these LQR control weights r (the envelope).")
    limit_substeps: list[Annotated[int, Field(ge=1, le=8)]] = Field(
        [],
        description="target_kappa max only: the limit also for the case's weights on design models of these steps "
                    "per pass (the envelope; each curve costs about m times the first).")
    limit_rtol: Annotated[float, Field(gt=0, le=0.5)] = Field(
        0.01, description="target_kappa max only: the bracket on each limit is narrowed to this ratio.")
    weights: LqgWeights = Field(LqgWeights(), description="The LQR and Kalman weights on the scaled lifted model.")
    kappa: KappaGrid = Field(
        KappaGrid(max=2e6, rtol=1e-3), description="The certified search of each controller's κ range, N/m.")
    check_modes: PositiveInt | None = Field(
        None, description="Modes of the spillover plant, at most modes.compute (default: modes.compute).")
    check_substeps: Annotated[int, Field(ge=2)] = Field(
        4,
        description="Sub-steps per element pass of the converged plant, with the same samples; above the design "
                    "model's steps per pass.")
    design_substeps: Annotated[int, Field(ge=1, le=8)] | Literal["auto"] = Field(
        "auto",
        description="Steps per pass of the LQG design model, the controller's 18 samples unchanged (1: the "
                    "dissertation's k = 18, as published). auto: the published design and beside it the first m of "
                    "1, 2, 4, 8 whose range on its design model agrees with the exact closed loop to 1 % (needs "
                    "exact_plant; settling and target_kappa max use 1).")
    exact_plant: bool = Field(
        True,
        description="The ranges also on the exact closed loop of the plant (no discretization: the range to "
                    "trust); false leaves only the m-sub-step plant, 1-12 % on the unsafe side.")
    settling: SettlingSection | None = Field(
        None, description="The fast-settling design of ch. 4.3 (fig 4.5) with integral action.")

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
    """Weights of the generalised plant, on the scaled signals: ``y`` on the readings ỹ,
    ``lam`` on the cutting force λ̃, ``force`` on the actuator forces, ``noise`` on the sensor
    noise, ``disturbance`` on the cutting-force disturbance."""

    y: PositiveFloat = Field(0.01, description="Weight on the scaled readings ỹ.")
    lam: PositiveFloat = Field(0.001, description="Weight on the scaled cutting force λ̃.")
    force: PositiveFloat = Field(0.001, description="Weight on the scaled actuator forces.")
    noise: PositiveFloat = Field(0.01, description="Weight on the sensor noise.")
    disturbance: PositiveFloat = Field(1.0, description="Weight on the cutting-force disturbance.")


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
    is added when design_substeps is already 1). Needs an arm section."""

    speed: PositiveFloat = Field(description="Spindle speed, rpm.")
    ranges: Annotated[list[Annotated[list[NonNegativeFloat], Field(min_length=2, max_length=2)]],
                      Field(min_length=1)] = Field(
        description="The κ ranges [low, high], N/m, low < high; one controller each.")
    iterations: Annotated[int, Field(ge=1, le=20)] = Field(
        3, description="Number of D-K iterations (the controller of the lowest μ bound is kept).")
    design_substeps: Annotated[int, Field(ge=1, le=8)] = Field(
        1,
        description="Steps per pass of the κ-isolated design model (1: the dissertation's k = 18); the "
                    "controller's 18 samples are unchanged.")
    weights: RobustWeightsSection = Field(
        RobustWeightsSection(), description="Weights of the generalised plant, on the scaled signals.")
    kappa: KappaGrid = Field(KappaGrid(max=1e6, rtol=1e-3), description="The certifying κ sweep, N/m.")
    check_substeps: Annotated[int, Field(ge=2)] = Field(
        4, description="Sub-steps per element pass of the converged plant, with the same samples.")
    reduce_tol: Annotated[float, Field(gt=0, lt=1)] = Field(
        1e-6, description="Hankel tolerance of the controller reduction.")
    lqg_target: PositiveFloat | None = Field(
        None,
        description="Target κ (N/m) of the LQG of ch. 4 computed at the same speed for comparison (default: "
                    "design.target_kappa; needed when that is max).")
    exact_plant: bool = Field(
        True, description="The intervals also on the exact closed loop of the plant (as design.exact_plant).")
    published: bool = Field(
        False,
        description="Also the k = 18 (as published) design of each range, on the exact plant, beside it (needs "
                    "exact_plant; nothing is added when design_substeps is 1).")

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
    of the Nyquist plot of fig 5.5. With it, tube, material and damping are not needed."""

    mass: PositiveFloat = Field(description="Modal mass, kg.")
    stiffness: PositiveFloat = Field(description="Modal stiffness, N/m.")
    damping_ratio: Annotated[float, Field(gt=0, lt=1, allow_inf_nan=False)] = Field(
        description="Damping ratio ζ (dimensionless).")
    steps: list[Annotated[int, Field(ge=2)]] = Field(
        [18, 36, 72, 144], description="Even step counts k per period of the semi-discretized lobes (fig 5.8).")
    nyquist_rpm: PositiveFloat = Field(400.0, description="Speed of the Nyquist plot (fig 5.5), rpm.")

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

    domain: Literal["continuous", "discrete"] = Field(
        description="continuous (ρ = d/dt) or discrete (z-domain matrices, converted to the delta domain by "
                    "(7.15)).")
    A: Matrix = Field(description="State matrix, n × n, as a list of rows.")
    B: Matrix = Field(description="Input matrix, n rows.")
    C: Matrix = Field(description="Output matrix, n columns.")
    dt: PositiveFloat | None = Field(None, description="Sampling time, s; required for a discrete model.")


class TuneWeights(Section):
    """Weights of (6.16): Q0 diagonal (plant states, then integrator states), R on u …
    ρ^{p−1}u, R_v on v = ρ^p u, W on y … ρ^N y (one value per derivative order)."""

    Q0: list[NonNegativeFloat] = Field(
        description="Diagonal of Q0: one weight per plant state, then one per integrator state.")
    R_inputs: list[PositiveFloat] = Field(
        description="Weights on u ... ρ^(p-1) u, one per derivative order (input_order values).")
    R_v: PositiveFloat = Field(description="Weight on v = ρ^p u.")
    W: list[NonNegativeFloat] = Field(
        description="Weights on y ... ρ^N y, one per derivative order (output_order + 1 values).")


class LqrSweep(Section):
    """One regulator sweep: ``W`` (entry ``index``, 0 = y), ``Q0_identity`` (Q0 = β I) or
    ``Q0_output`` (Q0 = β CᵀC) on the plant states, the integrator weights kept.
    ``base_Q0_output``: this sweep's base has Q0 = β CᵀC on the plant states instead of the
    case's Q0 (fig 7.8: the derivative weights on the conventional base). ``figure``: sweeps
    with the same figure name are drawn in one figure (default: the sweep's name)."""

    name: str = Field(description="Name of the sweep.")
    parameter: Literal["W", "Q0_identity", "Q0_output"] = Field(
        description="The weight swept: W (the entry index), Q0_identity (Q0 = β I on the plant states) or "
                    "Q0_output (Q0 = β CᵀC on the plant states).")
    index: Annotated[int, Field(ge=0)] = Field(
        0, description="Parameter W only: the derivative order swept (0 = y), at most output_order.")
    values: Annotated[list[NonNegativeFloat], Field(min_length=1)] = Field(
        description="The values swept (the W entry or β).")
    observer: bool = Field(
        False, description="Observer-based (LQG) step responses instead of state feedback; needs an estimator.")
    base_Q0_output: NonNegativeFloat | None = Field(
        None,
        description="β of a base Q0 = β CᵀC on the plant states, instead of the case's Q0 (default: the case's "
                    "Q0).")
    figure: str | None = Field(
        None, description="Sweeps with the same figure name are drawn in one figure (default: the sweep's name).")
    title: str | None = Field(None, description="Title of the sweep (default: one made from its name).")


class EstimatorSection(Section):
    """The dual Kalman design (6.4): x⁺ = A x + B1 w, y = C x + D21 w (z-domain), weights W
    on the noise channels and optional W_derivative on their δ-derivatives; impulse tests
    on the estimation error of state ``state`` (0-based). Discrete models only."""

    B1: Matrix = Field(description="Noise input matrix B1 of x⁺ = A x + B1 w, one column per noise channel.")
    D21: Matrix = Field(description="Noise feedthrough D21 of y = C x + D21 w, one column per noise channel.")
    W: list[PositiveFloat] = Field(description="Weight on each noise channel.")
    W_derivative: list[NonNegativeFloat] | None = Field(
        None, description="Weight on each noise channel's δ-derivative (default: none).")
    state: Annotated[int, Field(ge=0)] = Field(
        0, description="The state (0-based) whose estimation error the impulse tests report.")
    steps: Annotated[int, Field(ge=10)] = Field(400, description="Length of the impulse tests, in time steps.")


class EstimatorSweep(Section):
    """One estimator sweep over ``W`` or ``W_derivative`` entries ``indices`` (set together),
    with unit noise impulses ``impulses`` = [[time (s), channel], ...]."""

    name: str = Field(description="Name of the sweep.")
    parameter: Literal["W", "W_derivative"] = Field(description="The weights swept: W or W_derivative.")
    indices: Annotated[list[Annotated[int, Field(ge=0)]], Field(min_length=1)] = Field(
        description="The entries swept, set together (0-based).")
    values: Annotated[list[NonNegativeFloat], Field(min_length=2)] = Field(description="The values swept.")
    impulses: list[tuple[NonNegativeFloat, Annotated[int, Field(ge=0)]]] = Field(
        description="Unit noise impulses, each [time (s), noise channel (0-based)].")


class Tune(Section):
    """`thinwall tune`: output-derivative LQR (and its Kalman dual) for a user's model (a case
    of its own; no part needed)."""

    model: TuneModel = Field(description="The user's plant.")
    integrator: bool = Field(True, description="Output integrators, ρ x_i = r - y.")
    output_order: Annotated[int, Field(ge=0)] = Field(description="N: y ... ρ^N y are penalised.")
    input_order: PositiveInt = Field(1, description="p: the new input is v = ρ^p u.")
    weights: TuneWeights = Field(description="The weights of (6.16).")
    t_final: PositiveFloat = Field(description="Step-response length, s.")
    samples: Annotated[int, Field(ge=10)] = Field(
        2001, description="Samples of the step response of a continuous model.")
    sweeps: list[LqrSweep] = Field([], description="Regulator sweeps.")
    estimator: EstimatorSection | None = Field(
        None, description="The dual Kalman design (discrete models only).")
    estimator_sweeps: list[EstimatorSweep] = Field([], description="Estimator sweeps; they need an estimator.")
    observer_initial_state: list[FiniteFloat] | None = Field(
        None, description="Plant initial state of the observer-based sweeps, unknown to the filter.")
    step_reference: Annotated[int, Field(ge=0)] = Field(
        0, description="The reference stepped (the others 0) and the output measured, 0-based.")


class PassSection(Section):
    """A pass along the bore (`thinwall pass`, `run`): the tool moves from station to station
    (axial distances from the free end, in pass order), the wall behind it thinned by
    ``depth``. Each station's part is the in-process one: for the generated tube the mesh is
    rebuilt with the bore machined ``depth`` deeper from ``start`` to the station; an imported
    mesh or modal part gives one in-process file per station (``parts``), or, for a mesh,
    only the contact moves. The lobes section's variants, speeds and κ range are mapped at
    every station."""

    start: NonNegativeFloat | None = Field(
        None, description="Distance of the first station from the free end, m (with stop and count).")
    stop: NonNegativeFloat | None = Field(
        None, description="Distance of the last station from the free end, m; below start: a pass toward the free end.")
    count: Annotated[int, Field(ge=1)] | None = Field(None, description="Number of stations from start to stop.")
    stations: Annotated[list[NonNegativeFloat], Field(min_length=1)] | None = Field(
        None, description="Instead of start, stop, count: the stations' distances from the free end, m, in pass order.")
    depth: NonNegativeFloat = Field(
        0.0,
        description="Radial depth removed by the pass, m (the chip thickness direction of the cutting law): the bore "
                    "is machined this much deeper behind the tool (generated tube; 0: the finished part, only the "
                    "contact moves).")
    width: PositiveFloat | None = Field(
        None,
        description="The planned width of cut b, m (κ = K_c b; needs cutting.specific_force): the summary says at "
                    "which stations it is stable without the arm, where the arm is needed and where neither holds.")
    arm: Literal["follow", "fixed"] = Field(
        "follow",
        description="Where the arm sits: follow (at the tool's station plus arm_offset) or fixed (at "
                    "contact.distance_from_free_end, default an eighth of the length from the free end).")
    arm_offset: FiniteFloat = Field(
        0.0, description="Arm follow only: the arm's axial distance behind the tool, m (positive: toward the chuck).")
    parts: Annotated[list[str], Field(min_length=1)] | None = Field(
        None,
        description="Source mesh or modal: one in-process part file per station (relative to the case file's "
                    "folder), of the workpiece's source type; default (mesh) the one part, only the contact moving.")
    gain: Annotated[float, Field(ge=0, allow_inf_nan=False)] = Field(
        0.1,
        description="The speed programme changes speed between segments of the pass only where that raises the "
                    "segment's stable depth by more than this fraction.")
    form_speed: PositiveFloat | None = Field(
        None, description="Spindle speed of the form along the pass, rpm (default: the programme's first speed).")

    @model_validator(mode="after")
    def _stations_given(self):
        grid = [k for k in ("start", "stop", "count") if getattr(self, k) is not None]
        if self.stations is not None and grid:
            raise ValueError(f"stations replace start, stop and count: {', '.join(grid)} would be ignored")
        if self.stations is None and len(grid) != 3:
            raise ValueError("give the stations: start, stop and count, or a list stations")
        if self.stations is None and self.count == 1 and self.start != self.stop:
            raise ValueError(f"stop = start when count = 1 (found start {self.start:g}, stop {self.stop:g})")
        if self.stations is None and self.count > 1 and self.start == self.stop:
            raise ValueError("start and stop must differ when count > 1")
        if self.parts is not None and len(self.parts) != len(self.distances):
            raise ValueError(f"parts: expected one file per station ({len(self.distances)}); found {len(self.parts)}")
        return self

    @property
    def distances(self) -> list[float]:
        """The stations' distances from the free end (m), in pass order."""
        if self.stations is not None:
            return list(self.stations)
        return [float(x) for x in np.linspace(self.start, self.stop, self.count)]


class Case(Section):
    """A whole case file: the tube sections, or an ``sdof`` section for the 1-DOF model."""

    name: str | None = Field(None, description="Name of the case (default: the file name without .yaml).")
    description: str | None = Field(None, description="Free text describing the case.")
    workpiece: WorkpieceSection = Field(
        WorkpieceSection(), description="Where the part's modal model comes from (default: the generated tube).")
    tube: Tube | None = Field(
        None, description="The generated tube's dimensions; required with workpiece.source generated.")
    material: MaterialSection | None = Field(
        None, description="The part's material; required with workpiece.source generated or mesh.")
    mesh: MeshSection | None = Field(
        None, description="The generated tube's mesh; omitted (or `auto`): chosen by convergence of the kept modes, "
                          "hex27 refined 4 x 18 x 1, 8 x 36 x 1, ... until their estimated error is below 1 % "
                          "(docs/methods/fem.md). The dissertation's mesh is 4 x 18 x 1 hex8.")
    clamp: Clamp = Field(Clamp(), description="The chuck jaws (or, on an imported mesh, a clamped node set).")
    contact: Contact = Field(Contact(), description="The contact positions of the tool and the arm.")
    modes: Modes = Field(Modes(), description="How many modes are computed and kept.")
    damping: Damping | None = Field(
        None, description="Modal damping; required with workpiece.source generated or mesh.")
    checks: Checks = Field(Checks(), description="Checks of the generated tube's FE model.")
    calibration: Calibration | None = Field(None, description="Model updating for `thinwall calibrate`.")
    arm: Arm | None = Field(
        None, description="The robot arm; needed by the passive_arm variant and by pbh, design and robust.")
    tool: ToolSection | None = Field(None, description="A flexible tool (default: a rigid tool).")
    cutting: Cutting = Field(Cutting(), description="The cutting law.")
    sdm: Sdm = Field(Sdm(), description="Settings of the semi-discretized methods (sdm, isolated).")
    lobes: Lobes | None = Field(None, description="Stability-lobe sweeps (`thinwall lobes`).")
    pbh: PbhSection | None = Field(None, description="The stabilisability map (`thinwall pbh`).")
    design: DesignSection | None = Field(None, description="LQG controller designs (`thinwall design`).")
    robust: RobustSection | None = Field(None, description="μ-synthesis controller designs (`thinwall robust`).")
    sdof: SdofSection | None = Field(
        None, description="A 1-DOF model instead of a part (then tube, material and damping are not needed).")
    tune: Tune | None = Field(None, description="Output-derivative LQR and Kalman tuning (`thinwall tune`).")
    machining_pass: PassSection | None = Field(
        None, alias="pass",
        description="A pass along the bore: the lobes at every station of the in-process part (`thinwall pass`).")

    @field_validator("mesh", mode="before")
    @classmethod
    def _auto_mesh(cls, value):
        return None if value == "auto" else value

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
