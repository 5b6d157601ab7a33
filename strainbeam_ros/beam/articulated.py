"""Articulated (composite-body) factorization and solve of the iteration
matrix of an unconstrained structural model (docs/theory/time-integration.md
Sec. 5): O(n) work and storage instead of the dense O(n^3) factorization
and O(n^2) triangular solves.

The matrix solved is

    A = c_M J^T M J + blockdiag(K_e + c_C C_e),

(``J = J_he``, M the node mass ``BeamSystem.M4`` acting on H, K_e and C_e
the element stiffness and damping blocks; in the transient c_M = beta',
c_C = gamma').  A strain increment of element e moves its mid and end
node by the exponential derivative ``dE H_start`` and everything
downstream rigidly, so the node variations ``X_n = dH_n`` (12 numbers,
the 4 x 3 rows of H) obey the tree recursion

    X_n = (T_n (x) I_3) X_p(n) + [n ends a joint of e] S_n deps_e,
    S_n[3a + c, j] = (dE_kj H_start)[a, c],

and ``dq^T A dq`` is a sum of element-local quadratic forms in the X's
(the element mass couples only the start, mid and end node of one
element) plus the element blocks.  Eliminating each element's four
strain increments leaf to root (a 4 x 4 Schur complement) leaves a 12 x
12 articulated inertia per node; the solve is one pass back (the load of
each subtree) and one pass out (the strain increments and the node
variations).  Loads that turn with the nodes, the load Hessian and the
body-motion tangent do not enter: where they matter the stepper keeps the
dense matrix (beam/transient.py, ``Transient._tangent``), elsewhere they
only slow the modified-Newton contraction a little (the residual, hence
the converged state, is unchanged to the tolerance).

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
#: floats per item: Dinv (16), A_es (48), L (48), S_mid (48), S_end (48),
#: E_mid (16), E_end (16)
STRIDE = 240
_O_DINV, _O_AES, _O_L, _O_SM, _O_ST, _O_EM, _O_ET = 0, 16, 64, 112, 160, 208, 224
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
def _add_kron_left(c, Mb, P, R):
    """R (12, 16) += c (Mb (x) I_3) P, P (12, 16)."""
    for a in range(4):
        for b in range(4):
            w = c * Mb[a, b]
            if w != 0.0:
                for cc in range(3):
                    for j in range(16):
                        R[3 * a + cc, j] += w * P[3 * b + cc, j]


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
    every element's 16 x 16 form in (X_start, deps_e) from the articulated
    inertias of its mid and end node and its own mass coupling, its strain
    block eliminated into the start node's articulated inertia."""
    n_items = items[0]
    N = items[1]
    In = np.zeros((N, 12, 12))
    Mb = np.empty((4, 4))
    for n in range(N):                       # the nodes' own mass blocks
        _mass_block(m_indptr, m_indices, m_data, n, n, Mb)
        for a in range(4):
            for b in range(4):
                for cc in range(3):
                    In[n, 3 * a + cc, 3 * b + cc] = c_mass * Mb[a, b]
    P = np.zeros((3, 12, 16))                # P_x: X_x = P_x (X_s, deps)
    R = np.empty((3, 12, 16))
    A = np.empty((16, 16))
    D = np.empty((4, 4))
    Dinv = np.empty((4, 4))
    eye4 = np.eye(4)
    nd = np.empty(3, np.int64)
    for i in range(n_items - 1, -1, -1):
        o = 2 + 5 * i
        typ = items[o]
        if typ == 0:
            continue
        if typ == 1:
            n = items[o + 1]
            p = items[o + 2]
            col = lu[:, i]
            for a in range(4):
                for b in range(4):
                    col[_O_EM + 4 * a + b] = T[n, a, b]
            # In[p] += (T (x) I)^T In[n] (T (x) I)
            Y = np.zeros((12, 12))           # In[n] (T (x) I)
            for r in range(12):
                for b in range(4):
                    for cc in range(3):
                        acc = 0.0
                        for a in range(4):
                            acc += In[n, r, 3 * a + cc] * T[n, a, b]
                        Y[r, 3 * b + cc] = acc
            for b in range(4):
                for cc in range(3):
                    for c2 in range(12):
                        acc = 0.0
                        for a in range(4):
                            acc += T[n, a, b] * Y[3 * a + cc, c2]
                        In[p, 3 * b + cc, c2] += acc
            continue
        e = items[o + 1]
        nd[0] = items[o + 2]
        nd[1] = items[o + 3]
        nd[2] = items[o + 4]
        s = nd[0]
        P[:] = 0.0
        for r in range(12):
            P[0, r, r] = 1.0
        for x in range(1, 3):
            n = nd[x]
            k = joint_of[n]
            for a in range(4):
                for b in range(4):
                    for cc in range(3):
                        P[x, 3 * a + cc, 3 * b + cc] = T[n, a, b]
            for j in range(4):
                for a in range(4):
                    for cc in range(3):
                        acc = 0.0
                        for b in range(4):
                            acc += dE[k, j, a, b] * H[s, b, cc]
                        P[x, 3 * a + cc, 12 + j] = acc
        # R_x = sum_y Mfull[x, y] P_y: the articulated inertia of the mid
        # and end node on the diagonal (the start node's own mass is in
        # In[s]), the element's node-to-node mass blocks off it
        R[:] = 0.0
        for x in range(3):
            if x > 0:
                n = nd[x]
                for r in range(12):
                    for j in range(16):
                        acc = 0.0
                        for c2 in range(12):
                            acc += In[n, r, c2] * P[x, c2, j]
                        R[x, r, j] = acc
            for y in range(3):
                if y != x and nd[y] != nd[x]:
                    _mass_block(m_indptr, m_indices, m_data, nd[x], nd[y], Mb)
                    _add_kron_left(c_mass, Mb, P[y], R[x])
        # A = sum_x P_x^T R_x + the element block on the strains
        for r in range(16):
            for c2 in range(16):
                acc = 0.0
                for x in range(3):
                    for m in range(12):
                        acc += P[x, m, r] * R[x, m, c2]
                A[r, c2] = acc
        for a in range(4):
            for b in range(4):
                A[12 + a, 12 + b] += Kb[e, a, b]
                if damped:
                    A[12 + a, 12 + b] += c_damp * Cb[e, a, b]
                D[a, b] = A[12 + a, 12 + b]
        _solve4(D, eye4, Dinv)
        col = lu[:, i]
        for a in range(4):
            for b in range(4):
                col[_O_DINV + 4 * a + b] = Dinv[a, b]
                col[_O_EM + 4 * a + b] = T[nd[1], a, b]
                col[_O_ET + 4 * a + b] = T[nd[2], a, b]
        for r in range(12):
            for j in range(4):
                col[_O_AES + 12 * j + r] = A[12 + j, r]
                col[_O_SM + 4 * r + j] = P[1, r, 12 + j]
                col[_O_ST + 4 * r + j] = P[2, r, 12 + j]
                acc = 0.0
                for m in range(4):
                    acc += A[r, 12 + m] * Dinv[m, j]
                col[_O_L + 4 * r + j] = acc
        # In[s] += A_ss - L A_es
        for r in range(12):
            for c2 in range(12):
                acc = A[r, c2]
                for j in range(4):
                    acc -= col[_O_L + 4 * r + j] * A[12 + j, c2]
                In[s, r, c2] += acc


@_jit
def solve_kernel(lu, piv, b, x):
    """x = A^-1 b (n_s,) from the articulated factors (lu, piv): the loads
    of the subtrees back to the roots, then the strain increments and node
    variations out to the tips."""
    n_items = piv[0]
    N = piv[1]
    z = np.zeros((N, 12))
    X = np.empty((N, 12))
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
            for bb in range(4):
                for cc in range(3):
                    acc = 0.0
                    for a in range(4):
                        acc += col[_O_EM + 4 * a + bb] * z[n, 3 * a + cc]
                    z[p, 3 * bb + cc] += acc
            continue
        e = piv[o + 1]
        s = piv[o + 2]
        m = piv[o + 3]
        t = piv[o + 4]
        for j in range(4):
            acc = b[4 * e + j]
            for r in range(12):
                acc += col[_O_SM + 4 * r + j] * z[m, r] + col[_O_ST + 4 * r + j] * z[t, r]
            pe[j] = acc
            x[4 * e + j] = acc
        for bb in range(4):
            for cc in range(3):
                acc = 0.0
                for a in range(4):
                    acc += (col[_O_EM + 4 * a + bb] * z[m, 3 * a + cc]
                            + col[_O_ET + 4 * a + bb] * z[t, 3 * a + cc])
                r = 3 * bb + cc
                for j in range(4):
                    acc -= col[_O_L + 4 * r + j] * pe[j]
                z[s, r] += acc
    for i in range(n_items):
        o = 2 + 5 * i
        typ = piv[o]
        col = lu[:, i]
        if typ == 0:
            n = piv[o + 1]
            for r in range(12):
                X[n, r] = 0.0
            continue
        if typ == 1:
            n = piv[o + 1]
            p = piv[o + 2]
            for a in range(4):
                for cc in range(3):
                    acc = 0.0
                    for bb in range(4):
                        acc += col[_O_EM + 4 * a + bb] * X[p, 3 * bb + cc]
                    X[n, 3 * a + cc] = acc
            continue
        e = piv[o + 1]
        s = piv[o + 2]
        m = piv[o + 3]
        t = piv[o + 4]
        for j in range(4):
            acc = x[4 * e + j]
            for r in range(12):
                acc -= col[_O_AES + 12 * j + r] * X[s, r]
            pe[j] = acc
        for j in range(4):
            acc = 0.0
            for l in range(4):
                acc += col[_O_DINV + 4 * j + l] * pe[l]
            x[4 * e + j] = acc
        for a in range(4):
            for cc in range(3):
                r = 3 * a + cc
                am = 0.0
                at = 0.0
                for bb in range(4):
                    am += col[_O_EM + 4 * a + bb] * X[s, 3 * bb + cc]
                    at += col[_O_ET + 4 * a + bb] * X[s, 3 * bb + cc]
                for j in range(4):
                    am += col[_O_SM + 4 * r + j] * x[4 * e + j]
                    at += col[_O_ST + 4 * r + j] * x[4 * e + j]
                X[m, r] = am
                X[t, r] = at
