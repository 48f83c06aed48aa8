"""The dissertation's tube model (ch. 3.1): mesh size, clamp, modes, shape functions."""
import numpy as np
import pytest

from thinwall_cli.part.build import static_check
from thinwall_cli.part.fem.mesh import (
    TubeGeometry,
    clamped_nodes,
    coarseness_warnings,
    tube_mesh,
)
from thinwall_cli.part.fem.modal import (
    Material,
    natural_modes,
    static_full,
    static_modal,
    structural_model,
)
from thinwall_cli.part.fem.shape import rotation

MAT = Material(7800.0, 2.1e8, 0.3)


def test_paper_mesh_has_468_dofs_and_three_jaw_elements(paper_work):
    mesh = paper_work.mesh
    assert mesh.points.shape == (180, 3)
    assert mesh.cells.shape == (72, 8)
    assert paper_work.fixed_nodes.size == 24  # three elements, 8 nodes each
    assert paper_work.structure.n_dofs == 468  # (18·2·5 − 3·8)·3
    # the clamped nodes are exactly those of three chuck-end elements 120° apart
    held = [e for e in range(72) if set(mesh.cells[e]) <= set(paper_work.fixed_nodes)]
    assert len(held) == 3
    angles = sorted(np.rad2deg(np.arctan2(*mesh.points[mesh.cells[e]].mean(0)[[1, 0]])) % 360 for e in held)
    assert np.allclose(np.diff(angles), 120.0)
    assert all(mesh.points[mesh.cells[e], 2].max() <= mesh.geometry.length / 4 + 1e-12 for e in held)


def test_degenerate_pairs_and_mass_normalisation(paper_work):
    w2 = paper_work.modes.omega2
    # three-fold symmetric clamp: wave numbers n ≢ 0 (mod 3) come in exact pairs
    assert abs(w2[1] / w2[0] - 1) < 1e-6
    assert abs(w2[3] / w2[2] - 1) < 1e-6
    assert abs(w2[2] / w2[1] - 1) > 1e-3  # and the pairs are distinct
    phi, M, K = paper_work.modes.phi, paper_work.structure.M, paper_work.structure.K
    assert np.abs(phi.T @ (M @ phi) - np.eye(len(w2))).max() < 1e-9  # tables 2.2, (2.9)
    assert np.abs(phi.T @ (K @ phi) - np.diag(w2)).max() < 1e-9 * w2.max()  # tables 2.3


def test_shift_invert_matches_dense_solution(paper_work):
    import scipy.linalg as sla

    s = paper_work.structure
    dense = sla.eigh(s.K.toarray(), s.M.toarray(), eigvals_only=True)[:10]
    assert np.allclose(paper_work.modes.omega2, dense, rtol=1e-9)


def test_modal_static_sum_converges_to_full_solve(paper_work, paper_case):
    check = static_check(paper_work, paper_case)
    err = check["energy_error_by_modes"]
    assert np.all(np.diff(err) <= 1e-12)  # energy-norm error never grows as modes are added
    # with every mode the modal sum is the full solution
    s = paper_work.structure
    w2, phi = natural_modes(s, s.n_dofs)
    contact = paper_work.contacts[0]
    force = np.asarray(contact.gamma_tool.T @ (8.0 * contact.radial)).ravel()
    full = static_full(s, force)
    from thinwall_cli.part.fem.modal import ModalModel

    every = ModalModel(w2, phi, np.zeros_like(w2))
    assert np.allclose(static_modal(every, force), full, rtol=1e-8, atol=1e-12 * np.abs(full).max())
    partial = [np.linalg.norm(static_modal(every, force, m) - full) for m in (7, 50, 200)]
    assert partial[0] > partial[1] > partial[2]


def test_paper_face_centre_shape_function_is_beta(paper_work):
    """γ at the centre of an element face puts ¼ on each of its four nodes (3.1)."""
    for c in paper_work.contacts:
        for gamma, point, radius in ((c.gamma_tool, c.tool_point, paper_work.mesh.geometry.inner_radius),
                                     (c.gamma_arm, c.arm_point, paper_work.mesh.geometry.outer_radius)):
            g = gamma.toarray()
            nz = g[g != 0]
            assert nz.size == 12 and np.allclose(nz, 0.25)
            for comp in range(3):  # each row picks one component of four nodes
                assert set(paper_work.structure.dof_component[np.flatnonzero(g[comp])]) == {comp}
            # γ applied to the nodal coordinates gives the face centre (2.2)
            nodes = paper_work.structure.dof_node[np.flatnonzero(g[0])]
            centre = paper_work.mesh.points[nodes].mean(0)
            assert np.allclose(point, centre)
            assert np.hypot(*point[:2]) == pytest.approx(radius * np.cos(np.pi / 18))
            assert np.arctan2(point[1], point[0]) == pytest.approx(np.angle(np.exp(1j * c.angle)))


def test_rotation_and_radial_rows(paper_work):
    for c in paper_work.contacts:
        R = c.rotation
        assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
        assert np.allclose(R[:, 1], [np.cos(c.angle), np.sin(c.angle), 0])  # local y is radial
    s = paper_work.structure
    # a uniform translation d of the (unclamped part of the) mesh reads d·e_r at every contact
    d = np.array([0.3, -0.7, 0.2])
    u = d[s.dof_component]
    for c in paper_work.contacts:
        assert c.tool_row() @ u == pytest.approx(d @ c.radial)
        assert c.arm_row() @ u == pytest.approx(d @ c.radial)
    assert np.allclose(rotation(np.pi / 2), np.eye(3))


def test_radial_load_deflects_outward(paper_work, paper_case):
    check = static_check(paper_work, paper_case)
    # 8 N outward on element 1 at the bottom (−y): the wall there moves to −y
    assert check["fem_y"][0] < 0 and check["fem_y"][-1] < 0
    assert np.abs(check["fem_y"]).argmax() in (0, 17)


def test_refined_and_quadratic_meshes_converge():
    g = TubeGeometry(0.12, 0.006, 0.3191)

    def first(element, na, nc):
        mesh = tube_mesh(g, na, nc, 1, element)
        fixed = clamped_nodes(mesh, first_jaw_angle=np.deg2rad(-50))
        return natural_modes(structural_model(mesh.skfem_mesh, element, MAT, fixed), 2)[0][0]

    hex8 = [first("hex8", 4 * s, 18 * s) for s in (1, 2, 4)]
    hex27 = [first("hex27", 4 * s, 18 * s) for s in (1, 2, 3)]  # 16 x 72 hex27 (40k DOF) took 80 s of the suite
    for seq in (hex8, hex27):
        d = np.abs(np.diff(seq))
        assert d[1] < d[0]  # successive differences shrink
        assert np.all(np.diff(seq) < 0)  # locking: refinement softens monotonically
    # both families approach the same limit; hex27 gets there far faster
    assert abs(hex27[0] - hex27[-1]) < abs(hex8[0] - hex27[-1]) / 5
    assert abs(hex8[-1] / hex27[-1] - 1) < 0.2


def test_coarseness_warning():
    g = TubeGeometry(0.12, 0.006, 0.3191)
    assert coarseness_warnings(tube_mesh(g, 4, 18, 1, "hex8"))
    assert not coarseness_warnings(tube_mesh(g, 4, 18, 1, "hex27"))
    assert not coarseness_warnings(tube_mesh(TubeGeometry(0.12, 0.006, 0.05), 10, 144, 2, "hex8"))
