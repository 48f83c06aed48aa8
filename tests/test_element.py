"""The hex8/hex27 elements against references we did not write: Euler–Bernoulli beam
frequencies, rigid-body modes, exact mass, and the constant-strain patch test."""
import numpy as np
import pytest
import skfem

from thinwall_cli.part.fem.mesh import TubeGeometry, clamped_nodes, tube_mesh
from thinwall_cli.part.fem.modal import (
    Material,
    assemble,
    natural_modes,
    structural_model,
)

E, RHO, L, H = 2e11, 7800.0, 1.0, 0.05
BETA = np.array([1.875104068711961, 4.694091132974175])  # cos β cosh β = −1


def euler_bernoulli():
    return BETA**2 * np.sqrt(E * H**2 / 12 / RHO) / L**2


def cantilever(element, nx, ny):
    mesh = skfem.MeshHex.init_tensor(np.linspace(0, L, nx + 1), np.linspace(0, H, ny + 1),
                                     np.linspace(0, H, ny + 1))
    if element == "hex27":
        mesh = skfem.MeshHex2.from_mesh(mesh)
    fixed = np.flatnonzero(mesh.doflocs[0] < 1e-12)
    model = structural_model(mesh, element, Material(RHO, E, 0.0), fixed)
    w2, _ = natural_modes(model, 4)
    return np.sqrt(w2[[0, 2]]) / euler_bernoulli() - 1.0


def test_cantilever_hex27_matches_euler_bernoulli():
    err = cantilever("hex27", 40, 2)
    # slender (L/h = 20): shear and rotary inertia lower the 3-D result slightly below E-B
    assert -0.005 < err[0] < 0
    assert -0.02 < err[1] < 0


def test_cantilever_hex8_converges_to_euler_bernoulli():
    coarse = cantilever("hex8", 40, 2)
    fine = cantilever("hex8", 80, 4)
    assert abs(fine[0]) < 0.02
    assert abs(fine[0]) < abs(coarse[0]) / 3  # locking error falls with refinement


@pytest.mark.parametrize("element", ["hex8", "hex27"])
def test_free_tube_has_six_rigid_body_modes_and_exact_mass(element):
    g = TubeGeometry(0.12, 0.006, 0.3)
    mesh = tube_mesh(g, 2, 18, 1, element)
    mat = Material(7800.0, 2.1e8, 0.3)
    model = structural_model(mesh.skfem_mesh, element, mat, clamped_nodes(mesh, jaws=0))
    w2, _ = natural_modes(model, 8)
    assert np.all(np.abs(w2[:6]) < 1e-8 * w2[6])
    assert w2[6] > 1.0
    # total mass: translation along x gives uᵀMu = ρ V
    ux = np.zeros(model.n_dofs)
    ux[model.dof_component == 0] = 1.0
    mass = ux @ (model.M @ ux)
    n = mesh.n_circumferential
    ro, ri = g.outer_radius, g.inner_radius
    if element == "hex8":  # faceted: the annulus between two regular 18-gons
        area = 0.5 * n * np.sin(2 * np.pi / n) * (ro**2 - ri**2)
        assert mass == pytest.approx(mat.density * area * g.length, rel=1e-12)
    else:  # curved quadratic: close to the true annulus
        area = np.pi * (ro**2 - ri**2)
        assert mass == pytest.approx(mat.density * area * g.length, rel=1e-4)


@pytest.mark.parametrize("element", ["hex8", "hex27"])
def test_patch_test_constant_strain(element):
    """A linear displacement field gives zero nodal forces at every interior node."""
    mesh = skfem.MeshHex.init_tensor(*(np.linspace(0, 1, 4),) * 3)
    p = mesh.p.copy()
    interior = np.flatnonzero(np.all((p > 1e-9) & (p < 1 - 1e-9), axis=0))
    rng = np.random.default_rng(0)
    p[:, interior] += rng.uniform(-0.08, 0.08, (3, interior.size))  # distorted elements
    mesh = skfem.MeshHex(p, mesh.t)
    if element == "hex27":
        mesh = skfem.MeshHex2.from_mesh(mesh)
    K, _ = assemble(mesh, element, Material(1.0, 1.0, 0.3))
    x = mesh.doflocs
    G = np.array([[1e-3, 2e-3, 0.0], [0.5e-3, -1e-3, 3e-3], [0.0, 1e-3, 2e-3]])
    u = (G @ x).T.ravel()  # interleaved: node-major, components x, y, z
    f = (K @ u).reshape(-1, 3)
    inside = np.all((x > 1e-9) & (x < 1 - 1e-9), axis=0)
    assert np.abs(f[inside]).max() < 1e-12 * np.abs(f).max() + 1e-15
    assert np.abs(f[~inside]).max() > 0


@pytest.mark.parametrize("element", ["hex8", "hex20", "hex27", "tet10"])
def test_the_assembly_is_scikit_fems_elasticity_and_mass_forms(element):
    """`assemble` (element matrices formed in blocks from the scalar basis) against
    `skfem.asm` of skfem's own ``linear_elasticity`` and ρ u·v on the vector basis, on a
    distorted mesh, across several blocks (``chunk`` 5)."""
    from skfem.helpers import dot
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    from thinwall_cli.part.fem.modal import INTEGRATION_ORDER, SCALAR_ELEMENTS

    mesh = skfem.MeshHex.init_tensor(*(np.linspace(0, 1, 4),) * 3)
    rng = np.random.default_rng(1)
    p = mesh.p + rng.uniform(-0.05, 0.05, mesh.p.shape)
    mesh = skfem.MeshTet.init_tensor(*(np.linspace(0, 1, 3),) * 3) if element == "tet10" else skfem.MeshHex(p, mesh.t)
    if element == "hex27":
        mesh = skfem.MeshHex2.from_mesh(mesh)
    mat = Material(7800.0, 2e11, 0.3)
    K, M = assemble(mesh, element, mat, chunk=5)
    basis = skfem.Basis(mesh, skfem.ElementVector(SCALAR_ELEMENTS[element]()), intorder=INTEGRATION_ORDER[element])
    lam, mu = lame_parameters(mat.youngs_modulus, mat.poisson_ratio)
    K0 = skfem.asm(linear_elasticity(lam, mu), basis)
    M0 = skfem.asm(skfem.BilinearForm(lambda u, v, w: mat.density * dot(u, v)), basis)
    assert K.shape == K0.shape and np.abs(K - K0).max() <= 1e-12 * np.abs(K0).max()
    assert np.abs(M - M0).max() <= 1e-12 * np.abs(M0).max()


def test_a_degenerate_pair_comes_out_in_one_basis_whatever_the_solver():
    """The fig 4.1 tube keeps exactly degenerate n-wave pairs (the three jaws leave them):
    shift-invert Lanczos and a dense generalised eigensolver (LAPACK) return different bases
    of each pair; after `canonical_pairs` and the sign rule both give the same mode shapes."""
    import scipy.linalg as sla

    from thinwall_cli.part.fem.modal import canonical_pairs

    g = TubeGeometry(0.12, 0.006, 0.3191)
    mesh = tube_mesh(g, 4, 18, 1, "hex8")
    model = structural_model(mesh.skfem_mesh, "hex8", Material(7800.0, 2.1e8, 0.3),
                             clamped_nodes(mesh, 3, np.deg2rad(20.0), np.deg2rad(-50.0), 0.25 * g.length))
    w, v = natural_modes(model, 6)
    assert abs(w[1] / w[0] - 1) < 1e-9  # a degenerate pair
    wd, vd = sla.eigh(model.K.toarray(), model.M.toarray(), subset_by_index=[0, 5])
    vd = canonical_pairs(wd, vd / np.sqrt(np.einsum("ij,ij->j", vd, model.M @ vd)))
    vd *= np.sign(vd[np.argmax(np.abs(vd), axis=0), np.arange(6)])
    assert np.allclose(wd, w, rtol=1e-10)
    assert np.abs(vd - v).max() < 1e-6 * np.abs(v).max()
