"""Kinematics (docs/theory/beam.md Secs. 2-3) against independent references.

* The closed-form element exponential and its Frechet derivative against
  scipy.linalg.expm / expm_frechet (Al-Mohy & Higham), to 1e-12: both are
  accurate to a few ulps, so only round-off separates them.
* Exact geometry: a constant-curvature beam is a circular arc; a constant
  twist-and-bend element is a helix (Fig. 2 of the paper).
* The Jacobian J_he, the load Hessian and J_he' eps' against central
  finite differences of H (step 1e-6: truncation ~1e-12, round-off
  ~1e-10, so 1e-7 relative is a safe bound), on a split beam whose child
  members leave end and mid nodes.
"""

import numpy as np
import pytest
import scipy.linalg as sla

from beams import cantilever, member, rot_z, Model, Station
from strainbeam_ros.beam.kinematics import A_J, Kinematics, a_matrix, exp_strain
from strainbeam_ros.beam.quaternion import quaternions_from_axes


@pytest.mark.parametrize("scale", [1e-6, 0.3, 3.0, 12.0])
def test_exp_closed_form_matches_scipy(scale):
    rng = np.random.default_rng(3)
    eps = rng.normal(size=(9, 4)) * scale
    eps[:, 0] *= 0.05
    s = rng.uniform(0.05, 1.0, 9)
    out = exp_strain(eps, s, order=1)
    a = a_matrix(eps)
    for i in range(9):
        E_ref = sla.expm(a[i] * s[i])
        assert np.allclose(out["E"][i], E_ref, rtol=0, atol=1e-12 * max(1, np.abs(E_ref).max()))
        for j in range(4):
            L = sla.expm_frechet(a[i] * s[i], A_J[j] * s[i], compute_expm=False)
            assert np.allclose(out["dE"][i, j], L, rtol=0, atol=1e-12 * max(1, np.abs(L).max()))


def test_second_derivatives_of_exp():
    rng = np.random.default_rng(4)
    eps = rng.normal(size=(6, 4)) * 2
    s = rng.uniform(0.1, 0.8, 6)
    out = exp_strain(eps, s, order=2, direction=eps[::-1].copy())
    h = 1e-6
    for j in range(4):
        ep, em = eps.copy(), eps.copy()
        ep[:, j] += h
        em[:, j] -= h
        fd = (exp_strain(ep, s)["dE"] - exp_strain(em, s)["dE"]) / (2 * h)
        assert np.allclose(out["d2E"][:, j], fd, atol=1e-7)
    v = eps[::-1]
    assert np.allclose(out["dEv"], np.einsum("nj,njab->nab", v, out["dE"]), atol=1e-13)
    assert np.allclose(out["d2Ev"], np.einsum("ni,nj,nijab->nab", v, v, out["d2E"]), atol=1e-12)


@pytest.mark.parametrize("case", ["large", "mixed"])
def test_directional_and_second_derivatives_vs_finite_differences(case):
    """dEv, d2Ev and the full d2E against central differences of E and dE,
    at large element angles phi = s |k| > 0.5 (sin/cos branch of the f_n)
    and on a batch mixing both branches."""
    rng = np.random.default_rng(11)
    n = 12
    k = rng.normal(size=(n, 3))
    k /= np.linalg.norm(k, axis=1)[:, None]
    phi = rng.uniform(0.6, 3.0, n)
    if case == "mixed":
        phi[::2] = rng.uniform(0.01, 0.45, n // 2)
    s = rng.uniform(0.2, 1.0, n)
    eps = np.column_stack([rng.normal(size=n) * 0.05, k * (phi / s)[:, None]])
    assert (np.linalg.norm(s[:, None] * eps[:, 1:], axis=1) > 0.5).sum() >= n // 2
    v = rng.normal(size=(n, 4))
    out = exp_strain(eps, s, order=2, direction=v)
    h = 1e-6
    scale = max(1.0, np.abs(out["d2E"]).max())
    for j in range(4):
        ep, em = eps.copy(), eps.copy()
        ep[:, j] += h
        em[:, j] -= h
        fd = (exp_strain(ep, s)["dE"] - exp_strain(em, s)["dE"]) / (2 * h)
        assert np.abs(out["d2E"][:, j] - fd).max() < 1e-7 * scale
    assert np.allclose(out["d2E"], out["d2E"].transpose(0, 2, 1, 3, 4), rtol=0, atol=1e-13 * scale)
    # first directional derivative: central difference of E along v
    fd1 = (exp_strain(eps + h * v, s, order=0)["E"]
           - exp_strain(eps - h * v, s, order=0)["E"]) / (2 * h)
    assert np.abs(out["dEv"] - fd1).max() < 1e-7 * max(1.0, np.abs(out["dEv"]).max())
    # second: central difference of dEv along v, and second difference of E
    dp = exp_strain(eps + h * v, s, order=1, direction=v)["dEv"]
    dm = exp_strain(eps - h * v, s, order=1, direction=v)["dEv"]
    sc2 = max(1.0, np.abs(out["d2Ev"]).max())
    assert np.abs(out["d2Ev"] - (dp - dm) / (2 * h)).max() < 1e-7 * sc2
    t = 1e-4
    fd2 = (exp_strain(eps + t * v, s, order=0)["E"] - 2 * out["E"]
           + exp_strain(eps - t * v, s, order=0)["E"]) / t ** 2
    assert np.abs(out["d2Ev"] - fd2).max() < 1e-5 * sc2
    # the cheaper calls agree with the full one, and a batch with element-wise calls
    o1 = exp_strain(eps, s, order=1, direction=v)
    o1["dE1"] = exp_strain(eps, s, order=1)["dE"]
    for key in ("E", "dE", "dEv", "d2Ev", "dE1"):
        ref = out[key[:2]] if key == "dE1" else out[key]
        assert np.allclose(o1[key], ref, rtol=0, atol=1e-14 * max(1.0, np.abs(ref).max()))
    for i in (0, 1, n - 1):
        one = exp_strain(eps[i:i + 1], s[i:i + 1], order=2, direction=v[i:i + 1])
        for key in ("E", "dE", "dEv", "d2Ev", "d2E"):
            tol = 1e-14 * max(1.0, np.abs(out[key][i]).max())
            assert np.allclose(one[key][0], out[key][i], rtol=0, atol=tol)


def test_constant_curvature_is_a_circle():
    """k_y = -2 pi / L bends the beam into a full circle in the x-z plane
    (radius L / 2 pi, centre at (0, 0, L / 2 pi)), exact for any mesh."""
    L = 1.0
    model = cantilever(n=3, L=L)
    eps = np.tile([0.0, 0.0, -2 * np.pi / L, 0.0], (3, 1))
    H = Kinematics(model).evaluate(eps, order=0).H
    r = L / (2 * np.pi)
    s = model.node_s
    ref = np.stack([r * np.sin(s / r), 0 * s, r * (1 - np.cos(s / r))], axis=1)
    assert np.allclose(H[:, 0], ref, atol=1e-13)
    assert np.allclose(H[-1, 1], [1, 0, 0], atol=1e-13)      # tangent back to +x


def test_twist_and_bend_is_a_helix():
    """Constant (eps_x, k_x, k_y, k_z): the curve is a helix with curvature
    sqrt(k_y^2 + k_z^2) / ... ; checked by its invariant: the distance
    between points s apart depends on s only (rigid screw symmetry)."""
    model = cantilever(n=8, L=2.0)
    eps = np.tile([0.02, 1.3, -0.9, 0.4], (8, 1))
    H = Kinematics(model).evaluate(eps, order=0).H
    p = H[0::2, 0]          # element end nodes, equally spaced
    d1 = np.linalg.norm(p[1:] - p[:-1], axis=1)
    d2 = np.linalg.norm(p[2:] - p[:-2], axis=1)
    assert np.ptp(d1) < 1e-12 and np.ptp(d2) < 1e-12
    assert np.all(d1 < 2.0 / 8 * 1.02 + 1e-12)


def split_model():
    """Root member with children at an end node and at a mid node, and a
    grandchild: the tree cases of the Jacobian."""
    m = Model([member("root", 3, 0.6), member("b1", 3, 0.5, parent="root", s=0.6, axes=rot_z(0.4)),
               member("b2", 3, 0.5, parent="root", s=0.6, axes=rot_z(-0.4)),
               member("b3", 2, 0.2, parent="b1", s=0.25, axes=rot_z(0.7))],
              stations={"t1": Station("t1", "b1", 0.5)})
    return m.index()


@pytest.mark.parametrize("make", [lambda: cantilever(5), split_model])
def test_jacobian_hessian_and_velocity_terms_vs_finite_differences(make):
    model = make()
    kin = Kinematics(model)
    rng = np.random.default_rng(7)
    eps = rng.normal(size=(model.n_elements, 4)) * 0.6
    eps[:, 0] *= 0.01
    st = kin.evaluate(eps, order=2)
    assert np.allclose(np.einsum("nab,ncb->nac", st.H[:, 1:], st.H[:, 1:]), np.eye(3), atol=1e-13)
    h = 1e-6
    Jfd = np.zeros_like(st.J)
    for e in range(model.n_elements):
        for j in range(4):
            ep, em = eps.copy(), eps.copy()
            ep[e, j] += h
            em[e, j] -= h
            Jfd[:, :, :, e, j] = (kin.evaluate(ep, 0).H - kin.evaluate(em, 0).H) / (2 * h)
    assert np.abs(Jfd - st.J).max() < 1e-7 * np.abs(st.J).max()
    # adjoint / forward products agree with the formed J
    f = rng.normal(size=st.H.shape)
    v = rng.normal(size=eps.shape)
    assert np.allclose(st.adjoint(f), st.J_flat().T @ f.ravel(), atol=1e-12)
    assert np.allclose(st.forward(v).ravel(), st.J_flat() @ v.ravel(), atol=1e-12)
    # Hessian contraction = d/d eps (J^T f) at fixed f
    KH = st.hessian_contract(f)
    fd = np.zeros_like(KH)
    for i in range(eps.size):
        ep, em = eps.ravel().copy(), eps.ravel().copy()
        ep[i] += h
        em[i] -= h
        fd[:, i] = (kin.evaluate(ep, 1).adjoint(f) - kin.evaluate(em, 1).adjoint(f)) / (2 * h)
    assert np.abs(KH - fd).max() < 1e-7 * np.abs(KH).max()
    # J' eps' = second directional derivative of H along eps'
    acc = kin.evaluate(eps, 1, direction=v).accel_quadratic()
    t = 1e-4
    fd2 = (kin.evaluate(eps + t * v, 0).H - 2 * st.H + kin.evaluate(eps - t * v, 0).H) / t ** 2
    assert np.abs(acc - fd2).max() < 1e-5 * np.abs(acc).max()


def test_quaternions_of_node_frames():
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        x, y, z, w = q
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        q2 = quaternions_from_axes(R.T[None])[0]      # rows of R.T = axes
        assert np.allclose(q2, q * np.sign(w), atol=1e-12)


def test_missing_numba_fails_with_what_to_install():
    """Without numba the solver refuses to import with an ImportError that
    names the package to install (the compiled kernels have no fallback)."""
    import subprocess
    import sys
    from conftest import child_env
    code = ("import sys\n"
            "class Block:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name == 'numba' or name.startswith('numba.'):\n"
            "            raise ImportError('No module named numba (blocked)')\n"
            "sys.meta_path.insert(0, Block())\n"
            "try:\n"
            "    import strainbeam_ros.beam.kinematics\n"
            "except ImportError as exc:\n"
            "    print('IMPORTERROR', exc)\n")
    out = subprocess.run([sys.executable, "-c", code], env=child_env(), capture_output=True,
                         text=True, timeout=120)
    assert "IMPORTERROR" in out.stdout, out.stdout + out.stderr
    assert "pip install numba" in out.stdout and "python3-numba" in out.stdout


def test_mass_matrix_recursion_equals_dense_product():
    """M_FF from the composite-body recursion (BeamSystem.M_FF, J never
    formed) against J^T M J formed densely in the test from the Jacobian
    (itself checked against finite differences above), on the split beam
    with lumped masses at end, mid and child-root-adjacent nodes: the two
    differ by round-off only (1e-13 relative)."""
    from strainbeam_ros.beam.model import LumpedMass
    from strainbeam_ros.beam.system import BeamSystem
    base = split_model()
    lm = [LumpedMass("root", 0.3, 2.0, np.array([0.01, 0.05, -0.02]), np.diag([0.1, 0.2, 0.3])),
          LumpedMass("b1", 0.5, 1.0, np.array([0.0, 0.1, 0.0]), np.diag([0.05, 0.02, 0.01])),
          LumpedMass("b3", 0.1, 0.5, np.zeros(3), np.eye(3) * 0.01)]
    model = Model(list(base.members), stations=dict(base.stations), lumped_masses=lm).index()
    sys_ = BeamSystem(model)
    rng = np.random.default_rng(5)
    for scale in (0.0, 0.3, 2.0):
        st = sys_.kin.evaluate(rng.normal(size=(model.n_elements, 4)) * scale, order=1)
        Jf = st.J_flat()
        ref = Jf.T @ (sys_.M4 @ st.J.reshape(4 * sys_.N, -1)).reshape(Jf.shape)
        M = sys_.M_FF(st)
        assert np.abs(M - ref).max() < 1e-13 * np.abs(ref).max()
        assert np.allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(ref).max())


@pytest.mark.parametrize("make", [lambda: cantilever(4), split_model])
def test_tree_topology_against_parent_walk(make):
    """The compiled topology pass (visiting order, group roots and the
    joint relation D as CSR, built without the dense matrix) against the
    definitions evaluated here by walking the parent links of every node:
    D[n, k] iff joint k's node lies on the path from n to its root;
    the order visits each node once, a parent before its children and
    breadth first; the anc rows are the rows of D at the joints' start
    nodes.  Exact (integer) equality."""
    model = make()
    kin = Kinematics(model)
    N, nj = kin.n_nodes, kin.joint_node.size
    D = np.zeros((N, nj), bool)
    root = np.empty(N, int)
    depth = np.empty(N, int)
    for n in range(N):
        path = [n]
        while kin.parent[path[-1]] != path[-1]:
            path.append(kin.parent[path[-1]])
        root[n], depth[n] = path[-1], len(path)
        for k in range(nj):
            D[n, k] = kin.joint_node[k] in path
    assert np.array_equal(kin.D, D)
    assert np.array_equal(kin.Df, D.astype(float))
    assert np.array_equal(kin.U, D[kin.joint_start].astype(float))
    assert np.array_equal(kin.group_root, root)
    assert sorted(kin.order) == list(range(N))
    pos = np.empty(N, int)
    pos[kin.order] = np.arange(N)
    assert all(pos[kin.parent[n]] < pos[n] for n in range(N) if kin.parent[n] != n)
    assert np.all(np.diff(depth[kin.order]) >= 0)
    for ptr, idx, rows in ((kin._node_ptr, kin._node_joints, np.arange(N)),
                           (kin._anc_ptr, kin._anc_joints, kin.joint_start)):
        for r, n in enumerate(rows):
            assert list(idx[ptr[r]:ptr[r + 1]]) == list(np.flatnonzero(D[n]))


def test_live_load_stiffness_and_jacobian_rows_vs_finite_differences():
    """dR_ext/d eps of loads that turn with the nodes (follower force and
    moment at a grandchild's mid node, dead moment at a child's tip, dead
    force at the root member) on the split beam, from the loaded nodes'
    Jacobian rows only, against central differences of R_ext (step 1e-6,
    1e-7 relative as above); and those rows equal the rows of the full J."""
    from beams import LoadSet, PointLoad
    from strainbeam_ros.beam.system import BeamSystem
    model = split_model()
    sys_ = BeamSystem(model)
    b3 = model.member_nodes("b3")
    b1 = model.member_nodes("b1")
    loads = LoadSet([PointLoad(int(b3[1]), np.array([0.5, -1.0, 2.0]), np.array([0.3, 0.2, -0.4]),
                               True),
                     PointLoad(int(b1[-1]), np.zeros(3), np.array([-0.2, 0.5, 0.1]), False),
                     PointLoad(2, np.array([0.0, 1.0, -1.5]), np.zeros(3), False)])
    rng = np.random.default_rng(3)
    eps = sys_.eps0 + 0.4 * rng.standard_normal(sys_.ns) * np.tile([0.01, 1, 1, 1], sys_.ne)
    st = sys_.kin.evaluate(eps.reshape(-1, 4), order=2)
    nodes = np.array([int(b3[1]), 0, int(b1[-1])])
    rows = st.jacobian_rows(nodes)
    assert np.array_equal(rows, st.J[nodes].reshape(rows.shape))
    assert np.array_equal(st.jacobian_rows(nodes), rows)      # J formed: its rows
    _, dR, _ = sys_.external_force(st, loads, 0.0, tangent=True)
    h = 1e-6
    fd = np.zeros_like(dR)
    for i in range(eps.size):
        ep, em = eps.copy(), eps.copy()
        ep[i] += h
        em[i] -= h
        Rp = sys_.external_force(sys_.kin.evaluate(ep.reshape(-1, 4), order=1), loads, 0.0)[0]
        Rm = sys_.external_force(sys_.kin.evaluate(em.reshape(-1, 4), order=1), loads, 0.0)[0]
        fd[:, i] = (Rp - Rm) / (2 * h)
    assert np.abs(dR - fd).max() < 1e-7 * np.abs(dR).max()
