"""The frf source: measured FRFs (an impact-hammer test saved as UFF type 58) → modal model.

What is read (`read_uff`): receptance FRFs H_ij (m/N; velocity and acceleration per force
are converted) from a radial force at a tool position j (a *reference*, the hammer or a
shaker at the tool contact) to the radial response at tool position i and, when measured,
at arm position i. The case names the UFF node of each tool and arm position.

How modes are identified (`identify`):

1. poles by LSCF (sdypy-EMA) on every FRF in the case's band, orders up to ``max_order``;
   the stabilisation chart (frequency within 1 %, damping within 5 % of the order below);
   a mode is a cluster of poles stable in frequency (ζ below 0.2; 0.5 % wide, centred on a
   pole, the densest first) present at a quarter of the orders or more: its median
   frequency and damping start the next step (a weak mode's damping wanders by more than
   5 % between orders at 2 % noise: a steel tube's 3344 Hz mode was stable in both at 8 of
   40 orders, in frequency at 15);
2. poles refined by nonlinear least squares on all FRFs at once (variable projection; two
   poles ending within 0.5 % of each other are merged and the fit repeated; a pole that
   ends outside the band fits a mode beyond it, which the constant residuals cannot: it
   stays in the fit, is not a mode of the model, and the start it left is refined again
   once; one such pole starts 5 % above the band, for a strong mode just beyond it, and is
   dropped if the fit brings it into the band; after the first refinement the chart of the
   residual FRFs gives the starts of modes the first chart missed): for
   given poles the real modal constants R_ij,r of H_ij = Σ_r R_ij,r/(ω_r² − ω² + 2iζ_rω_rω)
   + U_ij − L_ij/ω² (upper and lower residuals) solve a linear least-squares problem (the
   LSFD step for real, proportionally damped modes), each point weighted by 1/|H| (a
   relative error): first the measured |H|, then, refitted once, the model's (weights from
   the measurement correlate with its noise; with two references and 2 % noise the refit
   lowered the largest κ_crit error from 2.0 % to 1.8 %). The refinement works on reduced
   normal equations (`_Projection`): the weighted inner products of the basis and its
   derivatives with itself and with each FRF are formed once per step by one matrix product
   over the lines, then each FRF is a q × q problem (q = poles + residuals + 2 · poles);
   Levenberg-Marquardt on the exact gradient and Kaufman's Gauss-Newton matrix. 108 FRFs at
   1601 lines: about 1 s (the per-FRF least squares with finite differences took 66 s);
3. shapes: per pole the constants form M_ir = Σ_k φ_ik φ_jk over the references j. Its rank
   (singular values above 5 % of the largest, and as many driving-point eigenvalues above
   0.25 %) is the pole's multiplicity: a repeated pair of an axisymmetric part needs two
   references or more to be seen, at angles θ_j not all equal modulo π/n for its n waves
   (`blind_waves`; a mode seen once whose partner has nodes at every reference:
   `unseen_partners`). Φ_R (references × multiplicity)
   solves Φ_R Φ_Rᵀ = M_RR (the driving points), and Φ = M Φ_R (Φ_RᵀΦ_R)⁻¹: mass-normalised
   because H is a receptance in SI units. A pole whose constants are below 1e-3 of the
   largest pole's is a noise pole and is dropped (multiplicity 0).
"""
from __future__ import annotations

import contextlib
import hashlib
import io
import os
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from thinwall_cli.errors import FrfFileError
from thinwall_cli.part.modes import PartModes

STABLE_FREQUENCY, STABLE_DAMPING = 0.01, 0.05
CLUSTER_WIDTH, PERSISTENCE = 0.005, 0.25
MAX_DAMPING = 0.2  # a pole damped more than this is not a start
EDGE = 0.05  # a pole starts this fraction above the band, for a mode beyond it (the residuals are constants)
RANK_RATIO = 0.05
RCOND = 1e-13  # the constants' normal equations: eigenvalues below this fraction of the largest are dropped (columns scaled to 1)
SPURIOUS = 1e-3  # a pole whose modal constants are below this fraction of the largest pole's is noise
_CONVERT = {8: lambda w: 1.0, 11: lambda w: 1.0 / (1j * w), 12: lambda w: -1.0 / w ** 2}  # displacement, velocity, acceleration


@dataclass(frozen=True)
class FrfSet:
    """Receptances (N, F) at ``frequency_hz`` (F,), row k from a radial force at tool
    position ``reference[k]`` to the radial response at position ``position[k]`` of ``face[k]``
    ("tool" or "arm"); positions 0-based."""

    frequency_hz: np.ndarray
    data: np.ndarray
    face: tuple[str, ...]
    position: np.ndarray
    reference: np.ndarray
    file: str

    @property
    def references(self) -> list[int]:
        return sorted(set(int(r) for r in self.reference))


def _fail(path, expected, found):
    raise FrfFileError(f"{path}: expected {expected}; found {found}")


def read_uff(path, tool_nodes, arm_nodes=None) -> FrfSet:
    """Type-58 FRFs of a UFF file, the response and reference nodes mapped to the tool and
    arm positions (``tool_nodes[i]``, ``arm_nodes[i]``: the UFF node of position i)."""
    import pyuff

    path = Path(path)
    if not path.is_file():
        _fail(path, "a readable UFF file", "no such file")
    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as exc:
        _fail(path, "a UFF file pyuff can read", f"{type(exc).__name__}: {exc}")
    sets = [sets] if isinstance(sets, dict) else list(sets)
    frfs = [s for s in sets if s.get("type") == 58 and s.get("func_type") == 4]
    if not frfs:
        _fail(path, "type-58 datasets of function type 4 (FRF)", f"{len(sets)} other dataset(s)")
    tool = {int(n): i for i, n in enumerate(tool_nodes)}
    arm = {int(n): i for i, n in enumerate(arm_nodes or ())}
    x = np.asarray(frfs[0]["x"], dtype=float)
    rows, face, pos, ref = [], [], [], []
    for s in frfs:
        rn, fn = int(s["ref_node"]), int(s["rsp_node"])
        if rn not in tool:
            _fail(path, f"reference nodes among the tool nodes {sorted(tool)}", f"reference node {rn}")
        if fn not in tool and fn not in arm:
            continue  # a response the case does not use
        if not np.array_equal(np.asarray(s["x"], dtype=float), x):
            _fail(path, "every FRF on the same frequency lines", f"node {fn} / {rn} on other lines")
        kind = int(s.get("ordinate_spec_data_type", 0))  # 0 (unknown) is not taken for displacement
        if kind not in _CONVERT:
            _fail(path, "FRFs of displacement, velocity or acceleration per force (ordinate types 8, 11, 12)",
                  f"ordinate type {kind} (node {fn} / {rn})")
        w = 2 * np.pi * np.where(x > 0, x, np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            H = np.asarray(s["data"], dtype=complex) * _CONVERT[kind](w)
        sign = np.sign(s.get("rsp_dir", 1) or 1) * np.sign(s.get("ref_dir", 1) or 1)
        rows.append(sign * H)
        face.append("tool" if fn in tool else "arm")
        pos.append(tool[fn] if fn in tool else arm[fn])
        ref.append(tool[rn])
    missing = [n for n, i in tool.items() if not any(f == "tool" and p == i for f, p in zip(face, pos))]
    if missing:
        _fail(path, "a response at every tool node", f"none at nodes {missing}")
    if arm_nodes:
        missing = [n for n, i in arm.items() if not any(f == "arm" and p == i for f, p in zip(face, pos))]
        if missing:
            _fail(path, "a response at every arm node", f"none at nodes {missing}")
    for r in sorted(set(ref)):
        if not any(f == "tool" and p == r and q == r for f, p, q in zip(face, pos, ref)):
            _fail(path, f"the driving-point FRF of reference node {tool_nodes[r]}", "none")
    return FrfSet(x, np.array(rows), tuple(face), np.array(pos), np.array(ref), str(path))


def write_uff(path, frfs: FrfSet, tool_nodes, arm_nodes=None) -> Path:
    """Write ``frfs`` as binary UFF type 58 receptances (radial direction code 2, SI),
    atomically."""
    import pyuff

    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.unlink(missing_ok=True)
    uff = pyuff.UFF(str(tmp))
    for k in range(len(frfs.face)):
        nodes = tool_nodes if frfs.face[k] == "tool" else arm_nodes
        uff.write_sets(pyuff.prepare_58(
            binary=1, id1=f"H {frfs.face[k]} {frfs.position[k] + 1} / tool {frfs.reference[k] + 1}",
            func_type=4, rsp_node=int(nodes[frfs.position[k]]), rsp_dir=2, ref_node=int(tool_nodes[frfs.reference[k]]),
            ref_dir=2, ordinate_spec_data_type=8, orddenom_spec_data_type=13, abscissa_spec_data_type=18,
            data=frfs.data[k], x=frfs.frequency_hz), mode="add")
    os.replace(tmp, path)
    return path


@dataclass(frozen=True)
class Identification:
    """The identified modal model and what shows how well it fits.

    ``part``: the modes at the contacts (ascending frequency, a repeated pole once per
    multiplicity); ``modal_mass`` (kg): 1/φ² at the first reference's driving point;
    ``fit_error`` (N,): relative rms misfit of each FRF in the band; ``band_hz``,
    ``measured`` and ``fitted`` (N, F_band) the FRFs and the model's there; ``frfs`` what was
    read; the stabilisation chart as
    ``chart_frequency_hz``, ``chart_order``, ``chart_stable`` of every LSCF pole in the band;
    ``multiplicity`` per identified pole; ``outside_hz`` the poles the fit needed outside the
    band (modes beyond it that show in the band's FRFs: not modes of the model).
    """

    part: PartModes
    modal_mass: np.ndarray
    fit_error: np.ndarray
    band_hz: np.ndarray
    measured: np.ndarray
    fitted: np.ndarray
    frfs: FrfSet
    chart_frequency_hz: np.ndarray
    chart_order: np.ndarray
    chart_stable: np.ndarray
    multiplicity: np.ndarray
    outside_hz: np.ndarray


@dataclass(frozen=True)
class Stabilisation:
    """The LSCF stabilisation chart in the band: ``starts`` (Hz, ζ) of the clusters of
    stable poles (step 1 of the module docstring), and every pole's ``frequency_hz``,
    ``order`` and ``stable`` flag."""

    starts: tuple[tuple[float, float], ...]
    frequency_hz: np.ndarray
    order: np.ndarray
    stable: np.ndarray

    def most_modes(self, references: int) -> int:
        """The most modes an identification from this chart can give: each start one pole,
        each pole at most one mode per reference."""
        return len(self.starts) * references


def stabilisation(frfs: FrfSet, band, max_order: int) -> Stabilisation:
    """Step 1: LSCF poles of every FRF in ``band`` (Hz) to ``max_order``, their chart and the
    starts of the refinement."""
    from sdypy import EMA
    from sdypy.EMA import stabilization

    lo, hi = band
    # sdypy warns when the band's edge falls between lines and draws a progress bar in the
    # stabilisation step: neither is for our user
    # only the lines in the band go to the fit: an analyser's lines start at 0 Hz, where an
    # accelerance or mobility read as receptance is not finite (read_uff: NaN)
    keep = (frfs.frequency_hz >= lo) & (frfs.frequency_hz <= hi) & (frfs.frequency_hz > 0)
    freq, data = frfs.frequency_hz[keep], frfs.data[:, keep]
    with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
        warnings.simplefilter("ignore")
        model = EMA.Model(frf=data, freq=freq, lower=freq[0], upper=freq[-1],
                          pol_order_high=max_order, frf_form="receptance")
        model.get_poles("lscf", show_progress=False)
        fn, xi, tfn, txi = stabilization._stabilization(model.all_poles, model.n_bands * max_order,
                                                         err_fn=STABLE_FREQUENCY, err_xi=STABLE_DAMPING)
    order = np.broadcast_to(np.arange(fn.shape[1])[None, :], fn.shape)
    inside = (fn >= lo) & (fn <= hi) & np.isfinite(fn)
    stable = inside & (tfn > 0) & (txi > 0) & (xi > 0)
    steady = inside & (tfn > 0) & (xi > 0) & (xi < MAX_DAMPING)  # stable in frequency: what the starts count
    starts = _clusters(fn[steady], xi[steady], order[steady], PERSISTENCE * max_order)
    return Stabilisation(tuple(starts), fn[inside], order[inside], stable[inside])


def _clusters(f, z, order, persistence):
    """The starts of the refinement (ascending): the stable poles (``f`` Hz, ``z`` ζ at
    ``order``) present at ``persistence`` orders or more within a window CLUSTER_WIDTH wide;
    the densest window first, its poles taken out, until no window is dense enough (the
    window centred on a pole: a left-to-right sweep split a cluster spread over 0.8 % into
    two too thin to count, and lost the mode)."""
    idx = np.argsort(f)
    f, z, order = f[idx], z[idx], order[idx]
    left = np.ones(f.size, dtype=bool)
    starts = []
    while left.any():
        k = np.flatnonzero(left)
        lo = np.searchsorted(f[k], f[k] * (1 - CLUSTER_WIDTH / 2), side="left")
        hi = np.searchsorted(f[k], f[k] * (1 + CLUSTER_WIDTH / 2), side="right")
        counts = np.array([np.unique(order[k[a:b]]).size for a, b in zip(lo, hi)])
        best = int(np.argmax(counts))
        if counts[best] < persistence:
            break
        members = k[lo[best]:hi[best]]
        starts.append((float(np.median(f[members])), float(np.median(z[members]))))
        left[members] = False
    return sorted(starts)


def _basis(freq_hz, omega_n, zeta, lower: bool):
    w = 2 * np.pi * freq_hz[:, None]
    cols = [1.0 / (omega_n ** 2 - w ** 2 + 2j * zeta * omega_n * w), np.ones_like(w)]
    if lower:
        cols.append(-1.0 / w ** 2)
    return np.hstack(cols)


def _constants(D, H, weights):
    """Real constants per FRF: min ‖W (D c − H)‖ over real c (the LSFD step)."""
    out = np.empty((H.shape[0], D.shape[1]))
    res = []
    for k in range(H.shape[0]):
        A = D * weights[k][:, None]
        b = H[k] * weights[k]
        Ar, br = np.vstack([A.real, A.imag]), np.concatenate([b.real, b.imag])
        out[k] = np.linalg.lstsq(Ar, br, rcond=None)[0]
        res.append(Ar @ out[k] - br)
    return out, np.concatenate(res)


def _apply(vecs, inverse, B):
    """The pseudo-inverse V diag(inverse) Vᵀ of a batch of symmetric matrices, applied to B."""
    return vecs @ (inverse[:, :, None] * (np.swapaxes(vecs, 1, 2) @ B))


class _Projection:
    """The variable-projection problem of the pole refinement in reduced form.

    For poles x = (log ω_r, log ζ_r) the misfit is Φ(x) = Σ_k min_c ‖W_k (D(x) c − h_k)‖²
    (real c, W_k the weights of FRF k). Every quantity it needs is an inner product over the
    lines, Q_k = Re(Zᴴ W_k² Z) and y_k = Re(Zᴴ W_k² h_k) with Z = [D, ∂D/∂x] (F × q), formed
    for all FRFs by one matrix product (N × F)·(F × q²): after that the work is per FRF on
    q × q blocks, independent of the number of lines (the reduced normal equations of
    pLSCF/PolyMAX applied to the nonlinear step); Φ itself is summed from the residuals (one
    more product of the same size as y's). ``misfit(x)`` gives Φ; ``gauss_newton(x)``
    also the gradient ∇Φ and Kaufman's approximation JᵀJ of the Gauss-Newton matrix
    (J = (I − P_k) ∂(W_k D)/∂x c_k; the gradient is exact)."""

    def __init__(self, freq_hz, H, weights, lower: bool):
        self.w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
        self.w2 = np.asarray(weights, dtype=float) ** 2
        self.H = H
        self.w2H = self.w2 * H
        self.lower = lower

    def _columns(self, x, derivatives: bool):
        n = x.size // 2
        om, ze = np.exp(x[:n]), np.exp(x[n:])
        w = self.w[:, None]
        d = 1.0 / (om ** 2 - w ** 2 + 2j * ze * om * w)
        cols = [d, np.ones((w.size, 1))] + ([-1.0 / w ** 2] if self.lower else [])
        if derivatives:  # ∂d_r/∂log ω_r, ∂d_r/∂log ζ_r
            cols += [-d ** 2 * (2 * om ** 2 + 2j * ze * om * w), -d ** 2 * (2j * ze * om * w)]
        return np.hstack(cols), n + 1 + int(self.lower)

    def _reduced(self, x, derivatives: bool):
        Z, p = self._columns(x, derivatives)
        q = Z.shape[1]
        outer = (Z.conj()[:, :, None] * Z[:, None, :]).real.reshape(Z.shape[0], q * q)
        Q = (self.w2 @ outer).reshape(-1, q, q)
        y = (self.w2H @ Z.conj()).real
        G, b = Q[:, :p, :p], y[:, :p]
        scale = 1.0 / np.sqrt(np.maximum(np.einsum("kii->ki", G), np.finfo(float).tiny))
        Gs = G * scale[:, :, None] * scale[:, None, :]
        vals, vecs = np.linalg.eigh(Gs)
        inverse = np.where(vals > RCOND * vals[:, -1:], 1.0 / np.where(vals > 0, vals, 1.0), 0.0)
        c = scale * _apply(vecs, inverse, (b * scale)[:, :, None])[:, :, 0]
        return Q, y, p, c, (vecs, inverse), scale, Z[:, :p]

    def _phi(self, c, D) -> float:
        """Φ from the residuals themselves (s − bᵀc would lose the digits that tell the last
        steps apart: s is 1/noise² times Φ)."""
        return float(np.sum(self.w2 * np.abs(c @ D.T - self.H) ** 2))

    def misfit(self, x) -> float:
        """Φ(x); infinite where the basis is not finite (a trial step too far)."""
        with np.errstate(all="ignore"):
            Z, _ = self._columns(x, False)
        if not np.isfinite(Z).all():
            return np.inf
        *_, c, _, _, D = self._reduced(x, False)
        return self._phi(c, D)

    def gauss_newton(self, x):
        Q, y, p, c, eig, scale, D = self._reduced(x, True)
        n = x.size // 2
        phi = self._phi(c, D)
        cE = np.tile(c[:, :n], 2)  # the constant each derivative column multiplies
        QDE, QEE = Q[:, :p, p:], Q[:, p:, p:]
        grad = 2.0 * np.sum(cE * (np.einsum("ki,kij->kj", c, QDE) - y[:, p:]), axis=0)
        AtV = QDE * cE[:, None, :]
        GinvAtV = scale[:, :, None] * _apply(*eig, AtV * scale[:, :, None])
        JtJ = np.einsum("kij,ki,kj->ij", QEE, cE, cE) - np.einsum("kij,kil->jl", AtV, GinvAtV)
        return phi, grad, 0.5 * (JtJ + JtJ.T)


def _levenberg_marquardt(problem: _Projection, x0, xtol: float = 1e-10, max_step: float = 0.2,
                         max_iter: int = 500, abandon=None):
    """min Φ(x) by Levenberg-Marquardt on ``problem`` (Marquardt's diagonal scaling, Nielsen's
    damping update; a step changing a log ω or log ζ by more than ``max_step`` is refused as
    one that does not decrease Φ); stops when a step changes none by more than ``xtol``, or
    by 1e-7 at most while Φ falls by 1e-13 of itself or less (a pole the data hardly fix),
    or as soon as ``abandon(x)`` holds after a step."""
    x = np.asarray(x0, dtype=float).copy()
    phi, g, JtJ = problem.gauss_newton(x)
    lam, nu = 1e-3, 2.0
    for _ in range(max_iter):
        diag = np.maximum(np.diag(JtJ), 1e-12 * max(np.diag(JtJ).max(), np.finfo(float).tiny))
        try:
            step = np.linalg.solve(JtJ + lam * np.diag(diag), -0.5 * g)
        except np.linalg.LinAlgError:
            lam, nu = lam * nu, 2 * nu
            continue
        predicted = -(g @ step + step @ JtJ @ step)
        trial = problem.misfit(x + step) if np.max(np.abs(step)) <= max_step else np.inf
        rho = (phi - trial) / predicted if predicted > 0 else -1.0
        small = np.max(np.abs(step)) < xtol
        if rho > 0:
            x = x + step
            if small or (phi - trial <= 1e-13 * phi and np.max(np.abs(step)) < 1e-7) or (abandon and abandon(x)):
                break
            phi, g, JtJ = problem.gauss_newton(x)
            lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
        else:
            if small or lam > 1e16:
                break
            lam, nu = lam * nu, 2 * nu
    return x


def _refined_poles(f, H, weights, starts, lower: bool, band, outside=()):
    """Poles by variable projection from the LSCF ``starts`` (Hz, ζ) and the poles ``outside``
    the band found before. Two poles in the band that end closer than CLUSTER_WIDTH are one
    (a repeated pole is found once, its multiplicity from the shapes): they are merged and
    the refinement repeated. A pole that ends outside ``band`` fits a mode beyond it (the
    upper and lower residuals are constants; a strong mode just above the band is not): it
    stays in the fit as an outside pole, and the start it left is refined again once; an
    outside pole the fit brings into the band is dropped (it would be a mode no start
    holds: on the fig 4.1 tube a spurious pair at 117 Hz). Returns the poles in the band and
    those outside (ω_n, ζ each, ascending)."""
    lo, hi = 2 * np.pi * np.asarray(band, dtype=float)
    start_w = np.array([2 * np.pi * s[0] for s in starts])
    start_z = np.array([s[1] for s in starts])
    w0, z0, origin = start_w, start_z, np.arange(len(starts))  # origin: the start a pole came from (-1: none)
    wo = np.array([w for w, _ in outside], dtype=float)
    zo = np.array([z for _, z in outside], dtype=float)
    problem = _Projection(f, H, weights, lower)
    restored = set()
    while True:
        n, m = w0.size, wo.size

        def entered(x, n=n, m=m):  # an outside pole in the band: it is dropped, the rest of its run is waste
            w = np.exp(x[n:n + m])
            return bool(np.any((w >= lo) & (w <= hi)))

        x = _levenberg_marquardt(problem, np.log(np.concatenate([w0, wo, z0, zo])), abandon=entered)
        w, z = np.split(np.exp(x), 2)
        came = np.concatenate([origin, np.full(wo.size, -1)])
        out = (w < lo) | (w > hi)
        back = ~out & (came < 0)  # an outside pole the fit brought into the band: no start of a mode, dropped
        left = sorted({int(k) for k in came[out] if k >= 0 and int(k) not in restored})
        wo, zo = w[out], z[out]
        inside = ~out & ~back
        order = np.argsort(w[inside])
        w0, z0, origin = w[inside][order], z[inside][order], came[inside][order]
        if left:  # refine again with the starts the outside poles left
            restored.update(left)
            w0, z0 = np.concatenate([w0, start_w[left]]), np.concatenate([z0, start_z[left]])
            origin = np.concatenate([origin, left])
        if left or back.any():
            continue
        close = np.flatnonzero(np.diff(w0) < CLUSTER_WIDTH * w0[:-1])
        if close.size == 0:
            order = np.argsort(wo)
            return w0, z0, wo[order], zo[order]
        k = int(close[0])
        merged = 0.5 * (w0[k] + w0[k + 1])
        w0, z0, origin = np.delete(w0, k + 1), np.delete(z0, k + 1), np.delete(origin, k + 1)
        w0[k] = merged


def identify(frfs: FrfSet, band, positions: int, max_order: int = 40,
             chart: Stabilisation | None = None) -> Identification:
    """Modes of ``frfs`` in ``band`` (Hz), at ``positions`` tool (and arm) positions (module
    docstring), from ``chart`` (default: `stabilisation` of the same FRFs). The last few
    identifications are kept: the same FRFs and settings give the same object back (a case
    checked when loaded and then built identifies once). Raises `FrfFileError` when no pole
    is stable in the band."""
    key = _frf_key(frfs, tuple(band), positions, max_order, None if chart is None else chart.starts)
    if key in _IDENTIFIED:
        return _IDENTIFIED[key]
    _IDENTIFIED[key] = _identify(frfs, band, positions, max_order, chart)
    while len(_IDENTIFIED) > 4:
        _IDENTIFIED.pop(next(iter(_IDENTIFIED)))
    return _IDENTIFIED[key]


_IDENTIFIED: dict = {}  # the last identifications in this process, by `_frf_key`, oldest first


def _frf_key(frfs: FrfSet, *settings) -> str:
    h = hashlib.sha256()
    for a in (frfs.frequency_hz, frfs.data, frfs.position, frfs.reference):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr((frfs.face, frfs.file, settings)).encode())
    return h.hexdigest()


def _identify(frfs: FrfSet, band, positions: int, max_order: int, chart: Stabilisation | None) -> Identification:
    lo, hi = band
    chart = chart or stabilisation(frfs, band, max_order)
    starts = list(chart.starts)
    if not starts:
        _fail(frfs.file, f"stable poles in the band {lo:g}-{hi:g} Hz (LSCF to order {max_order})", "none")
    sel = (frfs.frequency_hz >= lo) & (frfs.frequency_hz <= hi) & (frfs.frequency_hz > 0)
    f, H = frfs.frequency_hz[sel], frfs.data[:, sel]
    weights = 1.0 / np.maximum(np.abs(H), 1e-3 * np.abs(H).max(axis=1, keepdims=True))
    edge = float(np.median([s[1] for s in starts]))
    omega_n, zeta, w_out, z_out = _refined_poles(f, H, weights, starts, lo > 0, band,
                                                 [(2 * np.pi * hi * (1 + EDGE), edge)])
    # weights from the measured |H| correlate with its noise and bias the constants; once
    # refined, the fit is repeated with weights from the model's |H| (one reweighting)
    D = _basis(f, np.concatenate([omega_n, w_out]), np.concatenate([zeta, z_out]), lo > 0)
    fitted = _constants(D, H, weights)[0] @ D.T
    # a mode the chart did not hold is what the fit leaves: its chart of the residual FRFs
    missed = [s for s in stabilisation(replace(frfs, frequency_hz=f, data=H - fitted), band, max_order).starts
              if np.all(np.abs(2 * np.pi * s[0] / omega_n - 1) > CLUSTER_WIDTH)]
    if missed:
        omega_n, zeta, w_out, z_out = _refined_poles(f, H, weights, list(zip(omega_n / (2 * np.pi), zeta)) + missed,
                                                     lo > 0, band, list(zip(w_out, z_out)))
        D = _basis(f, np.concatenate([omega_n, w_out]), np.concatenate([zeta, z_out]), lo > 0)
        fitted = _constants(D, H, weights)[0] @ D.T
    weights = 1.0 / np.maximum(np.abs(fitted), 1e-3 * np.abs(fitted).max(axis=1, keepdims=True))
    omega_n, zeta, w_out, z_out = _refined_poles(f, H, weights, list(zip(omega_n / (2 * np.pi), zeta)), lo > 0, band,
                                                 list(zip(w_out, z_out)))
    if omega_n.size == 0:
        _fail(frfs.file, f"modes in the band {lo:g}-{hi:g} Hz", "only poles the fit moved outside it, at "
              + ", ".join(f"{w / (2 * np.pi):.4g}" for w in w_out) + " Hz")
    n = omega_n.size
    D = _basis(f, np.concatenate([omega_n, w_out]), np.concatenate([zeta, z_out]), lo > 0)
    C, _ = _constants(D, H, weights)
    fitted = C @ D.T
    fit_error = np.sqrt(np.mean(np.abs(fitted - H) ** 2, axis=1) / np.mean(np.abs(H) ** 2, axis=1))
    refs = frfs.references
    shapes, omega, damping, mult = {"tool": [], "arm": []}, [], [], []
    has_arm = "arm" in frfs.face
    Ms = []
    for r in range(n):
        M = {face: np.full((positions, len(refs)), np.nan) for face in ("tool", "arm")}
        for k in range(len(frfs.face)):
            M[frfs.face[k]][frfs.position[k], refs.index(int(frfs.reference[k]))] = C[k, r]
        if np.isnan(M["tool"]).any():
            _fail(frfs.file, "the FRF of every tool position from every reference", "missing ones")
        Ms.append(M)
    size = np.array([np.linalg.norm(M["tool"], 2) for M in Ms])
    for r in range(n):
        M = Ms[r]
        s = np.linalg.svd(M["tool"], compute_uv=False)
        MRR = 0.5 * (M["tool"][refs] + M["tool"][refs].T)
        vals, vecs = np.linalg.eigh(MRR)
        top = np.argsort(vals)[::-1]
        # the multiplicity: singular values of M above RANK_RATIO of the largest, and as many
        # positive driving-point eigenvalues; none for a pole whose constants are noise
        k_r = 0 if size[r] < SPURIOUS * size.max() else \
            min(int(np.sum(s > RANK_RATIO * s[0])), int(np.sum(vals[top] > RANK_RATIO ** 2 * vals[top[0]])))
        mult.append(k_r)
        if k_r == 0:
            continue
        keep = top[:k_r]
        PhiR = vecs[:, keep] * np.sqrt(vals[keep])
        solve = PhiR @ np.linalg.inv(PhiR.T @ PhiR)
        for face in ("tool", "arm") if has_arm else ("tool",):
            shapes[face].append(M[face] @ solve)
        omega += [omega_n[r]] * k_r
        damping += [zeta[r]] * k_r
    order = np.argsort(omega, kind="stable")
    tool = np.hstack(shapes["tool"])[:, order]
    arm = np.hstack(shapes["arm"])[:, order] if has_arm else None
    part = PartModes(np.asarray(omega)[order] ** 2, np.asarray(damping)[order], tool, arm,
                     360.0 * np.arange(positions) / positions, f"FRFs {Path(frfs.file).name}")
    modal_mass = 1.0 / tool[refs[0]] ** 2
    return Identification(part, modal_mass, fit_error, f, H, fitted, frfs, chart.frequency_hz, chart.order,
                          chart.stable, np.array(mult),
                          w_out / (2 * np.pi))


def resampled(ident: Identification, seed: int) -> FrfSet:
    """A parametric bootstrap sample of the tap test: the identified model's FRFs in the band,
    each times (1 + e_k n) with e_k its relative misfit (``fit_error``) and n complex Gaussian
    of unit rms per line (seeded). Identifications of such samples spread as the noise
    makes them spread (not by the model's own bias: a mode the references cannot see is
    missing from every sample)."""
    rng = np.random.default_rng(seed)
    shape = ident.fitted.shape
    noise = (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)
    return replace(ident.frfs, frequency_hz=ident.band_hz, data=ident.fitted * (1 + ident.fit_error[:, None] * noise),
                   file=f"{ident.frfs.file} (bootstrap {seed})")


HARMONIC_FIT = 0.8  # a mode whose shape over the tool positions is this much cos(nθ − β) is one of an n-wave pair
PARTNER_UNSEEN = 0.25  # the pair's other mode, sin(nθ − β), below this at every reference: the FRFs cannot show it


@dataclass(frozen=True)
class UnseenPartner:
    """A mode seen once (a pole of multiplicity 1) whose shape is one of an axisymmetric
    pair's, cos(nθ − β) over the tool positions to ``fit`` (the fraction of its square
    norm), while the pair's other mode sin(nθ − β) is below ``PARTNER_UNSEEN`` of its
    amplitude at every reference: the FRFs cannot show that mode, at or near
    ``frequency_hz``. ``positions`` (0-based): the tool positions where it is largest, a
    reference there sees it; ``blind_waves``: the wave numbers n < P/2 of which these
    references see one mode of a pair only (all n θ_j equal modulo π)."""

    frequency_hz: float
    waves: int
    fit: float
    references: tuple[int, ...]
    positions: tuple[int, ...]
    blind_waves: tuple[int, ...]


def blind_waves(angles_deg, references) -> tuple[int, ...]:
    """The wave numbers n (1 ≤ n < P/2, P positions) of which references at tool positions
    ``references`` (0-based, of the positions at ``angles_deg``) see one mode of a pair
    only: cos(nθ) and sin(nθ) at the references are parallel (n Δθ a multiple of π for every
    two references)."""
    theta = np.deg2rad(np.asarray(angles_deg, dtype=float))[list(references)]
    out = []
    for n in range(1, (len(angles_deg) + 1) // 2):
        pair = np.array([np.cos(n * theta), np.sin(n * theta)])
        s = np.linalg.svd(pair, compute_uv=False)
        if s.size < 2 or s[1] < 1e-6 * s[0]:
            out.append(n)
    return tuple(out)


def unseen_partners(ident: Identification) -> list[UnseenPartner]:
    """The identified modes that are one of an axisymmetric pair whose other mode the
    references cannot see (`UnseenPartner`): a tube's modes come in pairs of n waves
    around, and references at angles n Δθ ≡ 0 (mod π) apart all sit on the nodes of one
    of them (three references 60° apart: n = 3, 6)."""
    part, refs = ident.part, ident.frfs.references
    theta = np.deg2rad(part.angle_deg)
    per_mode = np.repeat(ident.multiplicity[ident.multiplicity > 0], ident.multiplicity[ident.multiplicity > 0])
    blind = blind_waves(part.angle_deg, refs)
    out = []
    for j in np.flatnonzero(per_mode == 1):
        phi = part.tool[:, j]
        best = (0.0, 0, 0.0)
        for n in range(1, (part.positions + 1) // 2):  # n < P/2: the pair's two modes differ at the positions
            basis = np.column_stack([np.cos(n * theta), np.sin(n * theta)])
            ab = np.linalg.lstsq(basis, phi, rcond=None)[0]
            fit = float(np.sum((basis @ ab) ** 2) / np.sum(phi ** 2))
            if fit > best[0]:
                best = (fit, n, float(np.arctan2(ab[1], ab[0])))
        fit, n, beta = best
        partner = np.sin(n * theta - beta)
        if fit >= HARMONIC_FIT and np.max(np.abs(partner[refs])) < PARTNER_UNSEEN:
            where = np.argsort(-np.abs(partner), kind="stable")
            where = where[np.abs(partner[where]) > 0.9 * np.abs(partner).max()]
            out.append(UnseenPartner(float(part.omega[j] / (2 * np.pi)), n, fit, tuple(refs),
                                     tuple(int(k) for k in sorted(where)), blind))
    return out


def simulated_frfs(part: PartModes, references, frequency_hz, noise: float = 0.0, seed: int = 0,
                   file: str = "simulated") -> FrfSet:
    """The tap test of a modelled part: receptances from each reference tool position (0-based)
    to every tool (and arm) position, H_ij = Σ_r φ_ir φ_jr/(ω_r² − ω² + 2iζ_rω_rω), times
    (1 + noise·n) with n complex Gaussian of unit rms per line (seeded): a relative error."""
    f = np.asarray(frequency_hz, dtype=float)
    w = 2 * np.pi * f[:, None]
    den = part.omega2[None, :] - w ** 2 + 1j * part.modal_damping[None, :] * w
    rng = np.random.default_rng(seed)
    rows, face, pos, ref = [], [], [], []
    faces = [("tool", part.tool)] + ([("arm", part.arm)] if part.arm is not None else [])
    for j in references:
        for name, Phi in faces:
            for i in range(part.positions):
                H = (Phi[i] * part.tool[j] / den).sum(axis=1)
                H = H * (1 + noise * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) / np.sqrt(2))
                rows.append(H)
                face.append(name)
                pos.append(i)
                ref.append(j)
    return FrfSet(f, np.array(rows), tuple(face), np.array(pos), np.array(ref), file)
