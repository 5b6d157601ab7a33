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
_NSER = 11
_XSER = 0.25     # series below (phi < 0.5): truncation < 0.25^11 / 22! ~ 1e-28
_SER = np.array([[(-1.0) ** k / math.factorial(2 * k + n) for n in range(8)]
                 for k in range(_NSER)])                      # (k, n)


def _f_series(x: np.ndarray, nmax: int) -> np.ndarray:
    """f_0..f_nmax at x (n,) -> (nmax+1, n) (row 0 unused).  Above the
    series range the recursion from sin and cos loses at most ~1e-11
    relative accuracy in f_7 (only used in second derivatives)."""
    x = np.asarray(x, float)
    out = (x[:, None] ** np.arange(_NSER)) @ _SER[:, :nmax + 1]
    big = x >= _XSER
    if big.any():
        xb = x[big]
        phi = np.sqrt(xb)
        fb = np.empty((xb.size, nmax + 1))
        fb[:, 0] = np.cos(phi)
        fb[:, 1] = np.sin(phi) / phi
        fb[:, 2] = (1.0 - fb[:, 0]) / xb
        for n in range(3, nmax + 1):
            fb[:, n] = (1.0 / math.factorial(n - 2) - fb[:, n - 2]) / xb
        out[big] = fb
    return out.T


def exp_strain(eps: np.ndarray, s: np.ndarray, order: int = 1, direction=None):
    """Exponential ``E = expm(a(eps) s)`` and its strain derivatives.

    eps: (n, 4) element strains [-, 1/m, 1/m, 1/m]; s: (n,) lengths [m].
    Returns a dict with ``E`` (n, 4, 4); for order >= 1 ``dE`` (n, 4, 4, 4),
    ``dE[:, j] = dE/d eps_j``; for order >= 2 ``d2E`` (n, 4, 4, 4, 4),
    ``d2E[:, i, j] = d2E / d eps_i d eps_j``.  With ``direction`` v (n, 4)
    (and order >= 1) also ``dEv = sum_j v_j dE_j`` and ``d2Ev = sum_ij v_i
    v_j d2E_ij``, the first and second directional derivatives, at a
    fraction of the cost of the full ``d2E``.
    """
    eps = np.asarray(eps, float)
    s = np.asarray(s, float)
    n = eps.shape[0]
    k = eps[:, 1:]
    sk = s[:, None] * k
    x = np.einsum("ni,ni->n", sk, sk)
    f = _f_series(x, 7 if (order >= 2 or direction is not None) else (5 if order >= 1 else 3))
    Wm = (sk @ OMEGA_J.reshape(3, 9)).reshape(n, 3, 3)       # W = s Omega
    W2 = Wm @ Wm
    one = 1.0 + eps[:, 0]
    R = _I3 + f[1][:, None, None] * Wm + f[2][:, None, None] * W2
    Phi = s[:, None, None] * (_I3 + f[2][:, None, None] * Wm + f[3][:, None, None] * W2)
    E = np.zeros((n, 4, 4))
    E[:, 0, 0] = 1.0
    E[:, 0, 1:] = one[:, None] * Phi[:, 0, :]
    E[:, 1:, 1:] = R
    out = dict(E=E)
    if order < 1:
        return out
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
    out["dE"] = dE
    d2f = np.zeros_like(f)
    if order >= 2 or direction is not None:
        for m in range(1, f.shape[0] - 4):
            d2f[m] = 0.5 * (m * df[m + 2] - df[m + 1])
    if direction is not None:
        v = np.asarray(direction, float)
        v0, vk = v[:, 0], v[:, 1:]
        Wv = ((s[:, None] * vk) @ OMEGA_J.reshape(3, 9)).reshape(n, 3, 3)
        xv = 2.0 * s ** 2 * np.einsum("ni,ni->n", k, vk)
        xvv = 2.0 * s ** 2 * np.einsum("ni,ni->n", vk, vk)
        WvW = Wv @ Wm + Wm @ Wv
        Wv2 = Wv @ Wv
        c = lambda a: a[:, None, None]   # noqa: E731

        def dv(fa, fb, dfa, dfb):
            return c(dfa * xv) * Wm + c(fa) * Wv + c(dfb * xv) * W2 + c(fb) * WvW

        def d2v(fa, fb, dfa, dfb, d2fa, d2fb):
            return (c(d2fa * xv ** 2 + dfa * xvv) * Wm + c(2 * dfa * xv) * Wv
                    + c(d2fb * xv ** 2 + dfb * xvv) * W2 + c(2 * dfb * xv) * WvW
                    + c(2 * fb) * Wv2)

        dPv = s[:, None, None] * dv(f[2], f[3], df[2], df[3])
        d2Pv = s[:, None, None] * d2v(f[2], f[3], df[2], df[3], d2f[2], d2f[3])
        dEv = np.zeros((n, 4, 4))
        dEv[:, 0, 1:] = v0[:, None] * Phi[:, 0, :] + one[:, None] * dPv[:, 0, :]
        dEv[:, 1:, 1:] = dv(f[1], f[2], df[1], df[2])
        d2Ev = np.zeros((n, 4, 4))
        d2Ev[:, 0, 1:] = one[:, None] * d2Pv[:, 0, :] + 2.0 * v0[:, None] * dPv[:, 0, :]
        d2Ev[:, 1:, 1:] = d2v(f[1], f[2], df[1], df[2], d2f[1], d2f[2])
        out["dEv"], out["d2Ev"] = dEv, d2Ev
    if order < 2:
        return out
    xij = 2.0 * s[:, None, None] ** 2 * _I3[None]      # (n, 3, 3)
    xixj = xj[:, :, None] * xj[:, None, :]
    WiWj = np.einsum("niab,njbc->nijac", Wj, Wj)
    WiWj = WiWj + WiWj.transpose(0, 2, 1, 3, 4)

    def d2_gen(fa, fb, dfa, dfb, d2fa, d2fb):
        c = lambda v: v[:, None, None, None, None]     # noqa: E731
        xx = (c(d2fa) * xixj[..., None, None] + c(dfa) * xij[..., None, None])
        o = xx * Wm[:, None, None]
        o = o + c(dfa) * (xj[:, None, :, None, None] * Wj[:, :, None]
                          + xj[:, :, None, None, None] * Wj[:, None, :])
        xx2 = (c(d2fb) * xixj[..., None, None] + c(dfb) * xij[..., None, None])
        o = o + xx2 * W2[:, None, None]
        o = o + c(dfb) * (xj[:, None, :, None, None] * WjW[:, :, None]
                          + xj[:, :, None, None, None] * WjW[:, None, :])
        o = o + c(fb) * WiWj
        return o

    d2R = d2_gen(f[1], f[2], df[1], df[2], d2f[1], d2f[2])
    d2Phi = s[:, None, None, None, None] * d2_gen(f[2], f[3], df[2], df[3], d2f[2], d2f[3])
    d2E = np.zeros((n, 4, 4, 4, 4))
    d2E[:, 1:, 1:, 0, 1:] = one[:, None, None, None] * d2Phi[:, :, :, 0, :]
    d2E[:, 0, 1:, 0, 1:] = dPhi[:, :, 0, :]
    d2E[:, 1:, 0, 0, 1:] = dPhi[:, :, 0, :]
    d2E[:, 1:, 1:, 1:, 1:] = d2R
    out["d2E"] = d2E
    return out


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

    def evaluate(self, eps: np.ndarray, order: int = 1, direction=None) -> "KinState":
        """Kinematics at strains ``eps`` (n_e, 4).

        order 0: H only; 1: + what the Jacobian needs (``J`` itself is
        formed lazily on first access; :meth:`KinState.forward` and
        :meth:`KinState.adjoint` apply it without forming it); 2: + second
        strain derivatives (for :meth:`KinState.hessian_contract`).
        ``direction``: a strain rate (n_e, 4) for
        :meth:`KinState.accel_quadratic` (its directional derivatives only).
        """
        eps = np.asarray(eps, float).reshape(-1, 4)
        ne = self.n_elements
        vk = None if direction is None else np.tile(np.asarray(direction, float).reshape(-1, 4), (2, 1))
        res = exp_strain(np.concatenate([eps, eps]), self.s_joint, order=max(order, 0),
                         direction=vk)
        T = self.T_static.copy()
        T[self.joint_node] = res["E"]
        G = T
        anc = self.parent
        for _ in range(self.n_jumps):
            G = G @ G[anc]
            anc = anc[anc]
        H = G @ self.H_clamp[self.group_root]
        st = KinState(self, eps, H, G)
        st.E = res["E"]
        if order >= 1:
            st.dE = res["dE"]
            st.Ginv = inv_transfer(G[self.joint_node])
            st.Hs = H[self.joint_start]
            # W[k, j] = G_k^-1 dE_k,j H_start(k)   (4x3)
            st.W = (st.Ginv[:, None] @ st.dE) @ st.Hs[:, None]
        if direction is not None:
            st.direction = np.asarray(direction, float).reshape(-1, 4)
            st.dEv, st.d2Ev = res["dEv"], res["d2Ev"]
        if order >= 2:
            st.d2E = res["d2E"]
        return st


class KinState:
    """Kinematics at one strain state.

    H (N, 4, 3): node positions and frames in B; G (N, 4, 4) cumulative
    transfers; J (N, 4, 3, n_e, 4): J[n, a, c, e, j] = dH_n[a, c] /
    d eps_{e,j} (the paper's J_he), formed on first access.
    """

    def __init__(self, kin, eps, H, G):
        self.kin = kin
        self.eps = eps
        self.H = H
        self.G = G
        self._J = None

    @property
    def J(self) -> np.ndarray:
        if self._J is None:
            kin = self.kin
            N, ne = kin.n_nodes, kin.n_elements
            K = 2 * ne
            # J[n, a, c, e, j] = sum_k D[n, k] (G_n W_k,j)[a, c]: one GEMM
            X = (self.G.reshape(4 * N, 4) @ self.W.transpose(2, 0, 1, 3).reshape(4, K * 12))
            X = X.reshape(N, 4, K, 12) * kin.Df[:, None, :, None]
            X = X.reshape(N, 4, 2, ne, 4, 3)
            self._J = np.ascontiguousarray((X[:, :, 0] + X[:, :, 1]).transpose(0, 1, 4, 2, 3))
        return self._J

    def J_flat(self) -> np.ndarray:
        """J_he as (N*4*3, n_strains) with row order (node, row, column)."""
        return self.J.reshape(self.kin.n_nodes * 12, -1)

    def J_p(self, node: int) -> np.ndarray:
        """J_pe of one node: (3, n_strains), body frame [m per strain unit]."""
        return self.J[node, 0].reshape(3, -1)

    def J_theta_local(self, node: int) -> np.ndarray:
        """J_te of one node in local components (dtheta_x, dtheta_y,
        dtheta_z) = (w_z.dw_y, w_x.dw_z, w_y.dw_x): (3, n_strains)."""
        w = self.H[node, 1:]
        Jn = self.J[node].reshape(4, 3, -1)
        return np.stack([w[2] @ Jn[2], w[0] @ Jn[3], w[1] @ Jn[1]])

    def forward(self, eps_dot: np.ndarray) -> np.ndarray:
        """J eps' (N, 4, 3) without forming J: H_n' = G_n sum_k D[n,k] W_k[v]."""
        kin = self.kin
        v = np.asarray(eps_dot, float).reshape(-1, 4)
        K = 2 * kin.n_elements
        vk = np.concatenate([v, v])
        Wv = (vk[:, None, :] @ self.W.reshape(K, 4, 12)).reshape(K, 12)
        return self.G @ (kin.Df @ Wv).reshape(-1, 4, 3)

    velocity = forward

    def adjoint(self, y: np.ndarray) -> np.ndarray:
        """J^T y (n_s,) for node loads y (N, 4, 3) without forming J:
        (J^T y)_{e,j} = sum_k in {end, mid}(e) <Z_k, W_k,j>, Z_k = sum_n
        D[n,k] G_n^T y_n."""
        kin = self.kin
        ne = kin.n_elements
        K = 2 * ne
        GTy = np.swapaxes(self.G, 1, 2) @ y
        Z = kin.Df.T @ GTy.reshape(-1, 12)                           # (K, 12)
        r = (self.W.reshape(K, 4, 12) @ Z[:, :, None]).reshape(2, ne, 4)
        return (r[0] + r[1]).ravel()

    def accel_quadratic(self, eps_dot=None, Hdot=None) -> np.ndarray:
        """J_he' eps' (N, 4, 3): the part of H'' that is quadratic in the
        strain rate (the second directional derivative of H along eps').
        Exact, O(N n_e) (formulation.md Sec. 4).  The state must have been
        evaluated with ``direction=eps_dot``."""
        kin = self.kin
        v = self.direction
        if eps_dot is not None and not np.array_equal(np.ravel(eps_dot), v.ravel()):
            raise ValueError("accel_quadratic: evaluate the state with direction=eps_dot")
        K = 2 * kin.n_elements
        if Hdot is None:
            Hdot = self.forward(v)
        S = self.Ginv @ (self.d2Ev @ self.Hs + 2.0 * self.dEv @ Hdot[kin.joint_start])
        return self.G @ (kin.Df @ S.reshape(K, 12)).reshape(-1, 4, 3)

    def hessian_contract(self, f: np.ndarray) -> np.ndarray:
        """K_H[i, j] = sum_n <f_n, d2 H_n / d eps_i d eps_j> for fixed node
        loads f (N, 4, 3); needs order >= 2.  This is the load ("geometric")
        stiffness of loads that do work on H (n_s, n_s, symmetric)."""
        kin = self.kin
        ne = kin.n_elements
        K = 2 * ne
        GTf = np.swapaxes(self.G, 1, 2) @ f                          # G_n^T f_n
        Z = (kin.Df.T @ GTf.reshape(-1, 12)).reshape(K, 4, 3)      # Z_k
        GiZ = np.swapaxes(self.Ginv, 1, 2) @ Z                      # G_k^-T Z_k
        Gs = self.G[kin.joint_start]
        # P[k, j] = G_start^T dE_kj^T G_k^-T Z_k ; block (v,j),(u,i) = <P_kj, W_li>
        P = np.swapaxes(Gs, 1, 2)[:, None] @ (np.swapaxes(self.dE, 2, 3) @ GiZ[:, None])
        Kk = (P.reshape(4 * K, 12) @ self.W.reshape(4 * K, 12).T).reshape(K, 4, K, 4)
        Kk = Kk * kin.U[:, None, :, None]
        Kk = Kk.reshape(2, ne, 4, 2, ne, 4).sum(axis=(0, 3))
        Kh = Kk + Kk.transpose(2, 3, 0, 1)
        # diagonal blocks: <G_k^-T Z_k, d2E_k,ij H_start>
        B = (GiZ @ np.swapaxes(self.Hs, 1, 2)).reshape(K, 16)       # (K, 4, 4)
        d2 = (self.d2E.reshape(K, 16, 16) @ B[:, :, None]).reshape(K, 4, 4)
        d2 = d2[:ne] + d2[ne:]
        idx = np.arange(ne)
        Kh[idx, :, idx, :] += d2
        return Kh.reshape(4 * ne, 4 * ne)
