"""The modal file: a part's modal model at the contacts, from any FE code (docs/result-file.md,
"Modal file"). NPZ, HDF5 (datasets at the root) or CSV (one row per mode), SI units:

==================  ========  ===================================================================
name                shape     meaning
==================  ========  ===================================================================
``omega2``          (m,)      squared natural frequencies (rad²/s²), ascending
``frequency_hz``    (m,)      natural frequencies (Hz); either this or ``omega2`` (both: they must agree)
``damping_ratio``   (m,)      modal damping ratios ξ (optional when the case has ``damping.ratio``)
``tool_radial``     (P, m)    radial (outward) mass-normalised mode value at the tool contact, 1/√kg
``arm_radial``      (P, m)    the same at the arm contact (outer face); needed by arm variants
``angle_deg``       (P,)      the positions' angles (informative; default 0, 360/P, …)
==================  ========  ===================================================================

Rows of ``tool_radial`` are the P contact positions in the order the tool meets them,
equally spaced in time over one revolution (the generated tube's ``contact`` positions).
In CSV the columns are ``mode``, ``frequency_hz`` and/or ``omega2``, ``damping_ratio``,
``tool_1`` … ``tool_P``, ``arm_1`` … ``arm_P``; a unit in brackets after a name is allowed,
``#`` lines are comments but one, ``# angle_deg: a, b, …`` (the angles). Floats are written
with ``repr``, so a round trip is exact.
"""
from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path

import numpy as np

from thinwall_cli.errors import ModalFileError
from thinwall_cli.part.modes import PartModes

KEYS = ("omega2", "frequency_hz", "damping_ratio", "tool_radial", "arm_radial", "angle_deg")
SUFFIXES = (".npz", ".h5", ".hdf5", ".csv")
UNITS = {"mode": "-", "frequency_hz": "Hz", "omega2": "rad^2/s^2", "damping_ratio": "-"}


def _fail(path, key, expected, found):
    raise ModalFileError(f"{path}: {key}: expected {expected}; found {found}")


def _arrays(path: Path) -> dict[str, np.ndarray]:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        _fail(path, "(file)", f"a modal file ending in {', '.join(SUFFIXES)}", f"'{path.suffix}'")
    if not path.is_file():
        _fail(path, "(file)", "a readable modal file", "no such file")
    try:
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        if suffix == ".csv":
            return _read_csv(path)
        import h5py

        with h5py.File(path, "r") as h:
            out = {}
            for k, v in h.items():
                if not isinstance(v, h5py.Dataset):
                    _fail(path, k, "datasets at the file's root", "a group")
                out[k] = v[()]
            return out
    except ModalFileError:
        raise
    except Exception as exc:  # a damaged or foreign file: say so, do not trace back
        _fail(path, "(file)", f"a readable {suffix[1:].upper()} modal file", f"{type(exc).__name__}: {exc}")


ANGLES = "# angle_deg:"  # the one comment line a CSV reader reads: the positions' angles


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    text = path.read_text(encoding="utf-8").splitlines()
    lines = [ln for ln in text if ln.strip() and not ln.startswith("#")]
    angles = [ln[len(ANGLES):] for ln in text if ln.startswith(ANGLES)]
    if not lines:
        _fail(path, "(file)", "a header row and one row per mode", "no rows")
    rows = list(csv.reader(lines))
    names = [re.sub(r"\s*\[.*\]\s*$", "", h).strip() for h in rows[0]]
    body = rows[1:]
    if not body:
        _fail(path, "(rows)", "one row per mode below the header", "none")
    for r, row in enumerate(body, 2):
        if len(row) != len(names):
            _fail(path, f"row {r}", f"{len(names)} values (one per header column)", f"{len(row)}")
    try:
        data = np.array([[float(x) for x in row] for row in body], dtype=float).reshape(len(body), len(names))
    except ValueError as exc:
        _fail(path, "(rows)", "numbers", str(exc))
    cols = dict(zip(names, data.T))
    if len(cols) != len(names):
        _fail(path, "(header)", "each column once", ", ".join(names))
    out = {k: cols.pop(k) for k in ("omega2", "frequency_hz", "damping_ratio") if k in cols}
    cols.pop("mode", None)
    for face in ("tool", "arm"):
        idx = sorted(int(k.split("_", 1)[1]) for k in cols if re.fullmatch(rf"{face}_\d+", k))
        if idx:
            if idx != list(range(1, len(idx) + 1)):
                _fail(path, f"{face}_<i>", f"columns {face}_1 … {face}_{len(idx)}", f"{face}_{idx}")
            out[f"{face}_radial"] = np.array([cols.pop(f"{face}_{i}") for i in idx])
    if cols:
        _fail(path, ", ".join(cols), "only the columns of docs/result-file.md (Modal file)", "other columns")
    if angles:
        try:
            out["angle_deg"] = np.array([float(a) for a in angles[0].split(",")])
        except ValueError:
            _fail(path, "angle_deg", f"'{ANGLES} a, b, ...' with numbers", angles[0].strip())
    return out


def _vector(path, data, key, m=None, positive=False):
    v = np.asarray(data[key], dtype=float)
    if v.ndim != 1 or (m is not None and v.size != m) or v.size == 0:
        _fail(path, key, f"a vector of {m if m is not None else 'one value per mode'} values", f"shape {v.shape}")
    if not np.all(np.isfinite(v)) or (positive and np.any(v <= 0)) or np.any(v < 0):
        _fail(path, key, "finite " + ("positive" if positive else "non-negative") + " values", f"{v}")
    return v


def read_modal_file(path, damping_ratio=None) -> PartModes:
    """Read and check a modal file (module docstring).

    Parameters
    ----------
    path : path
        ``.npz``, ``.h5``/``.hdf5`` or ``.csv``.
    damping_ratio : float or sequence, optional
        The case's ``damping.ratio``: replaces the file's ratios (one value, or one per mode).

    Raises
    ------
    ModalFileError
        Unreadable file, unknown or missing keys, wrong shapes, non-finite or negative
        values, frequencies not ascending, ``omega2`` and ``frequency_hz`` that disagree.
    """
    path = Path(path)
    data = _arrays(path)
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        _fail(path, ", ".join(unknown), f"only the keys {', '.join(KEYS)}", "other keys")
    if "omega2" not in data and "frequency_hz" not in data:
        _fail(path, "omega2", "omega2 (rad^2/s^2) or frequency_hz (Hz)", "neither")
    w2 = _vector(path, data, "omega2", positive=True) if "omega2" in data else None
    if "frequency_hz" in data:
        f = _vector(path, data, "frequency_hz", positive=True)
        from_f = (2 * np.pi * f) ** 2
        if w2 is None:
            w2 = from_f
        elif f.size != w2.size or np.max(np.abs(from_f / w2 - 1)) > 1e-9:
            _fail(path, "frequency_hz", "(2 pi frequency_hz)^2 = omega2 to 1e-9", "other values")
    m = w2.size
    if np.any(np.diff(w2) < 0):
        _fail(path, "omega2", "ascending frequencies", f"{np.sqrt(w2) / (2 * np.pi)} Hz")
    if damping_ratio is not None:
        zeta = np.broadcast_to(np.asarray(damping_ratio, dtype=float), (m,)).copy() \
            if np.ndim(damping_ratio) == 0 else np.asarray(damping_ratio, dtype=float)
        if zeta.size != m:
            _fail(path, "damping_ratio", f"the case's damping.ratio with one value per mode of the file ({m})",
                  f"{zeta.size} values")
    elif "damping_ratio" in data:
        zeta = _vector(path, {"damping_ratio": np.broadcast_to(data["damping_ratio"], (m,))}, "damping_ratio", m)
    else:
        _fail(path, "damping_ratio", "modal damping ratios (or damping.ratio in the case)", "neither")
    rows = {}
    for key in ("tool_radial", "arm_radial"):
        if key not in data:
            continue
        a = np.asarray(data[key], dtype=float)
        if a.ndim != 2 or a.shape[1] != m or a.shape[0] < 2:
            _fail(path, key, f"(P, {m}): P >= 2 contact positions by the file's {m} modes", f"shape {a.shape}")
        if not np.all(np.isfinite(a)):
            _fail(path, key, "finite values", "NaN or inf")
        rows[key] = a
    if "tool_radial" not in rows:
        _fail(path, "tool_radial", "the tool's radial mode values (P, m)", "none")
    P = rows["tool_radial"].shape[0]
    if "arm_radial" in rows and rows["arm_radial"].shape[0] != P:
        _fail(path, "arm_radial", f"{P} positions, as tool_radial", f"{rows['arm_radial'].shape[0]}")
    angle = np.asarray(data.get("angle_deg", 360.0 * np.arange(P) / P), dtype=float)
    if angle.shape != (P,) or not np.all(np.isfinite(angle)):
        _fail(path, "angle_deg", f"{P} finite angles (one per position)", f"shape {angle.shape}")
    return PartModes(w2, zeta, rows["tool_radial"], rows.get("arm_radial"), angle, f"modal file {path.name}")


def write_modal_file(path, part: PartModes) -> Path:
    """Write ``part`` as a modal file (the format from the suffix), atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ModalFileError(f"{path}: expected a name ending in {', '.join(SUFFIXES)}; found '{path.suffix}'")
    data = {"omega2": part.omega2, "frequency_hz": part.omega / (2 * np.pi), "damping_ratio": part.damping_ratio,
            "tool_radial": part.tool, "angle_deg": part.angle_deg}
    if part.arm is not None:
        data["arm_radial"] = part.arm
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{suffix}")
    if suffix == ".npz":
        with open(tmp, "wb") as fh:
            np.savez(fh, **data)
    elif suffix == ".csv":
        tmp.write_text(_csv_text(part, data), encoding="utf-8")
    else:
        import h5py

        with h5py.File(tmp, "w") as h:
            for k, v in data.items():
                h[k] = v
            h.attrs["source"] = part.source
    os.replace(tmp, path)
    return path


def _csv_text(part: PartModes, data: dict) -> str:
    buf = io.StringIO()
    buf.write(f"# thinwall modal file ({part.source}); one row per mode, SI units; docs/result-file.md\n")
    buf.write("# tool_i / arm_i: radial (outward) mass-normalised mode value at contact position i (1/sqrt(kg))\n")
    buf.write(f"{ANGLES} {', '.join(repr(float(a)) for a in part.angle_deg)}\n")
    w = csv.writer(buf, lineterminator="\n")
    P = part.positions
    faces = [("tool", part.tool)] + ([("arm", part.arm)] if part.arm is not None else [])
    w.writerow([f"{k} [{UNITS[k]}]" for k in ("mode", "frequency_hz", "omega2", "damping_ratio")]
               + [f"{face}_{i + 1} [1/sqrt(kg)]" for face, _ in faces for i in range(P)])
    for j in range(part.n_modes):
        w.writerow([j + 1] + [repr(float(data[k][j])) for k in ("frequency_hz", "omega2", "damping_ratio")]
                   + [repr(float(rows[i, j])) for _, rows in faces for i in range(P)])
    return buf.getvalue()
