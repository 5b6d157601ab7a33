"""Strain -> positions and orientations (docs/theory/beam.md Secs. 2-3).

A node is held as ``H = [p; w_x; w_y; w_z]`` (4x3, rows resolved in the
body frame B).  Inside an element of constant strain ``eps_e`` the exact
solution of ``dH/ds = a(eps_e) H`` is ``H(s) = E(s) H(0)`` with
``E(s) = expm(a s)``.  ``a`` has the structure ``[[0, v^T], [0, Omega]]``
(``v = (1 + eps_x) e_1``, ``Omega`` skew), so ``E = [[1, t^T], [0, R]]``
with ``R`` a rotation: every exponential and its first and second strain
derivatives (and directional derivatives along a strain rate) is evaluated
in closed form (Rodrigues-type series in ``x = s^2 |k|^2``) by the compiled
kernels of :mod:`._kernels` (numba).  ``scipy.linalg.expm`` and
``expm_frechet`` are only used by the tests as the reference.

Tree kinematics
---------------
Every node ``n`` has a parent ``p(n)`` and a local transfer ``T_n`` with
``H_n = T_n H_p(n)``: an element's mid and end nodes hang off its start
node (``T = E(ds/2)``, ``E(ds)``), a child member's root node off its
attachment node (``T = blockdiag(1, C)``, the paper's kink ``D_nm``), and a
root member's root node is clamped (``H = H_root``).  Visiting the nodes
parent before child (``Kinematics.order``) gives ``H`` and the cumulative
transfers ``G_n`` (``H_n = G_n H_root``) in one O(N) pass.  The strain
derivatives are recursions over the same order (docs/theory/beam.md Sec. 3):

    H_n' = T_n H_p' + [n ends joint k] dE_k[eps'] H_start(k)        (J eps')
    Y_p += T_n^T Y_n  (children first),  (J^T y)_{e,j} = sum_k <Y_k, dE_k,j H_start(k)>

and the same for the second directional derivative (``accel_quadratic``)
and the load Hessian; the dense Jacobian, when asked for, is

    dH_n / d eps_{e,j} = sum_k D[n,k] G_n G_k^-1 dE_k,j H_start(k),

``D[n, k] = 1`` when node n is joint k's node (element e's end or mid
node) or downstream of it.
"""

from __future__ import annotations

import numpy as np

from . import _kernels as _k

# da/d eps_j for j = eps_x, k_x, k_y, k_z (entries +-1)
A_J = np.zeros((4, 4, 4))
A_J[0, 0, 1] = 1.0
A_J[1, 2, 3], A_J[1, 3, 2] = 1.0, -1.0
A_J[2, 1, 3], A_J[2, 3, 1] = -1.0, 1.0
A_J[3, 1, 2], A_J[3, 2, 1] = 1.0, -1.0
OMEGA_J = A_J[1:, 1:, 1:]           # (3, 3, 3): dOmega/dk_j, j = x, y, z


def a_matrix(eps: np.ndarray) -> np.ndarray:
    """a(eps) of docs/theory/beam.md Sec. 2 for strains (..., 4) -> (..., 4, 4)."""
    eps = np.asarray(eps, float)
    a = np.einsum("...j,jab->...ab", eps, A_J)
    a[..., 0, 1] += 1.0
    return a


def exp_strain(eps: np.ndarray, s: np.ndarray, order: int = 1, direction=None):
    """Exponential ``E = expm(a(eps) s)`` and its strain derivatives, in
    closed form (:func:`._kernels.exp_kernel`).

    eps: (n, 4) element strains [-, 1/m, 1/m, 1/m]; s: (n,) lengths [m].
    Returns a dict with ``E`` (n, 4, 4); for order >= 1 ``dE`` (n, 4, 4, 4),
    ``dE[:, j] = dE/d eps_j``; for order >= 2 ``d2E`` (n, 4, 4, 4, 4),
    ``d2E[:, i, j] = d2E / d eps_i d eps_j``.  With ``direction`` v (n, 4)
    (and order >= 1) also ``dEv = sum_j v_j dE_j`` and ``d2Ev = sum_ij v_i
    v_j d2E_ij``, the first and second directional derivatives.
    """
    eps = np.ascontiguousarray(eps, float).reshape(-1, 4)
    s = np.ascontiguousarray(s, float).ravel()
    n = eps.shape[0]
    directional = direction is not None and order >= 1
    v = (np.ascontiguousarray(direction, float).reshape(-1, 4) if directional
         else _EMPTY2)
    bufs = _exp_buffers(n, order, directional)
    _k.exp_kernel(eps, s, np.arange(n), order, v, *bufs)
    out = dict(E=bufs[0])
    if order >= 1:
        out["dE"] = bufs[1]
    if order >= 2:
        out["d2E"] = bufs[2]
    if directional:
        out["dEv"], out["d2Ev"] = bufs[3], bufs[4]
    return out


_EMPTY2 = np.zeros((0, 4))
_EMPTY3 = np.zeros((0, 4, 3))
_EMPTY44 = np.zeros((0, 4, 4))


def _exp_buffers(n, order, directional):
    """Output arrays of exp_kernel (unused ones empty)."""
    z = np.empty
    return (z((n, 4, 4)),
            z((n, 4, 4, 4)) if order >= 1 else z((0, 4, 4, 4)),
            z((n, 4, 4, 4, 4)) if order >= 2 else z((0, 4, 4, 4, 4)),
            z((n, 4, 4)) if directional else z((0, 4, 4)),
            z((n, 4, 4)) if directional else z((0, 4, 4)))


class Kinematics:
    """Node tree of a :class:`~strainbeam_ros.beam.model.Model`, evaluated for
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
        # Joints: every element has two, its end node (k = e) and its mid
        # node (k = n_e + e), both hanging off its start node.
        # D[n, k] = 1 when node n is joint k's node or downstream of it.
        self.joint_node = np.concatenate([model.elem_end, model.elem_mid]).astype(np.int64)
        self.joint_start = np.concatenate([model.elem_start, model.elem_start]).astype(np.int64)
        self.joint_elem = np.concatenate([np.arange(ne), np.arange(ne)]).astype(np.int64)
        nj = 2 * ne
        joint_of = -np.ones(N, np.int64)
        joint_of[self.joint_node] = np.arange(nj)
        self.joint_of = joint_of
        self.parent64 = parent.astype(np.int64)
        # parent-before-child visiting order (breadth first from the roots,
        # children in node order), the group root of every node and the
        # relation D as index lists (CSR) for the compiled kernels, in one
        # compiled pass without the dense matrix (D, Df, U: on first access)
        (order, self.group_root, self._node_ptr, self._node_joints, self._anc_ptr,
         self._anc_joints) = _k.tree_topology(self.parent64, joint_of, self.joint_start)
        if order.size != N:
            raise ValueError("Kinematics: the member tree has a cycle")
        self.order = order
        self._D = None
        self.ds = model.ds.copy()
        self.s_joint = np.concatenate([self.ds, 0.5 * self.ds])
        self.elem_start = model.elem_start
        self.elem_mid = model.elem_mid
        self.elem_end = model.elem_end
        self.H_clamp = np.ascontiguousarray(self.H_clamp)

    @property
    def D(self) -> np.ndarray:
        """(N, 2 n_e) bool: D[n, k] when node n is joint k's node or
        downstream of it (dense; formed on first access)."""
        if self._D is None:
            D = np.zeros((self.n_nodes, self.joint_node.shape[0]), bool)
            rows = np.repeat(np.arange(self.n_nodes), np.diff(self._node_ptr))
            D[rows, self._node_joints] = True
            self._D = D
        return self._D

    @property
    def Df(self) -> np.ndarray:
        """D as floats (N, 2 n_e)."""
        if getattr(self, "_Df", None) is None:
            self._Df = self.D.astype(float)
        return self._Df

    @property
    def U(self) -> np.ndarray:
        """(2 n_e, 2 n_e) float: U[k, l] = 1 when joint l lies strictly
        upstream of joint k."""
        if getattr(self, "_U", None) is None:
            self._U = self.D[self.joint_start].astype(float)
        return self._U

    def evaluate(self, eps: np.ndarray, order: int = 1, direction=None) -> "KinState":
        """Kinematics at strains ``eps`` (n_e, 4).

        order 0: H only; 1: + what the Jacobian needs (``J`` itself is
        formed lazily on first access; :meth:`KinState.forward` and
        :meth:`KinState.adjoint` apply it without forming it); 2: + second
        strain derivatives (for :meth:`KinState.hessian_contract`).
        ``direction``: a strain rate (n_e, 4) for
        :meth:`KinState.accel_quadratic` (its directional derivatives only).
        """
        eps = np.ascontiguousarray(eps, float).reshape(-1, 4)
        order = max(int(order), 0)
        if direction is not None:
            v = np.ascontiguousarray(direction, float).reshape(-1, 4)
        directional = direction is not None and order >= 1
        K = self.s_joint.shape[0]
        bufs = _exp_buffers(K, order, directional)
        _k.exp_kernel(eps, self.s_joint, self.joint_elem, order, v if directional else _EMPTY2,
                      *bufs)
        N = self.n_nodes
        T = np.empty((N, 4, 4))
        G = np.empty((N, 4, 4))
        H = np.empty((N, 4, 3))
        _k.tree_kernel(self.order, self.parent64, self.joint_of, self.T_static, self.H_clamp,
                       bufs[0], T, G, H)
        st = KinState(self, eps, H, G)
        st.T = T
        st.E = bufs[0]
        if order >= 1:
            st.dE = bufs[1]
        if direction is not None:
            st.direction = v
            if directional:
                st.dEv, st.d2Ev = bufs[3], bufs[4]
        if order >= 2:
            st.d2E = bufs[2]
        return st


class KinState:
    """Kinematics at one strain state.

    H (N, 4, 3): node positions and frames in B; G (N, 4, 4) cumulative
    transfers; T (N, 4, 4) local transfers (H_n = T_n H_parent(n)); J (N,
    4, 3, n_e, 4): J[n, a, c, e, j] = dH_n[a, c] / d eps_{e,j} (the paper's
    J_he), formed on first access; likewise Ginv (2 n_e, 4, 4) = G^-1 of the
    joint nodes, Hs (2 n_e, 4, 3) = H of the joints' start nodes and W (2
    n_e, 4, 4, 3): W[k, j] = G_k^-1 dE_k,j H_start(k), so that
    dH_n / d eps_{e,j} = G_n sum_k D[n, k] W[k, j].
    """

    def __init__(self, kin, eps, H, G, G_out=None):
        self.kin = kin
        self.eps = eps
        self.H = H
        # G None: formed from T on first access (into G_out when given);
        # the compiled residual does not form it (_eom_kernels.rates_kernel)
        self._G = G
        self._G_out = G_out
        self._J = None
        self._W = None

    @property
    def G(self) -> np.ndarray:
        if self._G is None:
            kin = self.kin
            G = np.empty((kin.n_nodes, 4, 4)) if self._G_out is None else self._G_out
            _k.tree_kernel(kin.order, kin.parent64, kin.joint_of, kin.T_static, kin.H_clamp,
                           self.E, self.T, G, np.empty_like(self.H))
            self._G = G
        return self._G

    def _need(self, what, attr="dE"):
        # AttributeError, as reading the missing factors always raised
        # (callers such as constraints._NodeJacobians test for it)
        if not hasattr(self, attr):
            raise AttributeError(f"KinState.{what}: evaluate the state with "
                             f"{'order=2' if attr == 'd2E' else 'order>=1'}")

    def _factors(self):
        if self._W is None:
            self._need("W")
            kin = self.kin
            K = kin.joint_node.shape[0]
            self._Ginv = np.empty((K, 4, 4))
            self._W = np.empty((K, 4, 4, 3))
            _k.w_kernel(kin.joint_node, kin.joint_start, self.G, self.dE, self.H,
                        self._Ginv, self._W)

    @property
    def W(self) -> np.ndarray:
        self._factors()
        return self._W

    @property
    def Ginv(self) -> np.ndarray:
        self._factors()
        return self._Ginv

    @property
    def Hs(self) -> np.ndarray:
        return self.H[self.kin.joint_start]

    @property
    def J(self) -> np.ndarray:
        if self._J is None:
            kin = self.kin
            N, ne = kin.n_nodes, kin.n_elements
            self._J = self.jacobian_rows(np.arange(N)).reshape(N, 4, 3, ne, 4)
        return self._J

    def jacobian_rows(self, nodes) -> np.ndarray:
        """J_he rows (len(nodes), 4, 3, n_s) of the given nodes only (the
        rows of ``J``, taken from it when it is formed): O(n_e) per node
        instead of the whole (N, 4, 3, n_s) Jacobian."""
        nodes = np.ascontiguousarray(nodes, np.int64).ravel()
        kin = self.kin
        if self._J is not None:
            return self._J[nodes].reshape(nodes.size, 4, 3, -1)
        out = np.empty((nodes.size, 4, 3, 4 * kin.n_elements))
        _k.jacobian_kernel(kin._node_ptr, kin._node_joints, kin.joint_elem, self.G, self.W, nodes,
                           out)
        return out

    def J_flat(self) -> np.ndarray:
        """J_he as (N*4*3, n_strains) with row order (node, row, column)."""
        return self.J.reshape(self.kin.n_nodes * 12, -1)

    def forward(self, eps_dot: np.ndarray) -> np.ndarray:
        """J eps' (N, 4, 3) without forming J: the O(N) recursion
        H_n' = T_n H_p' + [n ends joint k] dE_k[eps'] H_start(k)."""
        self._need("forward")
        kin = self.kin
        v = np.ascontiguousarray(eps_dot, float).reshape(-1, 4)
        out = np.empty((kin.n_nodes, 4, 3))
        _k.forward_kernel(kin.order, kin.parent64, kin.joint_of, kin.joint_start, kin.joint_elem,
                          self.T, self.dE, self.H, v, _EMPTY44, _EMPTY44, _EMPTY3,
                          out)
        return out

    velocity = forward

    def adjoint(self, y: np.ndarray) -> np.ndarray:
        """J^T y (n_s,) for node loads y (N, 4, 3) without forming J: the
        subtree loads Y_n = y_n + sum_children T_c^T Y_c (reverse recursion),
        then (J^T y)_{e,j} = sum_k in {end, mid}(e) <Y_node(k), dE_k,j H_start(k)>."""
        self._need("adjoint")
        kin = self.kin
        y = np.ascontiguousarray(y, float).reshape(-1, 4, 3)
        Y = np.empty_like(y)
        r = np.empty(4 * kin.n_elements)
        _k.adjoint_kernel(kin.order, kin.parent64, kin.joint_node, kin.joint_start,
                          kin.joint_elem, self.T, self.dE, self.H, y, Y, r)
        return r

    def accel_quadratic(self, eps_dot=None, Hdot=None) -> np.ndarray:
        """J_he' eps' (N, 4, 3): the part of H'' that is quadratic in the
        strain rate (the second directional derivative of H along eps').
        Exact, O(N) recursion (docs/theory/equations-of-motion.md): out_n = T_n out_p +
        d2E_k[eps', eps'] H_start + 2 dE_k[eps'] H_start'.  The state must
        have been evaluated with ``direction=eps_dot``."""
        kin = self.kin
        v = self.direction
        if eps_dot is not None and not np.array_equal(np.ravel(eps_dot), v.ravel()):
            raise ValueError("accel_quadratic: evaluate the state with direction=eps_dot")
        if Hdot is None:
            Hdot = self.forward(v)
        Hdot = np.ascontiguousarray(Hdot, float).reshape(-1, 4, 3)
        out = np.empty((kin.n_nodes, 4, 3))
        _k.forward_kernel(kin.order, kin.parent64, kin.joint_of, kin.joint_start, kin.joint_elem,
                          self.T, self.dE, self.H, _EMPTY2, self.dEv, self.d2Ev, Hdot, out)
        return out

    def hessian_contract(self, f: np.ndarray) -> np.ndarray:
        """K_H[i, j] = sum_n <f_n, d2 H_n / d eps_i d eps_j> for fixed node
        loads f (N, 4, 3); needs order >= 2.  This is the load ("geometric")
        stiffness of loads that do work on H (n_s, n_s, symmetric)."""
        self._need("hessian_contract", "d2E")
        kin = self.kin
        f = np.ascontiguousarray(f, float).reshape(-1, 4, 3)
        ns = 4 * kin.n_elements
        Kh = np.empty((ns, ns))
        _k.hessian_kernel(kin.order, kin.parent64, kin.joint_node, kin.joint_start,
                          kin.joint_elem, kin._anc_ptr, kin._anc_joints, self.T, self.G,
                          self.dE, self.d2E, self.H, self.W, f, np.empty_like(f), Kh)
        return Kh


def undeformed_H(model) -> np.ndarray:
    """(N, 4, 3) node positions H[:, 0] [m] and axes rows H[:, 1:] of
    ``model`` at its initial strain eps0, body frame B (the reference of
    displacements)."""
    return Kinematics(model).evaluate(np.asarray(model.eps0, float).reshape(-1, 4),
                                      order=0).H
