"""Strain -> positions and orientations (formulation.md Secs. 2-3).

A node is held as ``H = [p; w_x; w_y; w_z]`` (4x3, rows resolved in the
body frame B).  Inside an element of constant strain ``eps_e`` the exact
solution of ``dH/ds = a(eps_e) H`` is ``H(s) = E(s) H(0)`` with
``E(s) = expm(a s)``.  ``a`` has the structure ``[[0, v^T], [0, Omega]]``
(``v = (1 + eps_x) e_1``, ``Omega`` skew), so ``E = [[1, t^T], [0, R]]``
with ``R`` a rotation: every exponential and its first and second strain
derivatives is evaluated here in closed form (Rodrigues-type series in
``x = s^2 |k|^2``), batched over elements.  ``scipy.linalg.expm`` and
``expm_frechet`` are only used by the tests as the reference.

Tree kinematics
---------------
Every node ``n`` has a parent ``p(n)`` and a local transfer ``T_n`` with
``H_n = T_n H_p(n)``: an element's mid and end nodes hang off its start
node (``T = E(ds/2)``, ``E(ds)``), a child member's root node off its
attachment node (``T = blockdiag(1, C)``, the paper's kink ``D_nm``), and a
root member's root node is clamped (``H = H_root``).  The cumulative
transfers ``G_n`` (``H_n = G_n H_root``) come from pointer jumping:
``ceil(log2(depth))`` batched 4x4 products instead of a Python loop over
nodes.  With ``D[n, e] = 1`` when node n is the end node of element e or
downstream of it, the Jacobian is (formulation.md Sec. 3)

    dH_n / d eps_{e,j} = D[n,e] G_n G_end(e)^-1 dE_e,j(ds) H_start(e)
                       + [n = mid(e)] dE_e,j(ds/2) H_start(e)

which is one batched einsum (mid nodes, which may also carry child
members, are handled the same way with their own transfer E(ds/2)).
"""

from __future__ import annotations

import math

import numpy as np

# da/d eps_j for j = eps_x, k_x, k_y, k_z (entries +-1)
A_J = np.zeros((4, 4, 4))
A_J[0, 0, 1] = 1.0
A_J[1, 2, 3], A_J[1, 3, 2] = 1.0, -1.0
A_J[2, 1, 3], A_J[2, 3, 1] = -1.0, 1.0
A_J[3, 1, 2], A_J[3, 2, 1] = 1.0, -1.0
OMEGA_J = A_J[1:, 1:, 1:]           # (3, 3, 3): dOmega/dk_j, j = x, y, z
_I3 = np.eye(3)


def a_matrix(eps: np.ndarray) -> np.ndarray:
    """a(eps) of formulation.md Sec. 2 for strains (..., 4) -> (..., 4, 4)."""
    eps = np.asarray(eps, float)
    a = np.einsum("...j,jab->...ab", eps, A_J)
    a[..., 0, 1] += 1.0
    return a


# ---------------------------------------------------------------------------
# f_n(x) = sum_k (-x)^k / (2k+n)!  with x = phi^2:  f_1 = sin(phi)/phi,
# f_2 = (1 - cos phi)/phi^2, f_3 = (phi - sin phi)/phi^3, and
# f_n = 1/n! - x f_{n+2},  f_n' = (n f_{n+2} - f_{n+1}) / 2.
_NSER = 18
_SER = np.array([[(-1.0) ** k / math.factorial(2 * k + n) for k in range(_NSER)]
                 for n in range(10)])


def _f_series(x: np.ndarray, nmax: int) -> np.ndarray:
    """f_1..f_nmax at x (any shape) -> (nmax+1, *x.shape); row 0 unused."""
    x = np.asarray(x, float)
    out = np.empty((nmax + 1,) + x.shape)
    out[0] = 0.0
    small = x < 4.0
    xs = np.where(small, x, 0.0)
    pw = xs[None, ...] ** np.arange(_NSER).reshape((-1,) + (1,) * x.ndim)
    for n in range(1, nmax + 1):
        out[n] = np.tensordot(_SER[n], pw, axes=(0, 0))
    if not np.all(small):
        big = ~small
        xb = x[big]
        phi = np.sqrt(xb)
        fb = np.empty((nmax + 1, xb.size))
        fb[1] = np.sin(phi) / phi
        fb[2] = (1.0 - np.cos(phi)) / xb
        for n in range(3, nmax + 1):
            fb[n] = (1.0 / math.factorial(n - 2) - fb[n - 2]) / xb
        out[:, big] = fb
    return out


def exp_strain(eps: np.ndarray, s: np.ndarray, order: int = 1):
    """Exponential ``E = expm(a(eps) s)`` and its strain derivatives.

    eps: (n, 4) element strains [-, 1/m, 1/m, 1/m]; s: (n,) lengths [m].
    Returns ``E`` (n, 4, 4), ``dE`` (n, 4, 4, 4) with ``dE[:, j] =
    dE/d eps_j`` (order >= 1) and ``d2E`` (n, 4, 4, 4, 4) with
    ``d2E[:, i, j] = d2E / d eps_i d eps_j`` (order >= 2).
    """
    eps = np.asarray(eps, float)
    s = np.asarray(s, float)
    n = eps.shape[0]
    k = eps[:, 1:]
    sk = s[:, None] * k
    x = np.einsum("ni,ni->n", sk, sk)
    f = _f_series(x, 7 if order >= 2 else (5 if order >= 1 else 3))
    Wm = np.einsum("nj,jab->nab", sk, OMEGA_J)          # W = s Omega
    W2 = Wm @ Wm
    one = 1.0 + eps[:, 0]
    R = _I3 + f[1][:, None, None] * Wm + f[2][:, None, None] * W2
    Phi = s[:, None, None] * (_I3 + f[2][:, None, None] * Wm + f[3][:, None, None] * W2)
    E = np.zeros((n, 4, 4))
    E[:, 0, 0] = 1.0
    E[:, 0, 1:] = one[:, None] * Phi[:, 0, :]
    E[:, 1:, 1:] = R
    if order < 1:
        return E
    # first derivatives of the functions f_n(x)
    df = np.zeros_like(f)
    for m in range(1, f.shape[0] - 2):
        df[m] = 0.5 * (m * f[m + 2] - f[m + 1])
    Wj = s[:, None, None, None] * OMEGA_J[None]        # (n, 3, 3, 3)
    xj = 2.0 * s[:, None] ** 2 * k                     # dx/dk_j (n, 3)
    WjW = Wj @ Wm[:, None] + Wm[:, None] @ Wj          # d(W^2)/dk_j

    def d_gen(fa, fb, dfa, dfb):
        return (dfa[:, None, None, None] * xj[:, :, None, None] * Wm[:, None]
                + fa[:, None, None, None] * Wj
                + dfb[:, None, None, None] * xj[:, :, None, None] * W2[:, None]
                + fb[:, None, None, None] * WjW)

    dR = d_gen(f[1], f[2], df[1], df[2])                # (n, 3, 3, 3)
    dPhi = s[:, None, None, None] * d_gen(f[2], f[3], df[2], df[3])
    dE = np.zeros((n, 4, 4, 4))
    dE[:, 0, 0, 1:] = Phi[:, 0, :]
    dE[:, 1:, 0, 1:] = one[:, None, None] * dPhi[:, :, 0, :]
    dE[:, 1:, 1:, 1:] = dR
    if order < 2:
        return E, dE
    d2f = np.zeros_like(f)
    for m in range(1, f.shape[0] - 4):
        d2f[m] = 0.5 * (m * df[m + 2] - df[m + 1])
    xij = 2.0 * s[:, None, None] ** 2 * _I3[None]      # (n, 3, 3)
    xixj = xj[:, :, None] * xj[:, None, :]
    WiWj = np.einsum("niab,njbc->nijac", Wj, Wj)
    WiWj = WiWj + WiWj.transpose(0, 2, 1, 3, 4)

    def d2_gen(fa, fb, dfa, dfb, d2fa, d2fb):
        c = lambda v: v[:, None, None, None, None]     # noqa: E731
        xx = (c(d2fa) * xixj[..., None, None] + c(dfa) * xij[..., None, None])
        out = xx * Wm[:, None, None]
        out = out + c(dfa) * (xj[:, None, :, None, None] * Wj[:, :, None]
                              + xj[:, :, None, None, None] * Wj[:, None, :])
        xx2 = (c(d2fb) * xixj[..., None, None] + c(dfb) * xij[..., None, None])
        out = out + xx2 * W2[:, None, None]
        out = out + c(dfb) * (xj[:, None, :, None, None] * WjW[:, :, None]
                              + xj[:, :, None, None, None] * WjW[:, None, :])
        out = out + c(fb) * WiWj
        return out

    d2R = d2_gen(f[1], f[2], df[1], df[2], d2f[1], d2f[2])
    d2Phi = s[:, None, None, None, None] * d2_gen(f[2], f[3], df[2], df[3], d2f[2], d2f[3])
    d2E = np.zeros((n, 4, 4, 4, 4))
    d2E[:, 1:, 1:, 0, 1:] = one[:, None, None, None] * d2Phi[:, :, :, 0, :]
    d2E[:, 0, 1:, 0, 1:] = dPhi[:, :, 0, :]
    d2E[:, 1:, 0, 0, 1:] = dPhi[:, :, 0, :]
    d2E[:, 1:, 1:, 1:, 1:] = d2R
    return E, dE, d2E


def inv_transfer(G: np.ndarray) -> np.ndarray:
    """Inverse of transfers of the form [[1, t^T], [0, R]] (R orthogonal)."""
    out = np.zeros_like(G)
    Rt = np.swapaxes(G[..., 1:, 1:], -1, -2)
    out[..., 0, 0] = 1.0
    out[..., 1:, 1:] = Rt
    out[..., 0, 1:] = -np.einsum("...a,...ab->...b", G[..., 0, 1:], Rt)
    return out


class Kinematics:
    """Node tree of a :class:`~strainbeam_ros.model.Model`, evaluated for
    any strain vector.  Holds only the topology; :meth:`evaluate` returns a
    :class:`KinState`."""

    def __init__(self, model):
        self.model = model
        N, ne = model.n_nodes, model.n_elements
        self.n_nodes, self.n_elements = N, ne
        parent = np.arange(N)
        T0 = np.tile(np.eye(4), (N, 1, 1))
        self.H_clamp = np.zeros((N, 4, 3))   # H of clamped roots (others 0)
        self.is_clamped = np.zeros(N, bool)
        for i, mem in enumerate(model.members):
            r = model.member_root_node[i]
            if mem.parent is None:
                self.is_clamped[r] = True
                self.H_clamp[r, 0] = mem.root_position
                self.H_clamp[r, 1:] = mem.root_axes
            else:
                parent[r] = model.member_attach_node[i]
                T0[r, 1:, 1:] = mem.root_axes        # kink: new rows = C @ old rows
        parent[model.elem_mid] = model.elem_start
        parent[model.elem_end] = model.elem_start
        self.parent = parent
        self.T_static = T0
        # group root of every node and depth
        root = parent.copy()
        depth = np.zeros(N, int)
        for _ in range(N):
            nxt = parent[root]
            moved = nxt != root
            if not moved.any():
                break
            depth += moved
            root = nxt
        self.group_root = root
        self.n_jumps = max(1, int(math.ceil(math.log2(depth.max() + 1))) if depth.max() > 0 else 1)
        # Joints: every element has two, its end node (k = e) and its mid
        # node (k = n_e + e), both hanging off its start node.
        # D[n, k] = 1 when node n is joint k's node or downstream of it.
        self.joint_node = np.concatenate([model.elem_end, model.elem_mid])
        self.joint_start = np.concatenate([model.elem_start, model.elem_start])
        nj = 2 * ne
        joint_of = -np.ones(N, int)
        joint_of[self.joint_node] = np.arange(nj)
        D = np.zeros((N, nj), bool)
        for n in range(N):
            m = n
            while True:
                if joint_of[m] >= 0:
                    D[n, joint_of[m]] = True
                if parent[m] == m:
                    break
                m = parent[m]
        self.D = D
        self.Df = D.astype(float)
        # U[k, l] = 1 when joint l lies strictly upstream of joint k
        self.U = D[self.joint_start].astype(float)
        self.ds = model.ds.copy()
        self.s_joint = np.concatenate([self.ds, 0.5 * self.ds])
        self.elem_start = model.elem_start
        self.elem_mid = model.elem_mid
        self.elem_end = model.elem_end

    def evaluate(self, eps: np.ndarray, order: int = 1) -> "KinState":
        """Kinematics at strains ``eps`` (n_e, 4).  order 0: H only; 1: +J;
        2: + second strain derivatives of the element exponentials (needed
        by :meth:`KinState.accel_quadratic` and
        :meth:`KinState.hessian_contract`)."""
        eps = np.asarray(eps, float).reshape(-1, 4)
        ne = self.n_elements
        res = exp_strain(np.concatenate([eps, eps]), self.s_joint, order=max(order, 0))
        Ek = res[0] if order >= 1 else res
        T = self.T_static.copy()
        T[self.joint_node] = Ek
        G = T
        anc = self.parent
        for _ in range(self.n_jumps):
            G = G @ G[anc]
            anc = anc[anc]
        H = G @ self.H_clamp[self.group_root]
        st = KinState(self, eps, H, G)
        st.E = Ek
        if order >= 1:
            st.dE = res[1]
            st.Ginv = inv_transfer(G[self.joint_node])
            st.Hs = H[self.joint_start]
            # W[k, j] = G_k^-1 dE_k,j H_start(k)   (4x3)
            st.W = np.einsum("kab,kjbc,kcd->kjad", st.Ginv, st.dE, st.Hs)
            Jk = np.einsum("nab,kjbc->nackj", G, st.W) * self.Df[:, None, None, :, None]
            st.J = Jk[:, :, :, :ne] + Jk[:, :, :, ne:]
        if order >= 2:
            st.d2E = res[2]
        return st


class KinState:
    """Kinematics at one strain state.

    H (N, 4, 3): node positions and frames in B; G (N, 4, 4) cumulative
    transfers; J (N, 4, 3, n_e, 4): J[n, a, c, e, j] = dH_n[a, c] /
    d eps_{e,j} (the paper's J_he) when evaluated with order >= 1.
    """

    def __init__(self, kin, eps, H, G):
        self.kin = kin
        self.eps = eps
        self.H = H
        self.G = G

    # -- derived Jacobians -------------------------------------------------
    def J_flat(self) -> np.ndarray:
        """J_he as (N*4*3, n_strains) with row order (node, row, column)."""
        N = self.kin.n_nodes
        return self.J.reshape(N * 12, -1)

    def J_p(self, node: int) -> np.ndarray:
        """J_pe of one node: (3, n_strains), body frame [m per strain unit]."""
        return self.J[node, 0].reshape(3, -1)

    def J_theta_local(self, node: int) -> np.ndarray:
        """J_te of one node in local components (dtheta_x, dtheta_y,
        dtheta_z) = (w_z.dw_y, w_x.dw_z, w_y.dw_x): (3, n_strains)."""
        w = self.H[node, 1:]
        Jn = self.J[node].reshape(4, 3, -1)
        return np.stack([w[2] @ Jn[2], w[0] @ Jn[3], w[1] @ Jn[1]])

    def velocity(self, eps_dot: np.ndarray) -> np.ndarray:
        """H' = J eps' (N, 4, 3) [m/s, 1/s]."""
        return self.J_flat().dot(np.ravel(eps_dot)).reshape(-1, 4, 3)

    def accel_quadratic(self, eps_dot: np.ndarray, Hdot=None) -> np.ndarray:
        """J_he' eps' (N, 4, 3): the part of H'' that is quadratic in the
        strain rate (the second directional derivative of H along eps').
        Needs order >= 2.  Exact, O(N n_e) (formulation.md Sec. 4)."""
        kin = self.kin
        v = np.asarray(eps_dot, float).reshape(-1, 4)
        vk = np.concatenate([v, v])
        if Hdot is None:
            Hdot = self.velocity(v)
        d1 = np.einsum("kj,kjab->kab", vk, self.dE)
        d2 = np.einsum("ki,kj,kijab->kab", vk, vk, self.d2E)
        S = self.Ginv @ (d2 @ self.Hs + 2.0 * d1 @ Hdot[kin.joint_start])
        return np.einsum("nab,nk,kbc->nac", self.G, kin.Df, S)

    def hessian_contract(self, f: np.ndarray) -> np.ndarray:
        """K_H[i, j] = sum_n <f_n, d2 H_n / d eps_i d eps_j> for fixed node
        loads f (N, 4, 3); needs order >= 2.  This is the load ("geometric")
        stiffness of loads that do work on H (n_s, n_s, symmetric)."""
        kin = self.kin
        ne = kin.n_elements
        GTf = np.einsum("nba,nbc->nac", self.G, f)
        Z = np.einsum("nk,nac->kac", kin.Df, GTf)                  # (nk, 4, 3)
        GiZ = np.einsum("kba,kbc->kac", self.Ginv, Z)               # G_k^-T Z_k
        Gs = self.G[kin.joint_start]
        # P[k, j] = G_start^T dE_kj^T G_k^-T Z_k ; block (v,j),(u,i) = <P_kj, W_li>
        P = np.einsum("kba,kjcb,kcd->kjad", Gs, self.dE, GiZ)
        Kk = np.einsum("kjac,liac,kl->kjli", P, self.W, kin.U)      # joints x joints
        Kk = Kk.reshape(2, ne, 4, 2, ne, 4).sum(axis=(0, 3))
        K = Kk + Kk.transpose(2, 3, 0, 1)
        d2 = np.einsum("kac,kijab,kbc->kij", GiZ, self.d2E, self.Hs)
        d2 = d2[:ne] + d2[ne:]
        idx = np.arange(ne)
        K[idx, :, idx, :] += d2
        return K.reshape(4 * ne, 4 * ne)
