"""Assembly, modal analysis and static checks of the workpiece (ch. 2.2, 3.1).

K and M are assembled with scikit-fem (full Gauss integration: 2×2×2 points for hex8,
3×3×3 for hex27), the clamped degrees of freedom are removed, and the generalised
eigenproblem (K − ω²M) D̄ = 0 (2.6) is solved by shift-invert Lanczos. Eigenvectors are
mass-normalised so that φᵀMφ = I and φᵀKφ = [ω²] (2.7–2.9).

Degree-of-freedom order (the public order of every `phi` and `gamma` in thinwall): the
free DOFs of the mesh, node by node in ascending node index, components x, y, z within a
node; DOF d of the full mesh is node d // 3, component d % 3.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem
from skfem.models.elasticity import lame_parameters


@dataclass(frozen=True)
class Material:
    """Isotropic linear elastic material (SI units)."""

    density: float
    youngs_modulus: float
    poisson_ratio: float


@dataclass(frozen=True)
class StructuralModel:
    """Stiffness and mass of the free DOFs.

    Attributes
    ----------
    K, M : scipy.sparse.csr_matrix (n, n)
    free_dofs : ndarray (n,)
        Full-mesh DOF index (3·node + component) of every free DOF, ascending.
    n_nodes : int
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    free_dofs: np.ndarray
    n_nodes: int

    @property
    def n_dofs(self) -> int:
        return self.free_dofs.size

    @property
    def dof_node(self) -> np.ndarray:
        return self.free_dofs // 3

    @property
    def dof_component(self) -> np.ndarray:
        return self.free_dofs % 3

    def free_index(self) -> np.ndarray:
        """Map full-mesh DOF → position among free DOFs (−1 where fixed)."""
        idx = -np.ones(3 * self.n_nodes, dtype=int)
        idx[self.free_dofs] = np.arange(self.n_dofs)
        return idx

    def expand(self, u: np.ndarray) -> np.ndarray:
        """Free-DOF vector(s) (n,) or (n, m) → nodal displacements (N, 3) or (m, N, 3)."""
        u = np.asarray(u)
        cols = u[:, None] if u.ndim == 1 else u
        full = np.zeros((3 * self.n_nodes, cols.shape[1]))
        full[self.free_dofs] = cols
        out = full.T.reshape(cols.shape[1], self.n_nodes, 3)
        return out[0] if u.ndim == 1 else out


# the scalar element of each element name (hex20: the 20-node serendipity brick, Abaqus' C3D20)
SCALAR_ELEMENTS = {"hex8": skfem.ElementHex1, "hex20": skfem.ElementHexS2, "hex27": skfem.ElementHex2,
                   "tet10": skfem.ElementTetP2}
# full integration: 2×2×2 Gauss points for hex8 (as C3D8), 3×3×3 for hex20 (as C3D20, not the
# reduced 2×2×2 of C3D20R) and hex27, degree 4 for tet10 (the mass)
INTEGRATION_ORDER = {"hex8": 3, "hex20": 5, "hex27": 5, "tet10": 4}


def assemble(skfem_mesh, element: str, material: Material, chunk: int = 256) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Global K and M of a hex8, hex20, hex27 or tet10 mesh (all DOFs, skfem's interleaved
    order 3·node + c), from scikit-fem's scalar basis (its quadrature, gradients and
    Jacobians) with the isotropic element matrices formed in blocks of ``chunk`` elements:

        K_e[(a,i),(b,j)] = Σ_q w_q [λ ∂_i N_a ∂_j N_b + μ ∂_j N_a ∂_i N_b + μ δ_ij ∇N_a·∇N_b]
        M_e[(a,i),(b,j)] = ρ δ_ij Σ_q w_q N_a N_b

    (2μ ε(u):ε(v) + λ tr ε(u) tr ε(v), skfem's ``linear_elasticity``, with u = N_b e_j,
    v = N_a e_i). The same matrices as ``skfem.asm`` of that form and of ρ u·v on the vector
    basis (tests/test_element.py, to rounding), without its loop over the (3·27)² local
    pairs of a hex27: on the aluminium tube's 16 × 72 hex27 mesh about 8 s there."""
    scalar = SCALAR_ELEMENTS[element]()
    basis = skfem.Basis(skfem_mesh, scalar, intorder=INTEGRATION_ORDER[element])
    lam, mu = lame_parameters(material.youngs_modulus, material.poisson_ratio)
    rho = material.density
    dofs = basis.element_dofs  # (nb, E) scalar DOF of each local function
    nb, n_el = dofs.shape
    grad = np.stack([basis.basis[a][0].grad for a in range(nb)])  # (nb, 3, E, Q)
    value = np.stack([np.asarray(basis.basis[a][0]) for a in range(nb)])  # (nb, E, Q)
    dx = basis.dx  # (E, Q) quadrature weights times |det J|
    n = 3 * basis.N
    eye = np.eye(3)
    k_parts, m_parts, rows, cols = [], [], [], []
    local = (3 * dofs[:, None, :] + np.arange(3)[None, :, None]).reshape(3 * nb, n_el)  # (a, i) -> 3·dof + i
    for lo in range(0, n_el, chunk):
        e = slice(lo, min(lo + chunk, n_el))
        G = np.transpose(grad[:, :, e], (2, 3, 0, 1))  # (E, Q, nb, 3)
        H = np.einsum("eqai,eqbj->eaibj", G * dx[e][:, :, None, None], G, optimize=True)  # Σ_q w ∂_i N_a ∂_j N_b
        Ke = lam * H + mu * np.transpose(H, (0, 1, 4, 3, 2)) \
            + mu * np.einsum("eakbk->eab", H)[:, :, None, :, None] * eye[None, None, :, None, :]
        Nv = np.transpose(value[:, e], (1, 2, 0))  # (E, Q, nb)
        mass = rho * np.einsum("eqa,eqb->eab", Nv * dx[e][:, :, None], Nv, optimize=True)
        Me = mass[:, :, None, :, None] * eye[None, None, :, None, :]
        idx = local[:, e].T  # (E, 3 nb)
        rows.append(np.repeat(idx, 3 * nb, axis=1).ravel())
        cols.append(np.tile(idx, (1, 3 * nb)).ravel())
        k_parts.append(Ke.reshape(len(idx), -1).ravel())
        m_parts.append(Me.reshape(len(idx), -1).ravel())
    r, c = np.concatenate(rows), np.concatenate(cols)
    K = sp.csr_matrix((np.concatenate(k_parts), (r, c)), shape=(n, n))
    M = sp.csr_matrix((np.concatenate(m_parts), (r, c)), shape=(n, n))
    return K, M


def structural_model(skfem_mesh, element: str, material: Material, fixed_nodes) -> StructuralModel:
    """Assemble and remove the DOFs of ``fixed_nodes`` (encastred: all three components)."""
    K, M = assemble(skfem_mesh, element, material)
    n_nodes = K.shape[0] // 3
    fixed = np.zeros(3 * n_nodes, dtype=bool)
    fixed_nodes = np.asarray(fixed_nodes, dtype=int)
    for c in range(3):
        fixed[3 * fixed_nodes + c] = True
    free = np.flatnonzero(~fixed)
    K = K[free][:, free].tocsr()
    M = M[free][:, free].tocsr()
    # exact symmetry (assembly leaves round-off asymmetry of order 1e-16 relative)
    K = ((K + K.T) * 0.5).tocsr()
    M = ((M + M.T) * 0.5).tocsr()
    return StructuralModel(K, M, free, n_nodes)


class Damped:
    """ω, the modal damping diag(2ξ_iω_i) (ch. 3.1) and the mode count of a modal model with
    ``omega2`` and ``damping_ratio`` (a `ModalModel`, or a workpiece's modes at the contacts)."""

    @property
    def omega(self) -> np.ndarray:
        return np.sqrt(self.omega2)

    @property
    def modal_damping(self) -> np.ndarray:
        """Diagonal of C_φ = diag(2 ξ_i ω_i) (ch. 3.1)."""
        return 2.0 * self.damping_ratio * self.omega

    @property
    def n_modes(self) -> int:
        return self.omega2.size


@dataclass(frozen=True)
class ModalModel(Damped):
    """Mass-normalised modal model with modal damping (2.11, 3.1).

    Attributes
    ----------
    omega2 : ndarray (m,)
        Squared natural frequencies (rad²/s²), ascending.
    phi : ndarray (n, m)
        Mass-normalised mode shapes over the free DOFs.
    damping_ratio : ndarray (m,)
        ξ_i; the modal damping matrix is diag(2 ξ_i ω_i).
    """

    omega2: np.ndarray
    phi: np.ndarray
    damping_ratio: np.ndarray

    def truncate(self, m: int) -> "ModalModel":
        """Keep the first m modes (2.12)."""
        if not 1 <= m <= self.n_modes:
            raise ValueError(f"cannot keep {m} of {self.n_modes} modes")
        return ModalModel(self.omega2[:m], self.phi[:, :m], self.damping_ratio[:m])


def natural_modes(model: StructuralModel, count: int, shift: float | None = None):
    """Lowest ``count`` eigenpairs of (K − ω²M) D̄ = 0 (2.6), mass-normalised (2.7).

    Shift-invert Lanczos about ``shift`` (default: slightly below zero, so that a free
    structure with rigid-body modes factorises too), K − σM factorised by SuperLU in its
    symmetric mode with a minimum-degree ordering of its (symmetric) pattern: on the
    aluminium tube's 16 × 72 hex27 mesh (40 581 DOF) 1.1 s and 1.8e7 factor entries, where
    the default column ordering (COLAMD, for unsymmetric matrices) took 19 s and 8.5e7.
    Each mode's sign is fixed so that its largest-magnitude component is positive. Dense
    for tiny models where ARPACK cannot run.

    Returns
    -------
    omega2 : ndarray (count,)
    phi : ndarray (n, count), φᵀMφ = I
    """
    n = model.n_dofs
    if not 1 <= count <= n:
        raise ValueError(f"count must be in [1, {n}], got {count}")
    K, M = model.K, model.M
    if shift is None:
        shift = -1e-6 * float(np.median(K.diagonal() / M.diagonal()))
    if count >= n - 1 or n <= 200:
        import scipy.linalg as sla

        w, v = sla.eigh(K.toarray(), M.toarray())
        w, v = w[:count], v[:, :count]
    else:
        lu = spla.splu((K - shift * M).tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        inverse = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
        w, v = spla.eigsh(K, k=count, M=M, sigma=shift, which="LM", v0=np.ones(n), OPinv=inverse)
        order = np.argsort(w)
        w, v = w[order], v[:, order]
    norms = np.sqrt(np.einsum("ij,ij->j", v, M @ v))
    v = canonical_pairs(w, v / norms)
    signs = np.sign(v[np.argmax(np.abs(v), axis=0), np.arange(v.shape[1])])
    v = v * np.where(signs == 0, 1.0, signs)
    return w, v


DEGENERATE = 1e-9  # eigenvalues this close (relative) span one eigenspace: its basis is chosen, not computed


def canonical_pairs(omega2: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Each cluster of equal eigenvalues (the n-wave pairs an axisymmetric part keeps where the
    clamp leaves them degenerate) in one basis fixed by the space alone: the eigenvectors of
    the cluster's restriction of a fixed diagonal form Σ_d c_d x_d² (c_d = cos(0.7 d + 0.3)
    over the DOF index d), ascending. Any M-orthonormal basis of the eigenspace is a solution,
    and which one an eigensolver returns depends on its rounding (the LU's ordering, the
    BLAS): the lobes do not depend on it, but a controller designed on the modal states can,
    through its iterations and searches. With this basis the same part gives the same modes."""
    out = phi.copy()
    c = np.cos(0.7 * np.arange(phi.shape[0]) + 0.3)
    i = 0
    while i < len(omega2):
        j = i + 1
        while j < len(omega2) and abs(omega2[j] - omega2[i]) <= DEGENERATE * max(abs(omega2[i]), 1e-300):
            j += 1
        if j - i > 1:
            V = phi[:, i:j]
            _, Q = np.linalg.eigh(V.T @ (c[:, None] * V))
            out[:, i:j] = V @ Q
        i = j
    return out


def modal_model(model: StructuralModel, count: int, damping_ratio) -> ModalModel:
    """Modes and modal damping: ``damping_ratio`` is a scalar or one value per mode."""
    omega2, phi = natural_modes(model, count)
    xi = np.broadcast_to(np.asarray(damping_ratio, dtype=float), (count,)).copy()
    return ModalModel(omega2, phi, xi)


def static_full(model: StructuralModel, force: np.ndarray) -> np.ndarray:
    """Full FEM static displacement: K u = F."""
    return spla.spsolve(model.K.tocsc(), force)


def static_modal(modes: ModalModel, force: np.ndarray, m: int | None = None) -> np.ndarray:
    """Modal-sum static displacement with the first m modes: u ≈ Σ φ_i φ_iᵀF / ω_i² (2.12)."""
    m = modes.n_modes if m is None else m
    phi = modes.phi[:, :m]
    return phi @ ((phi.T @ force) / modes.omega2[:m])
