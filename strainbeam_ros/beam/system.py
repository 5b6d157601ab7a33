"""The discrete system of Eq. 68: mass, stiffness, damping and loads.

``BeamSystem`` assembles the constant matrices once (paper Eqs. 14-24 and
docs/theory/equations-of-motion.md) and evaluates, at any state, the generalized load
``R_F`` with its exact strain derivative (the load stiffness) and the
inertia terms ``M_FF eps''`` and ``C_FF eps'``.  No time integration or
iteration lives here; the analyses (static, modal, transient) call it.

Conventions: strains and generalized forces are flat vectors of length
``n_s = 4 n_e``; ``f`` arrays (N, 4, 3) are the loads conjugate to the node
matrix ``H`` (its virtual work is ``sum_n <f_n, dH_n>``).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import _eom_kernels as _eom
from . import _kernels as _k
from .kinematics import Kinematics
from .loads import LoadSet

#: consistent linear-interpolation weights of the three nodes of an
#: element (paper Eqs. 15, 20, 22), times ds/2
_B3 = np.array([[1 / 3, 1 / 6, 0.0], [1 / 6, 2 / 3, 1 / 6], [0.0, 1 / 6, 1 / 3]])
_ROW3 = _B3.sum(axis=1)          # (1/2, 1, 1/2): nodal weights of a uniform load


class BeamSystem:
    """Constant matrices and state-dependent terms of one model.

    Attributes (SI): ``K`` (n_s, n_s) block-diagonal stiffness ``k ds``;
    ``C`` (n_s, n_s) damping ``alpha k ds``; ``eps0`` (n_s,) stress-free
    strain; ``M4`` sparse (4N, 4N) mass acting on H (each entry times I_3); ``Nw``
    (N, 4) gravity weights (so that the gravity load is ``Nw[:, :, None] *
    g``); ``g`` (3,) gravity acceleration in B [m/s^2].
    """

    def __init__(self, model):
        self.model = model
        self.kin = Kinematics(model)
        N, ne = model.n_nodes, model.n_elements
        self.N, self.ne, self.ns = N, ne, 4 * ne
        ds = model.ds
        nodes3 = np.stack([model.elem_start, model.elem_mid, model.elem_end], axis=1)
        self.nodes3 = nodes3
        # section matrices once per distinct section (a member of n equal
        # elements usually holds one Section object n times)
        uniq, inv = {}, np.empty(ne, np.int64)
        for e, sec in enumerate(model.sections):
            inv[e] = uniq.setdefault(id(sec), (len(uniq), sec))[0]
        usecs = [sec for _, sec in uniq.values()]
        # stiffness and damping (Eq. 14)
        kblocks = np.stack([sec.stiffness for sec in usecs])[inv] * ds[:, None, None]
        alpha = np.array([sec.damping for sec in usecs])[inv]
        # the element blocks for the compiled residual; the dense matrices
        # for the tangents and the linear analyses
        self.Kb = np.ascontiguousarray(kblocks)
        self.Cb = np.ascontiguousarray(kblocks * alpha[:, None, None])
        self.K = _block_diag(self.Kb)
        self.C = _block_diag(self.Cb)
        self.has_damping = bool(np.any(alpha > 0))
        self.eps0 = np.ascontiguousarray(model.eps0, float).ravel()
        # mass (Eq. 15) and gravity (Eq. 20): node-level 4x4 blocks
        Mcs = np.stack([sec.mass_matrix() for sec in usecs])[inv]           # (ne,4,4)
        Ncs = np.stack([sec.gravity_matrix() for sec in usecs])[inv]        # (ne,4)
        # the 4x4 blocks of every node pair (p, q) of every element with a
        # non-zero weight, (p, q) outer and the element inner (the order the
        # duplicates of shared nodes are summed in)
        pq = np.array([(p, q) for p in range(3) for q in range(3) if _B3[p, q]])
        w = 0.5 * ds[None, :] * _B3[pq[:, 0], pq[:, 1]][:, None]              # (npq, ne)
        blk = Mcs[None] * w[:, :, None, None]                                   # (npq, ne, 4, 4)
        r = 4 * nodes3[:, pq[:, 0]].T[:, :, None, None] + np.arange(4)[None, None, :, None]
        c = 4 * nodes3[:, pq[:, 1]].T[:, :, None, None] + np.arange(4)[None, None, None, :]
        rows = [np.broadcast_to(r, blk.shape).ravel()]
        cols = [np.broadcast_to(c, blk.shape).ravel()]
        vals = [blk.ravel()]
        Nw = np.zeros((N, 4))
        np.add.at(Nw, nodes3.ravel(),
                  (0.5 * ds[:, None, None] * _ROW3[None, :, None] * Ncs[:, None, :]).reshape(-1, 4))
        for lm in model.lumped_masses:
            m, r = lm.mass, np.asarray(lm.cg, float)
            Jc = np.asarray(lm.inertia, float)
            S = m * np.outer(r, r) + 0.5 * np.trace(Jc) * np.eye(3) - Jc
            blk = np.block([[np.array([[m]]), m * r[None, :]], [m * r[:, None], S]])
            n = lm.node
            rr, cc = np.meshgrid(4 * n + np.arange(4), 4 * n + np.arange(4), indexing="ij")
            rows.append(rr.ravel())
            cols.append(cc.ravel())
            vals.append(blk.ravel())
            Nw[n] += np.concatenate([[m], m * r])
        M4 = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                           shape=(4 * N, 4 * N)).tocsr()
        M4.sum_duplicates()
        # the blocks' exact zeros (a section without mass offset or with
        # a diagonal inertia holds 12 of 16; 75-80 % of the entries of the
        # Table 1 beam and the default wing) out of every product: the
        # same sums, a quarter of the work
        M4.eliminate_zeros()
        self.M4 = M4
        # the same CSR arrays with one index type for the compiled product
        self._M4_csr = (M4.indptr.astype(np.int64), M4.indices.astype(np.int64),
                        np.ascontiguousarray(M4.data, float))
        self.Nw = Nw
        self.g = np.asarray(model.gravity, float)
        self.f_gravity = Nw[:, :, None] * self.g[None, None, :]
        # nodal weights [m] of a uniform distributed load, per element
        self.elem_node_w = 0.5 * ds[:, None] * _ROW3[None, :]
        self._dist_cache = {}
        # air loads when the model has an 'aero' block: the spec
        # (strainbeam_ros.aero.AeroSpec) builds its AeroModel, so the beam
        # layer never imports the aerodynamics (strainbeam_ros/aero/__init__.py)
        self.aero = None
        if getattr(model, "aero", None) is not None:
            self.aero = model.aero.build(model)

    # ------------------------------------------------------------------
    #: relative size (to the largest, after scaling each strain by its own
    #: diagonal entry) below which an eigenvalue of M_FF counts as zero
    MASS_RTOL = 1e-12

    @property
    def has_mass(self) -> bool:
        """False when the model carries no mass or inertia at all (every
        section massless, no lumped masses): only statics can solve it."""
        return bool(self.M4.nnz) and float(np.abs(self.M4.data).max()) > 0.0

    def require_mass(self, analysis: str):
        """Refuse a dynamic ``analysis`` of a model with no mass at all with
        a ModelError naming the model file (statics needs no mass)."""
        from ..errors import ModelError
        if not self.has_mass:
            raise ModelError(self.model.source, "members",
                             f"the model carries no mass at all (every section has "
                             f"mass_per_length 0 and zero inertia, and there are no lumped "
                             f"masses): a {analysis} needs mass; a static analysis does not")

    def mass_null_space(self, MFF: np.ndarray) -> np.ndarray:
        """(n_s, k) orthonormal basis of the strain rates that move no mass
        (the null space of M_FF), empty (n_s, 0) when M_FF is regular.

        Stick models condensed from finite elements carry their inertia in
        a few lumped masses on massless elements: the strains of those
        elements beyond the inertial degrees of freedom are quasi-static.
        Each strain is scaled by its own diagonal entry first so that
        units (m vs rad) do not hide or fake a null direction."""
        d = np.sqrt(np.abs(np.diag(MFF)))
        big = d.max() if d.size else 0.0
        d = np.where(d > 1e-150 * max(big, 1e-300), d, 1.0)
        w, V = np.linalg.eigh(0.5 * (MFF + MFF.T) / np.outer(d, d))
        top = max(float(w[-1]), 1e-300)
        null = w <= self.MASS_RTOL * top
        if not np.any(null):
            return np.zeros((MFF.shape[0], 0))
        # back to unscaled strains: the null space of D^-1 M D^-1 is D times
        # that of M, so Z = D^-1 V_null, re-orthonormalized
        Z, _ = np.linalg.qr(V[:, null] / d[:, None])
        return Z

    def M_FF(self, st) -> np.ndarray:
        """Generalized mass J_he^T M J_he (n_s, n_s), by composite-body
        recursion over the node tree without forming J (O(n^2), the size
        of the result, instead of the dense O(n^3) product; see
        :func:`._kernels.mass_matrix_kernel`)."""
        kin = self.kin
        out = np.empty((self.ns, self.ns))
        _k.mass_matrix_kernel(kin.order, kin.parent64, kin.joint_node, kin.joint_start,
                              kin.joint_elem, kin._anc_ptr, kin._anc_joints, *self._M4_csr,
                              st.G, st.W, np.empty((self.N, 4, 4)), out)
        return out

    def mass_times(self, acc_nodes: np.ndarray) -> np.ndarray:
        """M H'' as node loads (N, 4, 3) (compiled CSR product: scipy's
        sparse product costs tens of microseconds per call at this size)."""
        X = np.ascontiguousarray(acc_nodes, float).reshape(4 * self.N, 3)
        out = np.empty((4 * self.N, 3))
        _k.csr_matmul(*self._M4_csr, X, out)
        return out.reshape(-1, 4, 3)

    def kinetic_energy(self, st, eps_dot) -> float:
        Hd = st.velocity(eps_dot).reshape(4 * self.N, 3)
        return 0.5 * float(np.sum(Hd * (self.M4 @ Hd)))

    def strain_energy(self, eps) -> float:
        d = np.ravel(eps) - self.eps0
        return 0.5 * float(d @ (self.K @ d))

    def gravity_potential(self, st) -> float:
        """V_g = -sum <N g, H> [J]: the generalized gravity force is -dV/d eps."""
        return -float(np.sum(self.f_gravity * st.H))

    # ------------------------------------------------------------------
    def node_loads(self, loads: LoadSet, t: float):
        """Per-node load intensities at time t: dead force (N,3), dead
        moment (N,3) in B and follower force and moment (N,3) in the local
        frame.  Distributed loads become consistent nodal loads."""
        Fd, Md, Ff, Mf = np.zeros((4, self.N, 3))
        if loads is None:
            return Fd, Md, Ff, Mf
        for pl in loads.point:
            sc = pl.signal(t)
            if sc == 0.0:
                continue
            F, Mo = (Ff, Mf) if pl.follower else (Fd, Md)
            F[pl.node] += sc * np.asarray(pl.force, float)
            Mo[pl.node] += sc * np.asarray(pl.moment, float)
        for dl in loads.distributed:
            sc = dl.signal(t)
            if sc == 0.0:
                continue
            nodes, w = self._dist_weights(dl.member, dl.s_range)
            F, Mo = (Ff, Mf) if dl.follower else (Fd, Md)
            np.add.at(F, nodes, sc * w[:, None] * np.asarray(dl.force, float)[None, :])
            np.add.at(Mo, nodes, sc * w[:, None] * np.asarray(dl.moment, float)[None, :])
        return Fd, Md, Ff, Mf

    def _dist_weights(self, member, s_range):
        key = (member, None if s_range is None else tuple(s_range))
        if key not in self._dist_cache:
            model = self.model
            els = model.member_elements(member)
            if s_range is not None:
                s0 = model.node_s[model.elem_start[els]]
                s1 = model.node_s[model.elem_end[els]]
                mid = 0.5 * (s0 + s1)
                lo, hi = sorted(s_range)
                els = els[(mid >= lo) & (mid <= hi)]
            nodes = self.nodes3[els].ravel()
            w = self.elem_node_w[els].ravel()
            self._dist_cache[key] = (nodes, w)
        return self._dist_cache[key]

    def node_load_matrix(self, st, loads: LoadSet, t: float):
        """f (N, 4, 3): gravity, point and distributed loads as loads
        conjugate to H at the state ``st`` (follower components turned with
        the nodes), plus the per-node intensities (Fd, Md, Ff, Mf, mu)."""
        Fd, Md, Ff, Mf = self.node_loads(loads, t)
        f = np.empty((self.N, 4, 3))
        _eom.applied_loads(np.ascontiguousarray(st.H), self.f_gravity, Fd, Md, Ff, Mf, f)
        # the local moment components (for the load stiffness)
        mu = Mf + (st.H[:, 1:] * Md[:, None, :]).sum(axis=2) if Md.any() else Mf
        return f, (Fd, Md, Ff, Mf, mu)

    def external_force(self, st, loads: LoadSet, t: float, tangent: bool = False):
        """Generalized external load R_ext (n_s,) = J^T f(H) (gravity plus
        point and distributed loads; paper R_F without the K eps0 term) and,
        with ``tangent``, its exact derivative dR_ext/d eps (n_s, n_s;
        needs ``st`` of order 2).  Returns (R, dR or None, f)."""
        f, (Fd, Md, Ff, Mf, mu) = self.node_load_matrix(st, loads, t)
        W = st.H[:, 1:]
        R = st.adjoint(f)
        if not tangent:
            return R, None, f
        dR = st.hessian_contract(f)
        # loads that turn with the nodes (follower forces, any moment): their
        # f depends on H, d f = (df/dH) J; only the loaded nodes' J rows
        if not (Ff.any() or Mf.any() or Md.any()):
            return R, dR, f
        live = np.flatnonzero(np.any(Ff != 0, 1) | np.any(Mf != 0, 1) | np.any(Md != 0, 1))
        if live.size:
            ns = self.ns
            Jl = st.jacobian_rows(live)                  # (nl, 4, 3, ns)
            dW = Jl[:, 1:]                               # (nl, 3, 3, ns)
            Wl = W[live]
            df = np.zeros_like(Jl)
            df[:, 0] = np.einsum("ni,nics->ncs", Ff[live], dW)
            dmu = np.einsum("nics,nc->nis", dW, Md[live])
            mul = mu[live]
            df[:, 1] = dmu[:, 2, None, :] * Wl[:, 1, :, None] + mul[:, 2, None, None] * dW[:, 1]
            df[:, 2] = dmu[:, 0, None, :] * Wl[:, 2, :, None] + mul[:, 0, None, None] * dW[:, 2]
            df[:, 3] = dmu[:, 1, None, :] * Wl[:, 0, :, None] + mul[:, 1, None, None] * dW[:, 0]
            # sum over (node, a, c) of J^T df: one BLAS product
            dR = dR + Jl.reshape(-1, ns).T @ df.reshape(-1, ns)
        return R, dR, f

    def internal_force(self, eps, eps_dot=None) -> np.ndarray:
        """K (eps - eps0) + C eps' (n_s,) (the compiled element-block
        product: the dense K is block diagonal)."""
        q = np.ascontiguousarray(eps, float).ravel()
        damped = eps_dot is not None and self.has_damping
        v = np.ascontiguousarray(eps_dot, float).ravel() if damped else q
        out = np.empty(self.ns)
        _eom.elastic_force(self.Kb, self.Cb, damped, self.eps0, q, v, out)
        return out


def _block_diag(blocks: np.ndarray) -> np.ndarray:
    """Dense block-diagonal matrix of blocks (n, b, b)."""
    n, b, _ = blocks.shape
    out = np.zeros((n, b, n, b))
    i = np.arange(n)
    out[i, :, i, :] = blocks
    return out.reshape(n * b, n * b)
