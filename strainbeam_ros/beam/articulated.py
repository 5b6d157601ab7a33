"""Articulated (composite-body) factorization and solve of the iteration
matrix of an unconstrained structural model (docs/theory/time-integration.md
Sec. 5): O(n) work and storage instead of the dense O(n^3) factorization
and O(n^2) triangular solves.

The matrix solved is

    A = c_M J^T M J + blockdiag(K_e + c_C C_e),

(``J = J_he``, M the node mass ``BeamSystem.M4`` acting on H, K_e and C_e
the element stiffness and damping blocks; in the transient c_M = beta',
c_C = gamma').  Every node's H = [p; w_x; w_y; w_z] is a frame, so its
variation is a twist: ``dH_n = [[0, a^T], [0, [w]x]] H_n`` with the
6-vector ``xi_n = (a, w)`` (translation and rotation in the node's own
axes).  A strain increment of element e turns its mid and end node by
``dE_k E_k^-1`` (a twist, ``S_n deps_e``) and carries everything
downstream rigidly (the adjoint of the transfer, ``Ad(T_n)``):

    xi_n = Ad(T_n) xi_p(n) + [n ends joint k of e] S_n deps_e,
    Ad([[1, t^T], [0, R]]) = [[R, R [t]x], [0, R]].

``dq^T A dq`` is then a sum of element-local quadratic forms in the
twists (the element mass couples only the start, mid and end node of one
element; node blocks ``B_x^T (M_xy (x) I_3) B_y`` with B the twist basis
of H) plus the element blocks.  Eliminating each element's four strain
increments leaf to root (a 4 x 4 Schur complement) leaves a 6 x 6
articulated inertia per node; the solve is one pass back (the load of
each subtree) and one pass out (the strain increments and the node
twists).  The load stiffness (load Hessian, loads turning with the nodes)
and the body-motion tangent do not enter: the residual, hence the
converged state, is unchanged; they only change the modified-Newton
contraction (measured: docs/theory/time-integration.md Sec. 5).

The factors are packed for :func:`.linalg.lu_solve_kernel` (kind
:data:`KIND`): ``lu`` (STRIDE, n_items + 1) Fortran order, one column of
floats per item, ``piv`` (int32) the item list.  Items, in a parent-before
-child order: 0 a clamped root node, 1 a node hanging rigidly off its
parent (a member's kink), 2 an element (start, mid and end node).
"""

from __future__ import annotations

import numpy as np

from ._exp_kernels import _jit

__all__ = ["KIND", "STRIDE", "plan", "factor", "solve_kernel", "factor_kernel"]

#: Factors.kind of the articulated factors (beam/linalg.py)
KIND = 3
#: floats per item: Dinv (16), A_es (24), L (24), S_mid (24), S_end (24),
#: Ad_mid (36), Ad_end (36)
STRIDE = 184
_O_DINV, _O_AES, _O_L, _O_SM, _O_ST, _O_ADM, _O_ADT = 0, 16, 40, 64, 88, 112, 148
#: ints per item in piv (after the 2-int header): type, a, b, c, d
_IW = 5


def plan(sys):
    """The item list (int32, for ``piv``) of a system's node tree, or None
    when the recursion does not apply: mass coupling two nodes that are
    not nodes of one element, or a non-symmetric mass."""
    kin = sys.kin
    N, ne = kin.n_nodes, kin.n_elements
    M4 = sys.M4.tocoo()
    if abs(sys.M4 - sys.M4.T).max() > 1e-14 * max(abs(M4.data).max(initial=0.0), 1e-300):
        return None
    elem_of = np.full(N, -1, np.int64)            # the element a mid node belongs to
    elem_of[kin.elem_mid] = np.arange(ne)
    nodes3 = np.stack([kin.elem_start, kin.elem_mid, kin.elem_end], 1)
    nr, nc = M4.row // 4, M4.col // 4
    off = (nr != nc) & (M4.data != 0)
    if off.any():
        pairs = {(int(a), int(b)) for a, b in zip(nr[off], nc[off])}
        local = set()
        for s, m, t in nodes3:
            for a in (s, m, t):
                for b in (s, m, t):
                    local.add((int(a), int(b)))
        if not pairs <= local:
            return None
    items = []
    done = np.zeros(ne, bool)
    for n in kin.order:
        p = kin.parent[n]
        k = kin.joint_of[n]
        if p == n:
            items.append((0, n, 0, 0, 0))
        elif k < 0:
            items.append((1, n, p, 0, 0))
        else:
            e = kin.joint_elem[k]
            if not done[e]:
                done[e] = True
                items.append((2, e, *nodes3[e]))
    head = np.array([len(items), N], np.int32)
    return np.concatenate([head, np.array(items, np.int32).ravel()])


def factor(items, sys, st, c_mass, c_damp):
    """Articulated factors (lu, piv, KIND) of c_mass J^T M J + K + c_damp
    C at the kinematic state ``st`` (order >= 1) for the item list of
    :func:`plan`; unpack into :func:`.linalg.lu_solve_kernel`."""
    n_items = int(items[0])
    lu = np.zeros((STRIDE, n_items + 1), order="F")   # (+1: never a 1-column array)
    kin = sys.kin
    factor_kernel(items, kin.joint_of, st.T, st.dE, st.H, *sys._M4_csr, sys.Kb, sys.Cb,
                  float(c_mass), float(c_damp), bool(sys.has_damping), lu)
    return lu, items, KIND


@_jit
def _mass_block(indptr, indices, data, x, y, out):
    """out (4, 4) = the node block (x, y) of the CSR node mass."""
    for a in range(4):
        for b in range(4):
            out[a, b] = 0.0
        for t in range(indptr[4 * x + a], indptr[4 * x + a + 1]):
            c = indices[t]
            if 4 * y <= c < 4 * y + 4:
                out[a, c - 4 * y] += data[t]


@_jit
def _twist_basis(H, n, B):
    """B (4, 3, 6): dH_n = sum_k xi_k B[:, :, k] for the twist xi = (a, w)
    of node n, dH = [[0, a^T], [0, [w]x]] H_n (module docstring)."""
    for a in range(4):
        for c in range(3):
            for k in range(6):
                B[a, c, k] = 0.0
    for i in range(3):
        for c in range(3):
            B[0, c, i] = H[n, 1 + i, c]
    # [w]x rows: row 0 = (0, -w2, w1), row 1 = (w2, 0, -w0), row 2 = (-w1, w0, 0)
    for c in range(3):
        B[1, c, 5] = -H[n, 2, c]
        B[1, c, 4] = H[n, 3, c]
        B[2, c, 5] = H[n, 1, c]
        B[2, c, 3] = -H[n, 3, c]
        B[3, c, 4] = -H[n, 1, c]
        B[3, c, 3] = H[n, 2, c]


@_jit
def _twist_mass(indptr, indices, data, c_mass, H, x, y, Bx, By, Mb, out):
    """out (6, 6) = c_mass Bx^T (M_xy (x) I_3) By: the node mass block (x,
    y) in the twists of x and y."""
    _mass_block(indptr, indices, data, x, y, Mb)
    _twist_basis(H, x, Bx)
    _twist_basis(H, y, By)
    Z = np.empty((4, 3, 6))                  # (M_xy (x) I_3) By
    for a in range(4):
        for c in range(3):
            for l in range(6):
                Z[a, c, l] = (Mb[a, 0] * By[0, c, l] + Mb[a, 1] * By[1, c, l]
                              + Mb[a, 2] * By[2, c, l] + Mb[a, 3] * By[3, c, l])
    for k in range(6):
        for l in range(6):
            out[k, l] = 0.0
    for a in range(4):
        for c in range(3):
            for k in range(6):
                w = c_mass * Bx[a, c, k]
                if w != 0.0:
                    for l in range(6):
                        out[k, l] += w * Z[a, c, l]


@_jit
def _adjoint(T, n, Ad):
    """Ad (6, 6): the twist of a node hanging off its parent by the
    transfer T_n = [[1, t^T], [0, R]] is Ad xi_parent: a' = R a + R [t]x w,
    w' = det(R) R w."""
    R = T[n, 1:, 1:]
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
           - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    t0 = T[n, 0, 1]
    t1 = T[n, 0, 2]
    t2 = T[n, 0, 3]
    for i in range(3):
        # (R [t]x)[i, :] = (R[i,1] t2 - R[i,2] t1, R[i,2] t0 - R[i,0] t2, R[i,0] t1 - R[i,1] t0)
        for j in range(3):
            Ad[i, j] = R[i, j]
            Ad[3 + i, j] = 0.0
            Ad[3 + i, 3 + j] = det * R[i, j]
        Ad[i, 3] = R[i, 1] * t2 - R[i, 2] * t1
        Ad[i, 4] = R[i, 2] * t0 - R[i, 0] * t2
        Ad[i, 5] = R[i, 0] * t1 - R[i, 1] * t0


@_jit
def _joint_twists(T, dE, n, k, S):
    """S (6, 4): the twist of node n (joint k) per unit strain, dE_kj E_k^-1
    = [[0, (R dt)^T], [0, dR R^T]] with E_k = T_n."""
    for j in range(4):
        for i in range(3):
            acc = 0.0
            for c in range(3):
                acc += T[n, 1 + i, 1 + c] * dE[k, j, 0, 1 + c]
            S[i, j] = acc
        # W = dR R^T: w0 = W[2, 1], w1 = W[0, 2], w2 = W[1, 0]
        for i, (r, c) in enumerate(((2, 1), (0, 2), (1, 0))):
            acc = 0.0
            for m in range(3):
                acc += dE[k, j, 1 + r, 1 + m] * T[n, 1 + c, 1 + m]
            S[3 + i, j] = acc


@_jit
def _solve4(D, B, X):
    """X (4, m) = D^-1 B by Gaussian elimination with partial pivoting (D
    (4, 4) is overwritten)."""
    m = B.shape[1]
    for i in range(4):
        for j in range(m):
            X[i, j] = B[i, j]
    for k in range(4):
        p = k
        for i in range(k + 1, 4):
            if abs(D[i, k]) > abs(D[p, k]):
                p = i
        if p != k:
            for j in range(4):
                t = D[k, j]
                D[k, j] = D[p, j]
                D[p, j] = t
            for j in range(m):
                t = X[k, j]
                X[k, j] = X[p, j]
                X[p, j] = t
        for i in range(k + 1, 4):
            f = D[i, k] / D[k, k]
            for j in range(k + 1, 4):
                D[i, j] -= f * D[k, j]
            for j in range(m):
                X[i, j] -= f * X[k, j]
    for k in range(3, -1, -1):
        for j in range(m):
            acc = X[k, j]
            for i in range(k + 1, 4):
                acc -= D[k, i] * X[i, j]
            X[k, j] = acc / D[k, k]


@_jit
def factor_kernel(items, joint_of, T, dE, H, m_indptr, m_indices, m_data, Kb, Cb,
                  c_mass, c_damp, damped, lu):
    """The articulated factors into ``lu`` (module docstring): leaf to root,
    every element's 10 x 10 form in (xi_start, deps_e) from the articulated
    inertias of its mid and end node and its own mass coupling, its strain
    block eliminated into the start node's articulated inertia."""
    n_items = items[0]
    N = items[1]
    In = np.empty((N, 6, 6))
    Mb = np.empty((4, 4))
    Bx = np.empty((4, 3, 6))
    By = np.empty((4, 3, 6))
    M6 = np.empty((6, 6))
    for n in range(N):                       # the nodes' own mass blocks
        _twist_mass(m_indptr, m_indices, m_data, c_mass, H, n, n, Bx, By, Mb, In[n])
    P = np.zeros((3, 6, 10))                 # P_x: xi_x = P_x (xi_s, deps)
    R = np.empty((3, 6, 10))
    A = np.empty((10, 10))
    D = np.empty((4, 4))
    Dinv = np.empty((4, 4))
    Ad = np.empty((6, 6))
    S = np.empty((6, 4))
    Y = np.empty((6, 6))
    eye4 = np.eye(4)
    nd = np.empty(3, np.int64)
    for i in range(n_items - 1, -1, -1):
        o = 2 + 5 * i
        typ = items[o]
        if typ == 0:
            continue
        col = lu[:, i]
        if typ == 1:
            n = items[o + 1]
            p = items[o + 2]
            _adjoint(T, n, Ad)
            for a in range(6):
                for b in range(6):
                    col[_O_ADM + 6 * a + b] = Ad[a, b]
            # In[p] += Ad^T In[n] Ad
            for r in range(6):
                for b in range(6):
                    acc = 0.0
                    for a in range(6):
                        acc += In[n, r, a] * Ad[a, b]
                    Y[r, b] = acc
            for r in range(6):
                for b in range(6):
                    acc = 0.0
                    for a in range(6):
                        acc += Ad[a, r] * Y[a, b]
                    In[p, r, b] += acc
            continue
        e = items[o + 1]
        nd[0] = items[o + 2]
        nd[1] = items[o + 3]
        nd[2] = items[o + 4]
        s = nd[0]
        P[:] = 0.0
        for r in range(6):
            P[0, r, r] = 1.0
        for x in range(1, 3):
            n = nd[x]
            _adjoint(T, n, Ad)
            _joint_twists(T, dE, n, joint_of[n], S)
            off = _O_ADM if x == 1 else _O_ADT
            offs = _O_SM if x == 1 else _O_ST
            for a in range(6):
                for b in range(6):
                    P[x, a, b] = Ad[a, b]
                    col[off + 6 * a + b] = Ad[a, b]
                for j in range(4):
                    P[x, a, 6 + j] = S[a, j]
                    col[offs + 4 * a + j] = S[a, j]
        # R_x = sum_y Mfull[x, y] P_y: the articulated inertia of the mid
        # and end node on the diagonal (the start node's own mass is in
        # In[s]), the element's node-to-node mass blocks off it
        R[:] = 0.0
        for x in range(1, 3):
            n = nd[x]
            for r in range(6):
                for c2 in range(6):
                    w = In[n, r, c2]
                    for j in range(10):
                        R[x, r, j] += w * P[x, c2, j]
        for x in range(3):
            for y in range(x + 1, 3):
                if nd[y] == nd[x]:
                    continue
                _twist_mass(m_indptr, m_indices, m_data, c_mass, H, nd[x], nd[y], Bx, By,
                            Mb, M6)
                for r in range(6):
                    for c2 in range(6):
                        w = M6[r, c2]
                        if w != 0.0:
                            for j in range(10):
                                R[x, r, j] += w * P[y, c2, j]
                                R[y, c2, j] += w * P[x, r, j]
        # A = sum_x P_x^T R_x + the element block on the strains (P_s =
        # [I, 0]: R_s is the start node's rows)
        for r in range(10):
            for c2 in range(10):
                A[r, c2] = R[0, r, c2] if r < 6 else 0.0
        for x in range(1, 3):
            for m in range(6):
                for r in range(10):
                    w = P[x, m, r]
                    if w != 0.0:
                        for c2 in range(10):
                            A[r, c2] += w * R[x, m, c2]
        for a in range(4):
            for b in range(4):
                A[6 + a, 6 + b] += Kb[e, a, b]
                if damped:
                    A[6 + a, 6 + b] += c_damp * Cb[e, a, b]
                D[a, b] = A[6 + a, 6 + b]
        _solve4(D, eye4, Dinv)
        for a in range(4):
            for b in range(4):
                col[_O_DINV + 4 * a + b] = Dinv[a, b]
        for r in range(6):
            for j in range(4):
                col[_O_AES + 6 * j + r] = A[6 + j, r]
                acc = 0.0
                for m in range(4):
                    acc += A[r, 6 + m] * Dinv[m, j]
                col[_O_L + 4 * r + j] = acc
        # In[s] += A_ss - L A_es
        for r in range(6):
            for c2 in range(6):
                acc = A[r, c2]
                for j in range(4):
                    acc -= col[_O_L + 4 * r + j] * A[6 + j, c2]
                In[s, r, c2] += acc


@_jit
def solve_kernel(lu, piv, b, x):
    """x = A^-1 b (n_s,) from the articulated factors (lu, piv): the loads
    of the subtrees back to the roots, then the strain increments and node
    twists out to the tips."""
    n_items = piv[0]
    N = piv[1]
    z = np.zeros((N, 6))
    X = np.empty((N, 6))
    pe = np.empty(4)
    for i in range(n_items - 1, -1, -1):
        o = 2 + 5 * i
        typ = piv[o]
        if typ == 0:
            continue
        col = lu[:, i]
        if typ == 1:
            n = piv[o + 1]
            p = piv[o + 2]
            for r in range(6):
                acc = 0.0
                for a in range(6):
                    acc += col[_O_ADM + 6 * a + r] * z[n, a]
                z[p, r] += acc
            continue
        e = piv[o + 1]
        s = piv[o + 2]
        m = piv[o + 3]
        t = piv[o + 4]
        for j in range(4):
            acc = b[4 * e + j]
            for r in range(6):
                acc += col[_O_SM + 4 * r + j] * z[m, r] + col[_O_ST + 4 * r + j] * z[t, r]
            pe[j] = acc
            x[4 * e + j] = acc
        for r in range(6):
            acc = 0.0
            for a in range(6):
                acc += col[_O_ADM + 6 * a + r] * z[m, a] + col[_O_ADT + 6 * a + r] * z[t, a]
            for j in range(4):
                acc -= col[_O_L + 4 * r + j] * pe[j]
            z[s, r] += acc
    for i in range(n_items):
        o = 2 + 5 * i
        typ = piv[o]
        col = lu[:, i]
        if typ == 0:
            n = piv[o + 1]
            for r in range(6):
                X[n, r] = 0.0
            continue
        if typ == 1:
            n = piv[o + 1]
            p = piv[o + 2]
            for r in range(6):
                acc = 0.0
                for a in range(6):
                    acc += col[_O_ADM + 6 * r + a] * X[p, a]
                X[n, r] = acc
            continue
        e = piv[o + 1]
        s = piv[o + 2]
        m = piv[o + 3]
        t = piv[o + 4]
        for j in range(4):
            acc = x[4 * e + j]
            for r in range(6):
                acc -= col[_O_AES + 6 * j + r] * X[s, r]
            pe[j] = acc
        for j in range(4):
            acc = 0.0
            for l in range(4):
                acc += col[_O_DINV + 4 * j + l] * pe[l]
            x[4 * e + j] = acc
        for r in range(6):
            am = 0.0
            at = 0.0
            for a in range(6):
                am += col[_O_ADM + 6 * r + a] * X[s, a]
                at += col[_O_ADT + 6 * r + a] * X[s, a]
            for j in range(4):
                am += col[_O_SM + 4 * r + j] * x[4 * e + j]
                at += col[_O_ST + 4 * r + j] * x[4 * e + j]
            X[m, r] = am
            X[t, r] = at
