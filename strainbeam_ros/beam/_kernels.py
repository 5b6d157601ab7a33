"""Compiled (numba) kernels of the kinematics (docs/theory/beam.md Secs. 2-3).

The only implementation of the element exponentials and of the tree
recursions behind :mod:`.kinematics`; that module holds the topology and
the Python API, this one the loops.  Scalar loops over elements and nodes
compiled once (``cache=True``: the machine code is kept on disk, next to
this file or in ``NUMBA_CACHE_DIR``), so the per-call cost is the call
itself (about a microsecond per array argument) instead of the 25-40 numpy
calls per residual evaluation of the earlier vectorized code.

Notation as in :mod:`.kinematics`: ``theta = s k``, ``x = |theta|^2``,
``W = s Omega = -[theta]x``, ``T = theta theta^T``, and the series
``f_n(x) = sum_k (-x)^k / (2k+n)!`` (``f_0 = cos phi``, ``f_1 = sin phi /
phi``, ...).  In the 4-row form ``E = [[1, t^T], [0, R]]`` with

    R = F_0(theta),   t = (1 + eps_x) s P(theta)[0],
    F_o(theta) = f_o I + f_{o+1} W + f_{o+2} T,   P = F_1,

and every strain derivative follows from the derivatives of ``F_o`` in
theta (``dx/dtheta_j = 2 theta_j``, ``f_n' = (n f_{n+2} - f_{n+1}) / 2``).

Tree: nodes are visited in a parent-before-child order ``order``; every
node has a transfer ``T_n`` (``H_n = T_n H_p(n)``): the exponential of the
joint it ends (an element's end or mid node) or a constant kink / identity.
Derivatives of H along strain directions are then O(N) recursions, and the
adjoint ``J^T y`` the reverse recursion ``Y_p += T_n^T Y_n``.
"""

from __future__ import annotations

import math

import numpy as np

try:
    import numba as _nb
except ImportError as exc:  # pragma: no cover - exercised only without numba
    raise ImportError(
        "strainbeam_ros needs numba for its compiled kinematics kernels: install it with "
        "'pip install numba' (or 'pip install -r requirements.txt'; on a ROS 2 install: "
        "rosdep install --from-paths . (python3-numba) or 'sudo apt install python3-numba')"
    ) from exc

_jit = _nb.njit(cache=True, nogil=True, fastmath=False)

_NSER = 8
_XSER = 0.25     # series below (phi < 0.5): truncation < 0.25^8 / 16! ~ 1e-18
_SER = np.array([[(-1.0) ** k / math.factorial(2 * k + n) for n in range(8)]
                 for k in range(_NSER)])                      # (k, n)
_INVF = np.array([1.0 / math.factorial(n) for n in range(8)])


@_jit
def _f_values(x, f, f1, f2, nf):
    """f_0..f_{nf-1}(x) into f; their x-derivatives f1 (n < nf-2) and f2
    (n < nf-4).  Series below _XSER, sin/cos and the recursion
    f_m = (1/(m-2)! - f_{m-2}) / x above (loses at most ~1e-11 relative in
    f_7, used only in second derivatives)."""
    if x < _XSER:
        # powers of x once for all n (the same sums, term by term)
        for n in range(nf):
            f[n] = 0.0
        xp = 1.0
        for k in range(_NSER):
            for n in range(nf):
                f[n] += _SER[k, n] * xp
            xp *= x
    else:
        phi = math.sqrt(x)
        f[0] = math.cos(phi)
        f[1] = math.sin(phi) / phi
        for m in range(2, nf):
            f[m] = (_INVF[m - 2] - f[m - 2]) / x
    for n in range(nf - 2):
        f1[n] = 0.5 * (n * f[n + 2] - f[n + 1])
    for n in range(nf - 4):
        f2[n] = 0.5 * (n * f1[n + 2] - f1[n + 1])


#: _WJ[j, r, b] = d(-[theta]x)[r, b] / d theta_j: W[0,1] = th_z, W[0,2] =
#: -th_y, W[1,2] = th_x (antisymmetric); constant tables instead of index
#: arithmetic in the inner loops
_WJ = np.zeros((3, 3, 3))
_WJ[2, 0, 1], _WJ[2, 1, 0] = 1.0, -1.0
_WJ[1, 0, 2], _WJ[1, 2, 0] = -1.0, 1.0
_WJ[0, 1, 2], _WJ[0, 2, 1] = 1.0, -1.0
_I3 = np.eye(3)


@_jit
def _w_entry(th, r, b):
    """W[r, b] = (-[theta]x)[r, b]."""
    return _WJ[0, r, b] * th[0] + _WJ[1, r, b] * th[1] + _WJ[2, r, b] * th[2]


@_jit
def _F_all(th, f, f1, f2, o, nr, level, F, dF, d2F):
    """F_o(theta) rows 0..nr-1 into F (3, 3); for level >= 1 dF[j] =
    dF/dtheta_j; for level >= 2 d2F[i, j] = d2F/dtheta_i dtheta_j."""
    for r in range(nr):
        for b in range(3):
            w = _w_entry(th, r, b)
            t = th[r] * th[b]
            d = _I3[r, b]
            F[r, b] = f[o] * d + f[o + 1] * w + f[o + 2] * t
            if level >= 1:
                c1 = f1[o] * d + f1[o + 1] * w + f1[o + 2] * t          # dF/dx
                for j in range(3):
                    # dW/dtheta_j and dT/dtheta_j at (r, b)
                    wj = _WJ[j, r, b]
                    tj = _I3[r, j] * th[b] + _I3[b, j] * th[r]
                    dF[j, r, b] = 2.0 * th[j] * c1 + f[o + 1] * wj + f[o + 2] * tj
                    if level >= 2:
                        g1 = f1[o + 1] * wj + f1[o + 2] * tj             # d(dF/dx)/dtheta_j, fixed x part
                        c2 = f2[o] * d + f2[o + 1] * w + f2[o + 2] * t
                        for i in range(j + 1):
                            wi = _WJ[i, r, b]
                            ti = _I3[r, i] * th[b] + _I3[b, i] * th[r]
                            tij = _I3[r, i] * _I3[b, j] + _I3[r, j] * _I3[b, i]
                            val = (4.0 * th[i] * th[j] * c2
                                   + 2.0 * th[j] * (f1[o + 1] * wi + f1[o + 2] * ti)
                                   + 2.0 * th[i] * g1 + f[o + 2] * tij)
                            if i == j:
                                val += 2.0 * c1
                            d2F[i, j, r, b] = val
                            d2F[j, i, r, b] = val


@_jit
def _F_dir(th, dth, f, f1, f2, o, nr, Fd, Fdd):
    """First and second derivatives of F_o(theta) rows 0..nr-1 along dth:
    Fd = 2 (th.dth) C1 + f_{o+1} W(dth) + f_{o+2} (dth th^T + th dth^T),
    Fdd = 2 |dth|^2 C1 + 4 (th.dth)^2 C2
          + 4 (th.dth) (f'_{o+1} W(dth) + f'_{o+2} (dth th^T + th dth^T))
          + 2 f_{o+2} dth dth^T,
    C_l = d^l/dx^l of the coefficients (f_o I + f_{o+1} W + f_{o+2} T)."""
    xd = th[0] * dth[0] + th[1] * dth[1] + th[2] * dth[2]
    xdd = dth[0] * dth[0] + dth[1] * dth[1] + dth[2] * dth[2]
    for r in range(nr):
        for b in range(3):
            w = _w_entry(th, r, b)
            wd = _w_entry(dth, r, b)
            t = th[r] * th[b]
            td = dth[r] * th[b] + th[r] * dth[b]
            d = 1.0 if r == b else 0.0
            c1 = f1[o] * d + f1[o + 1] * w + f1[o + 2] * t
            c2 = f2[o] * d + f2[o + 1] * w + f2[o + 2] * t
            Fd[r, b] = 2.0 * xd * c1 + f[o + 1] * wd + f[o + 2] * td
            Fdd[r, b] = (2.0 * xdd * c1 + 4.0 * xd * xd * c2
                         + 4.0 * xd * (f1[o + 1] * wd + f1[o + 2] * td)
                         + 2.0 * f[o + 2] * dth[r] * dth[b])


@_jit
def exp_kernel(eps, s, emap, order, v, E, dE, d2E, dEv, d2Ev):
    """Element exponentials of the joints k = 0..K-1: strain eps[emap[k]]
    (4,), length s[k].  order 0: E (K, 4, 4); 1: + dE (K, 4, 4, 4); 2: +
    d2E (K, 4, 4, 4, 4).  With v (n, 4) non-empty (order >= 1) also the
    directional derivatives dEv, d2Ev (K, 4, 4) along v[emap[k]]."""
    K = s.shape[0]
    directional = v.shape[0] > 0 and order >= 1
    level = order if order < 2 else 2
    nf = 8 if (order >= 2 or directional) else 2 * level + 4
    dth = np.zeros(3)
    Rd = np.zeros((3, 3))
    Rdd = np.zeros((3, 3))
    Pd = np.zeros((3, 3))
    Pdd = np.zeros((3, 3))
    f = np.zeros(8)
    f1 = np.zeros(8)
    f2 = np.zeros(8)
    th = np.zeros(3)
    R = np.zeros((3, 3))
    P = np.zeros((3, 3))
    dR = np.zeros((3, 3, 3))
    dP = np.zeros((3, 3, 3))
    d2R = np.zeros((3, 3, 3, 3))
    d2P = np.zeros((3, 3, 3, 3))
    for k in range(K):
        e = emap[k]
        sk = s[k]
        one_s = (1.0 + eps[e, 0]) * sk
        x = 0.0
        for c in range(3):
            th[c] = sk * eps[e, 1 + c]
            x += th[c] * th[c]
        _f_values(x, f, f1, f2, nf)
        _F_all(th, f, f1, f2, 0, 3, level, R, dR, d2R)
        _F_all(th, f, f1, f2, 1, 1, level, P, dP, d2P)
        Ek = E[k]
        for a in range(4):
            for b in range(4):
                Ek[a, b] = 0.0
        Ek[0, 0] = 1.0
        for b in range(3):
            Ek[0, 1 + b] = one_s * P[0, b]
            for r in range(3):
                Ek[1 + r, 1 + b] = R[r, b]
        if order < 1:
            continue
        dk = dE[k]
        for j in range(4):
            for a in range(4):
                for b in range(4):
                    dk[j, a, b] = 0.0
        for b in range(3):
            dk[0, 0, 1 + b] = sk * P[0, b]
            for j in range(3):
                dk[1 + j, 0, 1 + b] = one_s * sk * dP[j, 0, b]
                for r in range(3):
                    dk[1 + j, 1 + r, 1 + b] = sk * dR[j, r, b]
        if directional:
            v0s = v[e, 0] * sk
            for c in range(3):
                dth[c] = sk * v[e, 1 + c]
            _F_dir(th, dth, f, f1, f2, 0, 3, Rd, Rdd)
            _F_dir(th, dth, f, f1, f2, 1, 1, Pd, Pdd)
            for a in range(4):
                for b in range(4):
                    dEv[k, a, b] = 0.0
                    d2Ev[k, a, b] = 0.0
            for b in range(3):
                dEv[k, 0, 1 + b] = v0s * P[0, b] + one_s * Pd[0, b]
                d2Ev[k, 0, 1 + b] = 2.0 * v0s * Pd[0, b] + one_s * Pdd[0, b]
                for r in range(3):
                    dEv[k, 1 + r, 1 + b] = Rd[r, b]
                    d2Ev[k, 1 + r, 1 + b] = Rdd[r, b]
        if order < 2:
            continue
        d2k = d2E[k]
        for i in range(4):
            for j in range(4):
                for a in range(4):
                    for b in range(4):
                        d2k[i, j, a, b] = 0.0
        s2 = sk * sk
        for b in range(3):
            for j in range(3):
                d2k[0, 1 + j, 0, 1 + b] = s2 * dP[j, 0, b]
                d2k[1 + j, 0, 0, 1 + b] = s2 * dP[j, 0, b]
                for i in range(3):
                    d2k[1 + i, 1 + j, 0, 1 + b] = one_s * s2 * d2P[i, j, 0, b]
                    for r in range(3):
                        d2k[1 + i, 1 + j, 1 + r, 1 + b] = s2 * d2R[i, j, r, b]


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
def tree_kernel(order, parent, joint_of, Tstat, H_clamp, E, T, G, H):
    """Transfers T_n, cumulative G_n (H_n = G_n H_root) and H_n = T_n H_p,
    parents before children."""
    for q in range(order.shape[0]):
        n = order[q]
        k = joint_of[n]
        if k >= 0:
            T[n] = E[k]
        else:
            T[n] = Tstat[n]
        p = parent[n]
        if p == n:
            G[n] = T[n]
            H[n] = H_clamp[n]
            continue
        for a in range(4):
            for b in range(4):
                acc = 0.0
                for c in range(4):
                    acc += T[n, a, c] * G[p, c, b]
                G[n, a, b] = acc
            for b in range(3):
                acc = 0.0
                for c in range(4):
                    acc += T[n, a, c] * H[p, c, b]
                H[n, a, b] = acc


@_jit
def forward_kernel(order, parent, joint_of, joint_start, emap, T, dE, H, v, dEv, d2Ev, Hd,
                   out):
    """Directional derivative of H along strains v (n, 4): with Hd empty,
    out = H' = J v (first derivative, from dE, or from dEv when given: v
    is then the direction dEv was evaluated along); with Hd (N, 4, 3)
    given, out = the second directional derivative J' v along the rate
    used for dEv / d2Ev: out_n = T_n out_p + d2Ev_k H_s + 2 dEv_k Hd_s."""
    second = Hd.shape[0] > 0
    along = (not second) and dEv.shape[0] > 0
    D = np.zeros((4, 4))
    for q in range(order.shape[0]):
        n = order[q]
        p = parent[n]
        if p == n:
            for a in range(4):
                for b in range(3):
                    out[n, a, b] = 0.0
            continue
        for a in range(4):
            for b in range(3):
                acc = 0.0
                for c in range(4):
                    acc += T[n, a, c] * out[p, c, b]
                out[n, a, b] = acc
        k = joint_of[n]
        if k < 0:
            continue
        st = joint_start[k]
        e = emap[k]
        if second:
            for a in range(4):
                for b in range(3):
                    acc = 0.0
                    for c in range(4):
                        acc += d2Ev[k, a, c] * H[st, c, b] + 2.0 * dEv[k, a, c] * Hd[st, c, b]
                    out[n, a, b] += acc
        else:
            for a in range(4):
                for c in range(4):
                    if along:
                        D[a, c] = dEv[k, a, c]
                    else:
                        acc = 0.0
                        for j in range(4):
                            acc += v[e, j] * dE[k, j, a, c]
                        D[a, c] = acc
            for a in range(4):
                for b in range(3):
                    acc = 0.0
                    for c in range(4):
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
        for a in range(4):
            for b in range(3):
                acc = 0.0
                for c in range(4):
                    acc += T[n, c, a] * Y[n, c, b]
                Y[p, a, b] += acc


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
        for a in range(4):
            for c in range(4):
                Q[a, c] = Y[n, a, 0] * H[st, c, 0] + Y[n, a, 1] * H[st, c, 1] + \
                    Y[n, a, 2] * H[st, c, 2]
        for j in range(4):
            acc = 0.0
            for a in range(4):
                for c in range(4):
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
