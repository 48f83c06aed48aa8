"""The pass map: the exact lobes at every station of a pass along the bore, the speed
programme and the width of cut that stay stable along the whole pass, and the form the pass
leaves.

Each station's in-process part (part/stations.py) is solved once and cached in the result
file by content (``/pass/stations``); every (station, speed) point is one certified exact
search (the same `methods.boundary.speed_boundary` as ``thinwall lobes``), all of them in one
parallel sweep, flushed as they finish and resumed on a rerun from the same inputs.

Programme (docs/methods/pass.md). Per speed the pass's stable limit is the minimum over
the stations, with the station that limits it; the best single speed maximises it. The
speed programme splits the pass into segments of consecutive stations, each cut at its own
best speed: a segment is split (at the station that makes the lower half best) only where
both halves gain more than ``pass.gain`` over the segment, recursively. Every limit in the
programme is a certified κ_crit at a grid speed (the speeds a machinist would set), never an
interpolation between them.

Form. With ``cutting.static_force`` the wall's periodic steady deflection under the tool at
each station and position (`methods.form.periodic_form`) at ``pass.form_speed`` (default
the programme's first speed), per variant: positive is material left on the bore.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from thinwall_cli.case import LoadedCase
from thinwall_cli.case.messages import plural
from thinwall_cli.methods.boundary import speed_boundary
from thinwall_cli.methods.exact.search import Exact
from thinwall_cli.methods.form import periodic_form
from thinwall_cli.part.modes import PartModes
from thinwall_cli.part.stations import (
    cached_workpiece,
    nominal_case,
    pass_stations,
    station_inputs,
    station_workpiece,
)
from thinwall_cli.plant.adapters import arm_of, plant_variant, process_damping_of, specific_force_of, tool_of
from thinwall_cli.results.store import ATTRS, read_result, write_result
from thinwall_cli.studies.lobes import damped_inputs, kappa_scan, speeds
from thinwall_cli.studies.resume import digest, resumable_sweep

PENDING = -1
COLUMNS = (("kappa_crit", "kappa_crit", np.nan), ("status", "status", PENDING),
           ("certified", "certified", False), ("chatter_frequency_hz", "chatter_hz", np.nan),
           ("rho_at_zero", "rho_at_zero", np.nan), ("crossings_checked_to", "checked_to", np.nan))


@dataclass(frozen=True)
class PassPoint:
    """One task of the pass sweep: a station's exact model at one speed."""

    variant: str
    station: int
    rpm: float
    model: Exact

    @property
    def label(self) -> str:
        return f"{self.variant} station {self.station + 1}, {self.rpm:g} rpm"

    def __float__(self) -> float:
        return self.rpm


def point_boundary(_, point: PassPoint, scan):
    """One (station, speed) point (top-level, so workers can unpickle it)."""
    return speed_boundary(point.model, point.rpm, scan)


@dataclass(frozen=True)
class LimitPoint:
    """One task of the active-arm sweep: a station's controlled limit at one speed."""

    station: int
    rpm: float
    task: object  # studies.limit.LimitTask

    @property
    def label(self) -> str:
        return f"active arm, station {self.station + 1}, {self.rpm:g} rpm"

    def __float__(self) -> float:
        return self.rpm


def point_limit(_, point: LimitPoint, scan):
    """One station's controlled limit (top-level, so workers can unpickle it)."""
    from thinwall_cli.studies.limit import limit_at_speed

    return limit_at_speed(point.task, point.rpm, scan)


def pass_inputs(case) -> dict:
    """What the pass tables depend on: the lobe inputs and the pass's stations (JSON-able)."""
    out = damped_inputs(nominal_case(case))  # with process damping, its coefficient, radius and K_c
    out["pass"] = case.machining_pass.model_dump(mode="json", exclude={"gain", "form_speed", "width"})
    return out


def _part_tree(part: PartModes, inputs_sha: str) -> dict:
    tree = {"omega2": part.omega2, "damping_ratio": part.damping_ratio, "tool": part.tool,
            "angle_deg": part.angle_deg, ATTRS: {"inputs_sha256": inputs_sha, "source": part.source}}
    if part.arm is not None:
        tree["arm"] = part.arm
    return tree


def _part_of(tree: dict) -> PartModes:
    return PartModes(tree["omega2"], tree["damping_ratio"], tree["tool"], tree.get("arm"), tree["angle_deg"],
                     tree[ATTRS]["source"])


def station_parts(loaded: LoadedCase, path: Path, resume: bool, note, progress=None) -> list:
    """Each station's in-process part (its modes at the contacts): read from the result file
    where stored from the same inputs, else solved and stored."""
    case = loaded.case
    stations = pass_stations(case)
    nominal = None
    parts, solved = [], 0
    for st in stations:
        sha = digest(station_inputs(case, st))
        old = read_result(path, f"pass/parts/s{st.index}") if resume and path.exists() else None
        if old is not None and old.get(ATTRS, {}).get("inputs_sha256") == sha:
            parts.append(cached_workpiece(_part_of(old), case.modes.keep))
        else:
            needs_nominal = st.part_file is None and not (case.generated and st.depth > 0)
            if needs_nominal and nominal is None:
                from thinwall_cli.part.build import build_workpiece

                nominal = build_workpiece(nominal_case(case))
            work = station_workpiece(case, st, nominal)
            write_result(path, {f"pass/parts/s{st.index}": _part_tree(work.part, sha)}, loaded.text, str(loaded.path))
            parts.append(work)
            solved += 1
        if progress:
            progress("stations", st.index + 1, len(stations))
    note(f"pass: {plural(len(stations), 'station', 'stations')}, {solved} solved, {len(stations) - solved} from the "
         "result file")
    return parts


def run_pass(loaded: LoadedCase, path: Path, jobs: int = 1, backend: str = "loky", scheduler: str | None = None,
             resume: bool = True, progress=None, flush_seconds: float = 2.0, warn=None, note=None, busy=None) -> dict:
    """Compute the pass map of the case (module docstring); returns the ``/pass`` tree."""
    case = loaded.case
    note = note or (lambda message: None)
    ps = case.machining_pass
    stations = pass_stations(case)
    rpm, scan = speeds(case), kappa_scan(case)
    works = station_parts(loaded, path, resume, note, progress)
    arm, tool, mu = arm_of(case), tool_of(case), case.cutting.overlap
    variants = list(case.lobes.variants)
    plants = {(v, s): plant_variant(w, v, arm, tool, process_damping_of(case, w))
              for v in variants for s, w in enumerate(works)}
    models = {key: Exact(p, mu) for key, p in plants.items()}
    inputs = pass_inputs(case)
    sha = digest(inputs)
    S, N = len(stations), len(rpm)
    cols = {v: {name: np.full((S, N), fill) for name, _, fill in COLUMNS} for v in variants}
    old = read_result(path, "pass/map") if resume and path.exists() else None
    if old is not None and old.get(ATTRS, {}).get("inputs_sha256") == sha:
        for v in variants:
            if v in old and np.array_equal(old[v].get("speed_rpm"), rpm):
                keep = old[v]["status"] >= 0
                for name, _, _ in COLUMNS:
                    cols[v][name][keep] = old[v][name][keep]
        done = sum(int(np.sum(cols[v]["status"] >= 0)) for v in variants)
        if done:
            note(f"resuming the pass map: {done} of {len(variants) * S * N} points done")
    elif old is not None:
        note("pass: inputs changed since the stored map; computing every point")
    points = [PassPoint(v, s, float(r), models[(v, s)]) for v in variants for s in range(S) for i, r in enumerate(rpm)
              if cols[v]["status"][s, i] == PENDING]
    total = len(variants) * S * N
    kc = specific_force_of(case)

    def tree(complete: bool) -> dict:
        return pass_tree(case, stations, works, rpm, cols, kc, sha, inputs, complete)

    def flush():
        write_result(path, {"pass/map": tree(False)["map"]}, loaded.text, str(loaded.path))

    def finished(count, k, b):
        p = points[k]
        i = int(np.searchsorted(rpm, p.rpm))
        for name, attr, _ in COLUMNS:
            cols[p.variant][name][p.station, i] = getattr(b, attr)
        if progress:
            progress("map", total - len(points) + count, total)

    note(f"pass map: {plural(len(variants), 'variant', 'variants')} x {plural(S, 'station', 'stations')} x "
         f"{plural(N, 'speed', 'speeds')}, {plural(len(points), 'point', 'points')} to compute")
    beat = (lambda items: busy("map", items)) if busy else None
    resumable_sweep(None, points, range(len(points)), scan, jobs, backend, scheduler, point_boundary, finished,
                    flush, flush_seconds, warn=warn, heartbeat=beat)
    out = tree(True)
    nominal_limits(case, variants, out["programme"], scan)
    if case.design is not None and case.design.limit and "passive_arm" in variants:
        out["active_arm"] = active_arm_tree(case, plants, S, out["programme"]["passive_arm"], jobs, backend, scheduler,
                                            progress)
    if case.cutting.static_force:
        form_rpm = ps.form_speed or out["programme"][variants[-1]]["speed_rpm"][0]
        out["form"] = form_tree(plants, variants, S, case.cutting.static_force, form_rpm, mu)
    write_result(path, {f"pass/{key}": sub for key, sub in out.items()}, loaded.text, str(loaded.path))
    return out


def pass_tree(case, stations, works, rpm, cols, kc, sha, inputs, complete) -> dict:
    """The ``/pass`` tree of the map so far: the stations, one table per variant, and, once
    complete, the envelope and the programme per variant."""
    ps = case.machining_pass
    first_hz = np.array([np.sqrt(w.part.omega2[0]) / (2 * np.pi) for w in works])
    tree = {"stations": {"distance_m": np.array([s.distance for s in stations]),
                         "arm_distance_m": np.array([s.arm_distance for s in stations]),
                         "first_mode_hz": first_hz, ATTRS: {"depth_m": ps.depth, "gain": ps.gain, "arm": ps.arm}}}
    maps = {ATTRS: {"inputs_sha256": sha, "inputs": json.dumps(inputs, sort_keys=True), "complete": bool(complete)}}
    for v, c in cols.items():
        table = {"speed_rpm": rpm, **{name: c[name] for name, _, _ in COLUMNS},
                 ATTRS: {"variant": v, "kappa_max": case.lobes.kappa.max}}
        if kc:
            table["b_lim_mm"] = 1e3 * c["kappa_crit"] / kc
            table[ATTRS]["specific_force"] = kc
        maps[v] = table
    tree["map"] = maps
    if not complete:
        return tree
    tree["envelope"], tree["programme"] = {}, {}
    for v, c in cols.items():
        env, limiting = envelope(c["kappa_crit"], c["status"])
        tree["envelope"][v] = {"speed_rpm": rpm, "kappa": env, "limiting_station": limiting}
        tree["programme"][v] = programme_tree(c["kappa_crit"], c["status"], rpm, ps.gain, kc)
    return tree


def envelope(kappa: np.ndarray, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per speed the stable limit along the whole pass (the minimum over the stations, NaN
    where a station is not computed) and the station (0-based) that limits it."""
    k = np.where(status >= 0, kappa, np.nan)
    with np.errstate(invalid="ignore"):
        limiting = np.where(np.isnan(k).any(axis=0), -1, np.nanargmin(np.where(np.isnan(k), np.inf, k), axis=0))
    env = np.where(limiting >= 0, np.take_along_axis(k, np.maximum(limiting, 0)[None, :], axis=0)[0], np.nan)
    return env, limiting


def best_speed(kappa: np.ndarray, first: int, last: int) -> tuple[int, float]:
    """The speed index that maximises the minimum κ_crit over stations ``first`` … ``last``,
    and that minimum (the first such speed on ties)."""
    low = np.min(kappa[first:last + 1], axis=0)
    i = int(np.argmax(np.where(np.isnan(low), -np.inf, low)))
    return i, float(low[i])


def programme(kappa: np.ndarray, gain: float) -> list[tuple[int, int, int, float]]:
    """Segments (first station, last station, speed index, κ) of the speed programme (module
    docstring): a segment is split only where both halves gain more than ``gain``."""
    def split(a: int, b: int) -> list:
        i, k = best_speed(kappa, a, b)
        best = None
        for m in range(a, b):
            ka, kb = best_speed(kappa, a, m)[1], best_speed(kappa, m + 1, b)[1]
            if min(ka, kb) > k * (1 + gain) and (best is None or min(ka, kb) > best[0]):
                best = (min(ka, kb), m)
        if best is None:
            return [(a, b, i, k)]
        return split(a, best[1]) + split(best[1] + 1, b)

    return split(0, kappa.shape[0] - 1)


def programme_tree(kappa, status, rpm, gain, kc) -> dict:
    k = np.where(status >= 0, kappa, np.nan)
    segs = programme(k, gain)
    i, single = best_speed(k, 0, k.shape[0] - 1)
    tree = {"first_station": np.array([s[0] for s in segs]), "last_station": np.array([s[1] for s in segs]),
            "speed_rpm": np.array([rpm[s[2]] for s in segs]), "kappa": np.array([s[3] for s in segs]),
            ATTRS: {"best_single_speed_rpm": float(rpm[i]), "best_single_kappa": single, "gain": gain}}
    if kc:
        tree["b_lim_mm"] = 1e3 * tree["kappa"] / kc
        tree[ATTRS]["best_single_b_lim_mm"] = 1e3 * single / kc
    return tree


def form_tree(plants, variants, stations: int, static_force: float, rpm: float, overlap: float) -> dict:
    """Form along the pass (module docstring): (stations, positions) per variant, under
    F_c0 alone (`methods.form.periodic_form` at κ = 0; for μ = 1 the steady form does not
    depend on κ at all)."""
    tree = {ATTRS: {"speed_rpm": float(rpm), "static_force_N": static_force}}
    for v in variants:
        form = np.array([periodic_form(plants[(v, s)], 0.0, overlap, 60.0 / rpm, static_force) for s in range(stations)])
        size = np.abs(form)  # the first of equal peaks (a three-jaw part repeats every third position)
        peak = np.unravel_index(int(np.argmax(size >= size.max() * (1 - 1e-9))), form.shape)
        tree[v] = {"form_m": form, ATTRS: {"peak_m": float(form[peak]), "peak_station": int(peak[0]),
                                           "peak_position": int(peak[1])}}
    return tree


def nominal_limits(case, variants, programme: dict, scan) -> None:
    """The finished part's κ_crit (the case without its pass: nominal wall, the contact
    section's position) at each variant's best single speed, beside the pass's, in the
    programme's attributes (``nominal_kappa``, ``nominal_b_lim_mm``)."""
    from thinwall_cli.part.build import build_workpiece

    work = build_workpiece(nominal_case(case))
    kc = specific_force_of(case)
    for v in variants:
        attrs = programme[v][ATTRS]
        plant = plant_variant(work, v, arm_of(case), tool_of(case), process_damping_of(case, work))
        b = speed_boundary(Exact(plant, case.cutting.overlap), attrs["best_single_speed_rpm"], scan)
        attrs["nominal_kappa"] = b.kappa_crit
        attrs["nominal_certified"] = bool(b.certified)
        if kc:
            attrs["nominal_b_lim_mm"] = 1e3 * b.kappa_crit / kc


def active_arm_tree(case, plants, stations: int, programme: dict, jobs, backend, scheduler, progress=None) -> dict:
    """With ``design.target_kappa: max``: at the passive arm's best single speed, each
    station's controlled limit (`studies.limit.limit_at_speed`: the highest target whose LQG,
    the case's weights, holds [0, κ] on the exact closed loop) beside its passive limit. Where
    the planned width needs more than the passive arm holds, the active arm must be on."""
    import dataclasses

    from thinwall_cli.controllers.lqg import Weights
    from thinwall_cli.parallel.sweep import sweep
    from thinwall_cli.studies.common import scan_of
    from thinwall_cli.studies.limit import LimitTask

    d = case.design
    rpm = float(programme[ATTRS]["best_single_speed_rpm"])
    w = dataclasses.replace(Weights(**d.weights.model_dump()), r=d.limit_curves[0][0])
    points = [LimitPoint(s, rpm, LimitTask(plants[("passive_arm", s)], case.cutting.overlap, d.kappa, (w,),
                                           (d.limit_curves[0][1],), d.limit_rtol)) for s in range(stations)]
    controlled, free = np.full(stations, np.nan), np.full(stations, np.nan)
    for count, (k, res) in enumerate(sweep(None, points, range(stations), scan_of(d.kappa), jobs, backend, scheduler,
                                           fn=point_limit), start=1):
        controlled[k], free[k] = res["curves"][0]["kappa"], res["free"]
        if progress:
            progress("active arm", count, stations)
    tree = {"kappa_limit": controlled, "uncontrolled_kappa_crit": free, ATTRS: {"speed_rpm": rpm}}
    kc = specific_force_of(case)
    if kc:
        tree["b_lim_mm"], tree["uncontrolled_b_lim_mm"] = 1e3 * controlled / kc, 1e3 * free / kc
    return tree
