"""Compiled (numba) tree recursions of the kinematics: node positions and
frames over the node tree (docs/theory/beam.md Sec. 2, "trees") and the
Jacobian ``J_he``, its directional derivatives and the adjoint ``J^T y``
(docs/theory/beam.md Sec. 3).

Part of the compiled kinematics (index: :mod:`._kernels`).  Nodes are
visited in a parent-before-child order ``order``; every node has a
transfer ``T_n`` (``H_n = T_n H_p(n)``): the exponential of the joint it
ends (an element's end or mid node, :mod:`._exp_kernels`) or a constant
kink / identity.  Derivatives of H along strain directions are then O(N)
recursions, and the adjoint ``J^T y`` the reverse recursion
``Y_p += T_n^T Y_n``.
"""

from __future__ import annotations

import numpy as np

from ._exp_kernels import _jit


@_jit
def tree_topology(parent, joint_of, rows):
    """Topology of the node tree (parent[n] == n for a root), in one pass:

    * ``order``: breadth first from the roots (in node order), the
      children of a node in node order: parents before children (shorter
      than N when the parent links hold a cycle);
    * ``group_root``: the root of every node's tree;
    * the joints at or upstream of each node as CSR (``ptr``, ``idx``;
      ascending joint numbers): row n = row p(n) plus n's own joint;
    * the rows ``rows`` of that relation (the joints' start nodes: the
      joints strictly upstream of each joint), as a second CSR.

    O(N + the row lengths) instead of a dense N x 2 n_e matrix filled row
    by row from Python."""
    N = parent.shape[0]
    # children grouped by parent, in node order (counting sort)
    nkids = np.zeros(N + 1, np.int64)
    for n in range(N):
        if parent[n] != n:
            nkids[parent[n] + 1] += 1
    for n in range(N):
        nkids[n + 1] += nkids[n]
    kids = np.empty(nkids[N], np.int64)
    fill = nkids[:N].copy()
    for n in range(N):
        p = parent[n]
        if p != n:
            kids[fill[p]] = n
            fill[p] += 1
    order = np.empty(N, np.int64)
    root = np.arange(N)
    m = 0
    for n in range(N):
        if parent[n] == n:
            order[m] = n
            m += 1
    q = 0
    while q < m:
        n = order[q]
        for t in range(nkids[n], nkids[n + 1]):
            c = kids[t]
            if m < N:
                order[m] = c
                m += 1
                root[c] = root[n]
        q += 1
    order = order[:m]
    cnt = np.zeros(N, np.int64)
    for q in range(m):
        n = order[q]
        p = parent[n]
        c = cnt[p] if p != n else 0
        cnt[n] = c + (1 if joint_of[n] >= 0 else 0)
    ptr = np.zeros(N + 1, np.int64)
    for n in range(N):
        ptr[n + 1] = ptr[n] + cnt[n]
    idx = np.empty(ptr[N], np.int64)
    for q in range(m):
        n = order[q]
        p = parent[n]
        o = ptr[n]
        k = joint_of[n]
        placed = k < 0
        if p != n:
            for t in range(ptr[p], ptr[p + 1]):
                j = idx[t]
                if not placed and k < j:
                    idx[o] = k
                    o += 1
                    placed = True
                idx[o] = j
                o += 1
        if not placed:
            idx[o] = k
    R = rows.shape[0]
    rptr = np.zeros(R + 1, np.int64)
    for r in range(R):
        rptr[r + 1] = rptr[r] + cnt[rows[r]]
    ridx = np.empty(rptr[R], np.int64)
    for r in range(R):
        n = rows[r]
        o = rptr[r]
        for t in range(ptr[n], ptr[n + 1]):
            ridx[o] = idx[t]
            o += 1
    return order, root, ptr, idx, rptr, ridx


@_jit
def _transfer(T, n, X, p, out, m):
    """out[m] = T_n X[p] (4, 3) for a transfer of the form [[1, t^T], [0,
    R]]: row 0 is X_p[0] + t^T X_p[1:], rows 1-3 are R X_p[1:] (the sums
    of the full 4x4 product less its exact-zero terms)."""
    for b in range(3):
        x0 = X[p, 0, b]
        x1 = X[p, 1, b]
        x2 = X[p, 2, b]
        x3 = X[p, 3, b]
        out[m, 0, b] = x0 + T[n, 0, 1] * x1 + T[n, 0, 2] * x2 + T[n, 0, 3] * x3
        for a in range(1, 4):
            out[m, a, b] = T[n, a, 1] * x1 + T[n, a, 2] * x2 + T[n, a, 3] * x3


@_jit
def tree_kernel(order, parent, joint_of, Tstat, H_clamp, E, T, G, H):
    """Transfers T_n, cumulative G_n (H_n = G_n H_root; not formed when G
    is empty, as in the Newton loop, which never reads it) and H_n = T_n
    H_p, parents before children.  Every transfer has the form [[1, t^T],
    [0, R]] (an element exponential or a kink blockdiag(1, C)), so the
    products skip its constant first column (the same sums: the skipped
    terms are exact zeros)."""
    with_g = G.shape[0] > 0
    for q in range(order.shape[0]):
        n = order[q]
        k = joint_of[n]
        if k >= 0:
            T[n] = E[k]
        else:
            T[n] = Tstat[n]
        p = parent[n]
        if p == n:
            if with_g:
                G[n] = T[n]
            H[n] = H_clamp[n]
            continue
        if with_g:
            for a in range(4):
                for b in range(4):
                    acc = 0.0
                    for c in range(4):
                        acc += T[n, a, c] * G[p, c, b]
                    G[n, a, b] = acc
        _transfer(T, n, H, p, H, n)
        
@_jit
def forward_kernel(order, parent, joint_of, joint_start, emap, T, dE, H, v, dEv, d2Ev, Hd,
                   out):
    """Directional derivatives of H in one pass over the tree.  With Hd
    empty, out = H' = J v (first derivative, from dE, or from dEv when
    given: v is then the direction dEv was evaluated along).  With Hd (N,
    4, 3) given, out = the second directional derivative J' u along the
    rate u used for dEv / d2Ev (Hd = J u): out_n = T_n out_p + d2Ev_k H_s +
    2 dEv_k Hd_s; plus J v when v (n, 4) is non-empty (the node
    accelerations J qdd + J' u of the residual, one pass instead of two:
    the recursion is linear in its joint terms)."""
    second = Hd.shape[0] > 0
    along = (not second) and dEv.shape[0] > 0
    with_v = v.shape[0] > 0 and not along
    D = np.zeros((4, 4))
    for q in range(order.shape[0]):
        n = order[q]
        p = parent[n]
        if p == n:
            for a in range(4):
                for b in range(3):
                    out[n, a, b] = 0.0
            continue
        _transfer(T, n, out, p, out, n)
        k = joint_of[n]
        if k < 0:
            continue
        st = joint_start[k]
        e = emap[k]
        # D = dE_k[v] (dE has a zero first column, and eps_x moves row 0
        # only: the exact-zero terms are skipped)
        if along:
            for a in range(4):
                for c in range(1, 4):
                    D[a, c] = dEv[k, a, c]
        elif with_v:
            for c in range(1, 4):
                D[0, c] = (v[e, 0] * dE[k, 0, 0, c] + v[e, 1] * dE[k, 1, 0, c]
                           + v[e, 2] * dE[k, 2, 0, c] + v[e, 3] * dE[k, 3, 0, c])
            for a in range(1, 4):
                for c in range(1, 4):
                    D[a, c] = (v[e, 1] * dE[k, 1, a, c] + v[e, 2] * dE[k, 2, a, c]
                               + v[e, 3] * dE[k, 3, a, c])
        for a in range(4):
            for b in range(3):
                acc = 0.0
                if second:
                    for c in range(1, 4):
                        acc += d2Ev[k, a, c] * H[st, c, b] + 2.0 * dEv[k, a, c] * Hd[st, c, b]
                if along or with_v:
                    for c in range(1, 4):
                        acc += D[a, c] * H[st, c, b]
                out[n, a, b] += acc


@_jit
def _adjoint_loads(order, parent, T, y, Y):
    """Y_n = y_n + sum_children T_c^T Y_c (the load of the subtree at n,
    conjugate to dH_n), children before parents."""
    Y[:] = y
    for q in range(order.shape[0] - 1, -1, -1):
        n = order[q]
        p = parent[n]
        if p == n:
            continue
        # T_n^T of a transfer [[1, t^T], [0, R]] (tree_kernel): its first
        # row is (1, 0, 0, 0)
        for b in range(3):
            Y[p, 0, b] += Y[n, 0, b]
            for a in range(1, 4):
                Y[p, a, b] += (T[n, 0, a] * Y[n, 0, b] + T[n, 1, a] * Y[n, 1, b]
                               + T[n, 2, a] * Y[n, 2, b] + T[n, 3, a] * Y[n, 3, b])


@_jit
def adjoint_kernel(order, parent, joint_node, joint_start, emap, T, dE, H, y, Y, r):
    """r = J^T y (n_e*4,): r[e, j] = sum_{k of e} <Y_node(k), dE_kj H_start(k)>."""
    _adjoint_loads(order, parent, T, y, Y)
    r[:] = 0.0
    Q = np.empty((4, 4))
    for k in range(joint_node.shape[0]):
        n = joint_node[k]
        st = joint_start[k]
        e = emap[k]
        # <Y_n, dE_kj H_s> = <dE_kj, Y_n H_s^T>: the 4x4 product once per
        # joint instead of once per strain component
        # (dE has a zero first column and eps_x moves row 0 only: the
        # exact-zero terms are skipped)
        for a in range(4):
            for c in range(1, 4):
                Q[a, c] = Y[n, a, 0] * H[st, c, 0] + Y[n, a, 1] * H[st, c, 1] + \
                    Y[n, a, 2] * H[st, c, 2]
        r[4 * e] += dE[k, 0, 0, 1] * Q[0, 1] + dE[k, 0, 0, 2] * Q[0, 2] + \
            dE[k, 0, 0, 3] * Q[0, 3]
        for j in range(1, 4):
            acc = 0.0
            for a in range(4):
                for c in range(1, 4):
                    acc += dE[k, j, a, c] * Q[a, c]
            r[4 * e + j] += acc


@_jit
def w_kernel(joint_node, joint_start, G, dE, H, Ginv, W):
    """Ginv_k = G_k^-1 (G = [[1, t^T], [0, R]], R orthogonal) and
    W[k, j] = G_k^-1 dE_kj H_start(k) (4, 3)."""
    M = np.zeros((4, 3))
    for k in range(joint_node.shape[0]):
        n = joint_node[k]
        st = joint_start[k]
        for a in range(4):
            for b in range(4):
                Ginv[k, a, b] = 0.0
        Ginv[k, 0, 0] = 1.0
        for a in range(3):
            for b in range(3):
                Ginv[k, 1 + a, 1 + b] = G[n, 1 + b, 1 + a]
        for b in range(3):
            acc = 0.0
            for a in range(3):
                acc += G[n, 0, 1 + a] * G[n, 1 + b, 1 + a]
            Ginv[k, 0, 1 + b] = -acc
        for j in range(4):
            for a in range(4):
                for b in range(3):
                    acc = 0.0
                    for c in range(4):
                        acc += dE[k, j, a, c] * H[st, c, b]
                    M[a, b] = acc
            for a in range(4):
                for b in range(3):
                    acc = 0.0
                    for c in range(4):
                        acc += Ginv[k, a, c] * M[c, b]
                    W[k, j, a, b] = acc


@_jit
def jacobian_kernel(node_ptr, node_joints, emap, G, W, nodes, J):
    """J[r, a, c, 4e+j] = sum over joints k at or upstream of node n =
    nodes[r] (node_joints[node_ptr[n]:node_ptr[n+1]]) of (G_n W_kj)[a, c]:
    the Jacobian rows (len(nodes), 4, 3, n_s) of the nodes asked for (all
    nodes for KinState.J, a few loaded ones for the load stiffness)."""
    J[:] = 0.0
    for r in range(nodes.shape[0]):
        n = nodes[r]
        for q in range(node_ptr[n], node_ptr[n + 1]):
            k = node_joints[q]
            e = emap[k]
            for j in range(4):
                col = 4 * e + j
                for a in range(4):
                    for c in range(3):
                        acc = 0.0
                        for b in range(4):
                            acc += G[n, a, b] * W[k, j, b, c]
                        J[r, a, c, col] += acc
