"""Compiled (numba) second-order kernels of the kinematics: the load
Hessian ``K_H = sum_n <f_n, d2 H_n / d eps^2>`` (docs/theory/beam.md Sec. 3,
"Load Hessian"; used in the load tangent of
docs/theory/equations-of-motion.md Sec. 3) and the generalized mass
``M_FF = J^T M J`` by composite-body recursion, with the CSR node-mass
product (docs/theory/equations-of-motion.md Sec. 1).

Part of the compiled kinematics (index: :mod:`._kernels`); the recursions
run over the tree of :mod:`._tree_kernels`.
"""

from __future__ import annotations

import numpy as np

from ._exp_kernels import _jit
from ._tree_kernels import _adjoint_loads


@_jit
def _w_columns(W):
    """W (K, 4, 4, 3) as Wt (K, 12, 4): Wt[l, 3a + b, j] = W[l, j, a, b], so
    that the pair products of the kernels below run over j in unit stride."""
    K = W.shape[0]
    Wt = np.empty((K, 12, 4))
    for l in range(K):
        for j in range(4):
            for a in range(4):
                for b in range(3):
                    Wt[l, 3 * a + b, j] = W[l, j, a, b]
    return Wt


@_jit
def _block_dot(P, Wt, l, out, r0, c0):
    """out[r0 + i, c0 + j] += sum_m P[i, m] Wt[l, m, j] (a 4 x 4 block), m
    ascending: sixteen independent sums held in registers (each sum in
    the order of a plain dot product, so the result is the same to the
    bit; one running sum per entry was bound by the add latency)."""
    c00 = 0.0
    c01 = 0.0
    c02 = 0.0
    c03 = 0.0
    c10 = 0.0
    c11 = 0.0
    c12 = 0.0
    c13 = 0.0
    c20 = 0.0
    c21 = 0.0
    c22 = 0.0
    c23 = 0.0
    c30 = 0.0
    c31 = 0.0
    c32 = 0.0
    c33 = 0.0
    for m in range(12):
        p0 = P[0, m]
        p1 = P[1, m]
        p2 = P[2, m]
        p3 = P[3, m]
        w0 = Wt[l, m, 0]
        w1 = Wt[l, m, 1]
        w2 = Wt[l, m, 2]
        w3 = Wt[l, m, 3]
        c00 += p0 * w0
        c01 += p0 * w1
        c02 += p0 * w2
        c03 += p0 * w3
        c10 += p1 * w0
        c11 += p1 * w1
        c12 += p1 * w2
        c13 += p1 * w3
        c20 += p2 * w0
        c21 += p2 * w1
        c22 += p2 * w2
        c23 += p2 * w3
        c30 += p3 * w0
        c31 += p3 * w1
        c32 += p3 * w2
        c33 += p3 * w3
    out[r0 + 0, c0 + 0] += c00
    out[r0 + 0, c0 + 1] += c01
    out[r0 + 0, c0 + 2] += c02
    out[r0 + 0, c0 + 3] += c03
    out[r0 + 1, c0 + 0] += c10
    out[r0 + 1, c0 + 1] += c11
    out[r0 + 1, c0 + 2] += c12
    out[r0 + 1, c0 + 3] += c13
    out[r0 + 2, c0 + 0] += c20
    out[r0 + 2, c0 + 1] += c21
    out[r0 + 2, c0 + 2] += c22
    out[r0 + 2, c0 + 3] += c23
    out[r0 + 3, c0 + 0] += c30
    out[r0 + 3, c0 + 1] += c31
    out[r0 + 3, c0 + 2] += c32
    out[r0 + 3, c0 + 3] += c33


@_jit
def _zero_lower(A):
    """Zero the block-lower part of A (rows of element e: columns of the
    elements 0..e, its own 4 x 4 block included): all the pair kernels
    below accumulate into before :func:`_mirror_lower`."""
    n = A.shape[0]
    for r in range(n):
        for c in range(4 * (r // 4) + 4):
            A[r, c] = 0.0


@_jit
def _mirror_lower(A):
    """Copy the strictly block-lower part of A (below the 4 x 4 diagonal
    element blocks) to the upper part, in place.

    The pair sums of hessian_kernel and mass_matrix_kernel accumulate each
    pair of related elements once, into the block (downstream element,
    upstream element): element numbers grow from the root to the tip and
    from a parent member to its children (Model.index), so that block is
    below the diagonal.  Tiled, so that the transposed writes stay in
    cache (a column-wise write per entry was the largest cost of both
    kernels at 200+ elements)."""
    n = A.shape[0]
    B = 32
    for r0 in range(0, n, B):
        r1 = min(r0 + B, n)
        for c0 in range(0, r1, B):
            for r in range(r0, r1):
                c1 = min(c0 + B, 4 * (r // 4))
                for c in range(c0, c1):
                    A[c, r] = A[r, c]


@_jit
def _add_pair(C, out, r0, c0):
    """out block (r0, c0) += C (4 x 4) when r0 > c0, else its transpose
    into block (c0, r0) (both when equal): keeps every pair sum in the
    block-lower part whatever the element numbering (Model.index never
    gives r0 <= c0 for a pair; the branch costs nothing)."""
    for i in range(4):
        for j in range(4):
            if r0 >= c0:
                out[r0 + i, c0 + j] += C[i, j]
            if r0 <= c0:
                out[c0 + j, r0 + i] += C[i, j]
            C[i, j] = 0.0


@_jit
def hessian_kernel(order, parent, joint_node, joint_start, emap, anc_ptr, anc_joints,
                   T, G, dE, d2E, H, W, f, Y, Kh):
    """K_H[i, j] = sum_n <f_n, d2 H_n / d eps_i d eps_j> (n_s, n_s).

    Pairs of joints l strictly upstream of k (anc_joints[anc_ptr[k]:...]):
    <P_ki, W_lj> with P_ki = G_start(k)^T dE_ki^T Y_node(k), summed over
    the element's two joints k = e, n_e + e (same start node, same l),
    written once into the block (k's element, l's element) and mirrored at
    the end; the same joint: <Y_node(k), d2E_kij H_start(k)>."""
    _adjoint_loads(order, parent, T, f, Y)
    _zero_lower(Kh)
    K = joint_node.shape[0]
    Wt = _w_columns(W)
    A = np.zeros((4, 3))
    P = np.zeros((4, 12))
    C = np.zeros((4, 4))          # only for the same-element case
    Q = np.zeros((4, 4))
    ne = K // 2
    Psum = np.empty((ne, 4, 12))
    for k in range(K):
        n = joint_node[k]
        st = joint_start[k]
        e = emap[k]
        for i in range(4):
            # A = dE_ki^T Y_n; P_ki = G_st^T A
            for a in range(4):
                for b in range(3):
                    acc = 0.0
                    for c in range(4):
                        acc += dE[k, i, c, a] * Y[n, c, b]
                    A[a, b] = acc
            for a in range(4):
                for b in range(3):
                    acc = 0.0
                    for c in range(4):
                        acc += G[st, c, a] * A[c, b]
                    P[i, 3 * a + b] = acc
        r0 = 4 * e
        # an element's end joint (k = e) and mid joint (k = n_e + e) hang off
        # the same start node: the same upstream joints l, so their pair
        # terms go through the sum of the two P (one pass over the block)
        for i in range(4):
            for m in range(12):
                if k < ne:
                    Psum[e, i, m] = P[i, m]
                else:
                    Psum[e, i, m] += P[i, m]
        # <Y_n, d2E_kij H_st> = <d2E_kij, Q>, Q = Y_n H_st^T (4 x 4); column 0
        # of every d2E_kij is zero (E's first column is constant), and
        # d2E_kij = d2E_kji: the lower triangle, mirrored
        for a in range(4):
            for c in range(1, 4):
                acc = 0.0
                for b in range(3):
                    acc += Y[n, a, b] * H[st, c, b]
                Q[a, c] = acc
        for i in range(4):
            for j in range(i + 1):
                acc = 0.0
                for a in range(4):
                    for c in range(1, 4):
                        acc += d2E[k, i, j, a, c] * Q[a, c]
                Kh[r0 + i, r0 + j] += acc
                if j < i:
                    Kh[r0 + j, r0 + i] += acc
    for e in range(ne):
        r0 = 4 * e
        Pe = Psum[e]
        for q in range(anc_ptr[e], anc_ptr[e + 1]):
            l = anc_joints[q]
            c0 = 4 * emap[l]
            if c0 < r0:
                _block_dot(Pe, Wt, l, Kh, r0, c0)
            else:
                _block_dot(Pe, Wt, l, C, 0, 0)
                _add_pair(C, Kh, r0, c0)
    _mirror_lower(Kh)


@_jit
def csr_matmul(indptr, indices, data, X, out):
    """out = A X for a CSR matrix A (indptr, indices, data) and a dense
    X (n, m): the node mass product M4 H'' without scipy's per-call cost."""
    m = X.shape[1]
    if m == 3:
        # the node-load case (columns x, y, z): sums in registers, not in
        # out (a store per product was two thirds of the time)
        for i in range(indptr.shape[0] - 1):
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            for q in range(indptr[i], indptr[i + 1]):
                a = data[q]
                col = indices[q]
                s0 += a * X[col, 0]
                s1 += a * X[col, 1]
                s2 += a * X[col, 2]
            out[i, 0] = s0
            out[i, 1] = s1
            out[i, 2] = s2
        return
    for i in range(indptr.shape[0] - 1):
        for c in range(m):
            out[i, c] = 0.0
        for q in range(indptr[i], indptr[i + 1]):
            a = data[q]
            col = indices[q]
            for c in range(m):
                out[i, c] += a * X[col, c]


@_jit
def _mass_G(indptr, indices, data, G, n, only, out):
    """out (4, 4) = sum_m M_nm G_m over the node blocks of row n of the CSR
    mass M4 (only == -1: all m; else only m == only)."""
    for a in range(4):
        for b in range(4):
            out[a, b] = 0.0
        for q in range(indptr[4 * n + a], indptr[4 * n + a + 1]):
            col = indices[q]
            m = col // 4
            if only >= 0 and m != only:
                continue
            c = col - 4 * m
            for b in range(4):
                out[a, b] += data[q] * G[m, c, b]


@_jit
def mass_matrix_kernel(order, parent, joint_node, joint_start, emap, anc_ptr, anc_joints,
                       indptr, indices, data, G, W, Csub, MFF):
    """M_FF = J^T M J (n_s, n_s) by composite-body recursion, O(pairs of
    related joints) instead of the dense (12N x n_s)^T (12N x n_s) product.

    With J_n[:, (k, i)] = G_n W_ki for n in sub(k) (the nodes at or
    downstream of joint k) and M_nm non-zero only for nodes of one element,
    M_FF[(k,i), (l,j)] = <W_ki, C(k, l) W_lj>, C(k, l) = sum_{n in sub(k),
    m in sub(l)} G_n^T M_nm G_m:
      l strictly upstream of k:  C = Csub_k = sum_{n in sub(k)} G_n^T A_n,
                                 A_n = sum_m M_nm G_m (all neighbours of n
                                 are in sub(l));
      l = k:                     Csub_k - G_k^T sum_{m in e(k) not in sub(k)} M_km G_m;
      k, l the end and mid joints of one element (siblings):
                                 G_k^T M_kl G_l;
    and zero for unrelated joints.  The pairs (k, l upstream) go through
    V_ki = Csub_k^T W_ki summed over an element's end and mid joints (one
    start node: the same l), one pass per pair of elements."""
    A = np.zeros((4, 4))
    B = np.zeros((4, 4))
    for q in range(order.shape[0]):
        n = order[q]
        _mass_G(indptr, indices, data, G, n, -1, A)
        for a in range(4):
            for b in range(4):
                acc = 0.0
                for c in range(4):
                    acc += G[n, c, a] * A[c, b]
                Csub[n, a, b] = acc
    for q in range(order.shape[0] - 1, -1, -1):
        n = order[q]
        p = parent[n]
        if p != n:
            for a in range(4):
                for b in range(4):
                    Csub[p, a, b] += Csub[n, a, b]
    _zero_lower(MFF)
    K = joint_node.shape[0]
    ne = K // 2
    # V_ki summed over the element's end and mid joints (k = e, n_e + e:
    # the same start node, so the same upstream joints l)
    Vsum = np.empty((ne, 4, 12))
    Cp = np.zeros((4, 4))
    Wt = _w_columns(W)
    Ckk = np.zeros((4, 4))
    Cks = np.zeros((4, 4))
    for k in range(K):
        nk = joint_node[k]
        e = emap[k]
        # V_ki = Csub_k^T W_ki, so that <W_ki, Csub_k W_lj> = <V_ki, W_lj>
        for i in range(4):
            for a in range(4):
                for c in range(3):
                    acc = 0.0
                    for b in range(4):
                        acc += Csub[nk, b, a] * W[k, i, b, c]
                    acc_v = acc
                    if k < ne:
                        Vsum[e, i, 3 * a + c] = acc_v
                    else:
                        Vsum[e, i, 3 * a + c] += acc_v
        # the same joint: Csub_k minus the element neighbours outside sub(k)
        # (its start node and its sibling joint's node), and the sibling pair
        st = joint_start[k]
        sib = k + ne if k < ne else k - ne
        ns = joint_node[sib]
        _mass_G(indptr, indices, data, G, nk, st, A)
        _mass_G(indptr, indices, data, G, nk, ns, B)
        for a in range(4):
            for b in range(4):
                acc_out = 0.0
                acc_sib = 0.0
                for c in range(4):
                    acc_out += G[nk, c, a] * (A[c, b] + B[c, b])
                    acc_sib += G[nk, c, a] * B[c, b]
                Ckk[a, b] = Csub[nk, a, b] - acc_out    # C(k, k)
                Cks[a, b] = acc_sib                     # C(k, sib)
        for i in range(4):
            for j in range(4):
                acc = 0.0
                accs = 0.0
                for a in range(4):
                    for c in range(3):
                        m1 = 0.0
                        m2 = 0.0
                        for b in range(4):
                            m1 += Ckk[a, b] * W[k, j, b, c]
                            m2 += Cks[a, b] * W[sib, j, b, c]
                        acc += W[k, i, a, c] * m1
                        accs += W[k, i, a, c] * m2
                MFF[4 * e + i, 4 * e + j] += acc + accs
    for e in range(ne):
        Ve = Vsum[e]
        for qq in range(anc_ptr[e], anc_ptr[e + 1]):
            l = anc_joints[qq]
            el = emap[l]
            # the block-lower part only, mirrored at the end (_mirror_lower)
            if el < e:
                _block_dot(Ve, Wt, l, MFF, 4 * e, 4 * el)
            else:
                _block_dot(Ve, Wt, l, Cp, 0, 0)
                _add_pair(Cp, MFF, 4 * e, 4 * el)
    _mirror_lower(MFF)
