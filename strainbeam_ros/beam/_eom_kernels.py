"""Compiled (numba) kernels of the equation of motion (Eq. 68).

The only implementation of the residual of one state,

    r = J^T (M (J qdd + J' qd + H_b) - f(H)) + K (q - eps0) + C qd,

(docs/theory/equations-of-motion.md; H_b the body-motion acceleration of
beam/body_motion.py, f the applied loads of ``BeamSystem.node_load_matrix``)
and of the Newton iterations of one generalized-alpha step of an
unconstrained structural model (beam/transient.py).  Both are built from
the kinematics kernels of :mod:`._kernels`; compiling the whole chain
makes a residual evaluation one call (a few microseconds of dispatch)
instead of a dozen, and a whole step one or two calls.

The residual is split in two stages so that the aeroelastic path can put
the air loads (computed in Python from the node rates) between them:
``rates_kernel`` (kinematics, H', relative H'') and ``loads_kernel`` (body
acceleration, applied loads, inertia, the adjoint pass and the elastic
forces); ``newton_kernel`` calls the two in sequence, and :meth:`Eom.rates` and
:meth:`Eom.finish` run them for the Python loop.  :class:`Eom` holds
one system's constant kernel arguments and buffers for the stepper.

The Newton loop's constants (tangent refresh, a-posteriori acceptance,
round-off floor) are arguments of ``newton_kernel``, taken from the policy
of beam/newton.py (``NewtonPolicy.compiled_args``) so that the compiled and
the Python loop cannot drift apart; the triangular solves are those of
beam/linalg.py.
"""

from __future__ import annotations

import numpy as np

from . import _kernels as _k
from .kinematics import KinState
from .linalg import lu_solve_kernel

_jit = _k._jit

#: status codes of newton_kernel
ACCEPTED = 0          # residual below tol at the iterate (buffers hold it)
ACCEPTED_RATE = 1     # accepted a posteriori (contraction); buffers are stale
NEED_TANGENT = 2      # refactor the iteration matrix at the iterate, then resume
NON_FINITE = 3
NOT_CONVERGED = 4


@_jit
def rates_kernel(order, parent, joint_of, joint_start, emap, Tstat, H_clamp, s_joint,
                 q, v, qdd, E, dE, dEv, d2Ev, T, G, H, Hd, acc, tmp):
    """Kinematics along the rate and node rates at strains q, rates v and
    accelerations qdd (flat (n_s,)): E, dE, dEv, d2Ev (joints), T, H
    (nodes), Hd = J v and acc = J qdd + J' v (N, 4, 3) [m/s, m/s^2, B], in
    two passes over the tree after the element exponentials.  G and
    ``tmp`` (N, 4, 3) are not written: the residual never reads the
    cumulative transfers (a KinState on these buffers forms G when asked,
    Eom.state), and the two forward recursions of acc are one pass."""
    ne = q.shape[0] // 4
    q2 = q.reshape((ne, 4))
    v2 = v.reshape((ne, 4))
    a2 = qdd.reshape((ne, 4))
    e44 = np.zeros((0, 4, 4))
    e3 = np.zeros((0, 4, 3))
    _k.exp_kernel(q2, s_joint, emap, 1, v2, E, dE, np.zeros((0, 4, 4, 4, 4)), dEv, d2Ev)
    _k.tree_kernel(order, parent, joint_of, Tstat, H_clamp, E, T, e44, H)
    _k.forward_kernel(order, parent, joint_of, joint_start, emap, T, dE, H, v2, dEv, e44, e3, Hd)
    _k.forward_kernel(order, parent, joint_of, joint_start, emap, T, dE, H, a2, dEv, d2Ev, Hd,
                      acc)


@_jit
def applied_loads(H, f_grav, Fd, Md, Ff, Mf, f):
    """f (N, 4, 3): gravity, dead force and moment (B) and follower force
    and moment (node frame) as loads conjugate to H (the same sums as
    ``BeamSystem.node_load_matrix``)."""
    for n in range(H.shape[0]):
        mu0 = Mf[n, 0]
        mu1 = Mf[n, 1]
        mu2 = Mf[n, 2]
        m0 = 0.0
        m1 = 0.0
        m2 = 0.0
        for c in range(3):
            m0 += H[n, 1, c] * Md[n, c]
            m1 += H[n, 2, c] * Md[n, c]
            m2 += H[n, 3, c] * Md[n, c]
        mu0 += m0
        mu1 += m1
        mu2 += m2
        for c in range(3):
            fol = Ff[n, 0] * H[n, 1, c] + Ff[n, 1] * H[n, 2, c] + Ff[n, 2] * H[n, 3, c]
            f[n, 0, c] = f_grav[n, 0, c] + Fd[n, c] + fol
            f[n, 1, c] = f_grav[n, 1, c] + mu2 * H[n, 2, c]
            f[n, 2, c] = f_grav[n, 2, c] + mu0 * H[n, 3, c]
            f[n, 3, c] = f_grav[n, 3, c] + mu1 * H[n, 1, c]


@_jit
def body_acc_kernel(H, Hd, P, Om, a0, out):
    """H_b (N, 4, 3) [m/s^2]: the body-motion part of the inertial
    acceleration of every node row, H P^T + 2 H' Omega^T plus a0 on the
    position rows (beam/body_motion.py; Om = 0 without rotation)."""
    for n in range(H.shape[0]):
        for a in range(4):
            for b in range(3):
                hb = 0.0
                for c in range(3):
                    hb += H[n, a, c] * P[b, c]
                cor = 0.0
                for c in range(3):
                    cor += Hd[n, a, c] * Om[b, c]
                hb += 2.0 * cor
                if a == 0:
                    hb += a0[b]
                out[n, a, b] = hb


@_jit
def elastic_force(Kb, Cb, damped, eps0, q, v, out):
    """K (q - eps0) + C v (n_s,) with the element blocks Kb, Cb (n_e, 4, 4)."""
    for e in range(Kb.shape[0]):
        for i in range(4):
            fi = 0.0
            for j in range(4):
                fi += Kb[e, i, j] * (q[4 * e + j] - eps0[4 * e + j])
            if damped:
                for j in range(4):
                    fi += Cb[e, i, j] * v[4 * e + j]
            out[4 * e + i] = fi


@_jit
def loads_kernel(order, parent, joint_node, joint_start, emap, T, dE, H, Hd, acc,
                 f_grav, Fd, Md, Ff, Mf, f_extra, body_on, P, Om, a0,
                 m_indptr, m_indices, m_data, Kb, Cb, damped, eps0, q, v,
                 acct, f, inert, Y, r):
    """Second stage of the residual: acct = acc + H_b (body motion: H P^T +
    2 H' Omega^T, plus a0 on the position rows), f = applied loads (+
    f_extra, (N, 4, 3) or empty: the air loads), inert = M acct, and r =
    J^T (inert - f) + K (q - eps0) + C v.  Returns the force scale max(|inert|,
    |f|, |K (q - eps0) + C v|)."""
    N = H.shape[0]
    applied_loads(H, f_grav, Fd, Md, Ff, Mf, f)
    if f_extra.shape[0] > 0:
        for n in range(N):
            for a in range(4):
                for c in range(3):
                    f[n, a, c] += f_extra[n, a, c]
    if body_on:
        body_acc_kernel(H, Hd, P, Om, a0, acct)
        for n in range(N):
            for a in range(4):
                for c in range(3):
                    acct[n, a, c] += acc[n, a, c]
    else:
        for n in range(N):
            for a in range(4):
                for c in range(3):
                    acct[n, a, c] = acc[n, a, c]
    _k.csr_matmul(m_indptr, m_indices, m_data, acct.reshape((4 * N, 3)),
                  inert.reshape((4 * N, 3)))
    big = 1e-300
    for n in range(N):
        for a in range(4):
            for c in range(3):
                x = inert[n, a, c]
                y = f[n, a, c]
                if abs(x) > big:
                    big = abs(x)
                if abs(y) > big:
                    big = abs(y)
                Y[n, a, c] = x - y
    _k.adjoint_kernel(order, parent, joint_node, joint_start, emap, T, dE, H, Y, Y, r)
    fint = np.empty(q.shape[0])
    elastic_force(Kb, Cb, damped, eps0, q, v, fint)
    for i in range(q.shape[0]):
        if abs(fint[i]) > big:
            big = abs(fint[i])
        r[i] += fint[i]
    return big


@_jit
def newton_kernel(order, parent, joint_of, joint_node, joint_start, emap, Tstat, H_clamp,
                  s_joint, f_grav, Fd, Md, Ff, Mf, body_on, P, Om, a0,
                  m_indptr, m_indices, m_data, Kb, Cb, damped, eps0,
                  q, v, qdd, lu, piv, kind, has_lu, bp, gp, tol, max_iter,
                  refresh_rate, accept_rate, accept_margin, step_floor, info, resume,
                  E, dE, dEv, d2Ev, T, G, H, Hd, acc, tmp, acct, f, inert, Y, r, d):
    """Modified-Newton iterations of one generalized-alpha step (the loop of
    ``Transient._step`` for an unconstrained structural model; see there).

    q, v, qdd (n_s,): the iterate, updated in place (strain, rate,
    acceleration move together: dq, gp dq, bp dq).  lu, piv, kind: the
    factored iteration matrix (linalg.lu_solve_kernel; used when has_lu).
    refresh_rate, accept_rate, accept_margin, step_floor: the Newton policy
    (beam/newton.py, NewtonPolicy.compiled_args).  info float64[6]: iteration
    number, rel, rel_prev, fresh (1: factored in this step), rate, scale;
    read on resume (the call after NEED_TANGENT: r holds the residual at
    q), written on return.  Returns a status code (module constants)."""
    ns = q.shape[0]
    it = int(info[0])
    rel = info[1]
    rel_prev = info[2]
    fresh = info[3] > 0.0
    rate = info[4]
    skip = resume
    e4 = np.zeros((0, 4, 3))
    while it <= max_iter:
        if not skip:
            rates_kernel(order, parent, joint_of, joint_start, emap, Tstat, H_clamp, s_joint,
                         q, v, qdd, E, dE, dEv, d2Ev, T, G, H, Hd, acc, tmp)
            scale = loads_kernel(order, parent, joint_node, joint_start, emap, T, dE, H, Hd,
                                 acc, f_grav, Fd, Md, Ff, Mf, e4, body_on, P, Om, a0,
                                 m_indptr, m_indices, m_data, Kb, Cb, damped, eps0, q, v,
                                 acct, f, inert, Y, r)
            info[5] = scale
            rmax = 0.0
            finite = True
            for i in range(ns):
                x = r[i]
                if not np.isfinite(x):
                    finite = False
                    break
                if abs(x) > rmax:
                    rmax = abs(x)
            if not finite:
                info[0] = it
                return NON_FINITE
            rel = rmax / scale          # newton.step_residual
            if rel < tol:
                info[0] = it
                info[1] = rel
                return ACCEPTED
            rate = rel / rel_prev
            if not has_lu or (rate > refresh_rate and not fresh):
                info[0] = it
                info[1] = rel
                info[2] = rel_prev
                info[4] = rate
                return NEED_TANGENT
        else:
            fresh = True
        skip = False
        rel_prev = rel
        # (kind 3: the articulated O(n) factors of beam/articulated.py)
        lu_solve_kernel(lu, piv, kind, r, d)
        dmax = 0.0
        qmax = 1e-300
        for i in range(ns):
            di = -d[i]
            q[i] += di
            v[i] += gp * di
            qdd[i] += bp * di
            if abs(di) > dmax:
                dmax = abs(di)
            if abs(q[i]) > qmax:
                qmax = abs(q[i])
        if it > 1:
            if ((rate < accept_rate and rate * rel < accept_margin * tol)
                    or dmax <= step_floor * qmax):
                info[0] = it
                info[1] = rel
                return ACCEPTED_RATE
        it += 1
    info[0] = max_iter
    info[1] = rel
    return NOT_CONVERGED


@_jit
def predict_kernel(q, v, a, qdd, qdd_prev, extrapolate, h, am, af, gamma, beta, q1, v1, qdd1):
    """Generalized-alpha predictor (beam/transient.py): the acceleration
    extrapolated linearly from the last two steps (``extrapolate``) or held,
    then q1, v1 from the Newmark formulas with the auxiliary acceleration
    a1 = (af qdd + (1 - af) qdd1 - am a) / (1 - am)."""
    c = h * h
    for i in range(q.shape[0]):
        x = 2.0 * qdd[i] - qdd_prev[i] if extrapolate else qdd[i]
        a1 = (af * qdd[i] - am * a[i] + (1.0 - af) * x) / (1.0 - am)
        qdd1[i] = x
        q1[i] = q[i] + h * v[i] + c * ((0.5 - beta) * a[i] + beta * a1)
        v1[i] = v[i] + h * ((1.0 - gamma) * a[i] + gamma * a1)


@_jit
def alpha_rate_kernel(af, am, x_n, b_n, x1, out):
    """out = (af x_n - am b_n + (1 - af) x1) / (1 - am): the auxiliary
    variable (a of the accelerations, b of the inflow rates) of
    generalized-alpha at the new step."""
    for i in range(out.shape[0]):
        out[i] = (af * x_n[i] - am * b_n[i] + (1.0 - af) * x1[i]) / (1.0 - am)


# ------------------------------------------------------------ Python side
#: no extra node loads (Eom.finish)
EMPTY_F = np.zeros((0, 4, 3))


class Eom:
    """The compiled residual of one system (beam/_eom_kernels.py): the
    kernels' constant arguments, fresh state buffers, the load terms at a
    time, and a KinState wrapping the buffers of an evaluation."""

    def __init__(self, sys):
        kin = sys.kin
        self.sys, self.kin = sys, kin
        self.rates_topo = (kin.order, kin.parent64, kin.joint_of, kin.joint_start,
                           kin.joint_elem, kin.T_static, kin.H_clamp, kin.s_joint)
        self.loads_topo = (kin.order, kin.parent64, kin.joint_node, kin.joint_start,
                           kin.joint_elem)
        self.newton_topo = (kin.order, kin.parent64, kin.joint_of, kin.joint_node,
                            kin.joint_start, kin.joint_elem, kin.T_static, kin.H_clamp,
                            kin.s_joint)
        self.mass = (*sys._M4_csr, sys.Kb, sys.Cb, bool(sys.has_damping), sys.eps0)
        self._zero33 = np.zeros((3, 3))
        self._zero3 = np.zeros(3)

    def buffers(self):
        """E, dE, dEv, d2Ev (joints), T, G, H, Hd, acc, tmp, acct, f,
        inert, Y (nodes), r (n_s,): new arrays every time, so that a
        KinState may keep them."""
        K, N = self.kin.joint_node.shape[0], self.sys.N
        e = np.empty
        return (e((K, 4, 4)), e((K, 4, 4, 4)), e((K, 4, 4)), e((K, 4, 4)),
                e((N, 4, 4)), e((N, 4, 4)), e((N, 4, 3)), e((N, 4, 3)), e((N, 4, 3)),
                e((N, 4, 3)), e((N, 4, 3)), e((N, 4, 3)), e((N, 4, 3)), e((N, 4, 3)),
                e(self.sys.ns))

    def load_terms(self, loads, t, body):
        """(f_gravity, Fd, Md, Ff, Mf, body_on, P, Omega, a0) at time t [s]
        for the kernels (body: a BodyState or None)."""
        Fd, Md, Ff, Mf = self.sys.node_loads(loads, t)
        if body is None:
            return (self.sys.f_gravity, Fd, Md, Ff, Mf, False, self._zero33, self._zero33,
                    self._zero3)
        return (self.sys.f_gravity, Fd, Md, Ff, Mf, True, np.ascontiguousarray(body.P),
                np.ascontiguousarray(body.Omega), np.asarray(body.a, float))

    def state(self, q, v, bufs):
        """KinState (order 1 along v) on the buffers of an evaluation at q."""
        E, dE, dEv, d2Ev, T, G, H = bufs[:7]
        # G: formed on first use, into the set's buffer (rates_kernel
        # leaves it unwritten)
        st = KinState(self.kin, q.reshape(-1, 4), H, None, G_out=G)
        st.T, st.E, st.dE = T, E, dE
        st.direction, st.dEv, st.d2Ev = v.reshape(-1, 4), dEv, d2Ev
        return st

    def rates(self, q, v, qdd, bufs):
        """Kinematics and node rates at (q, v, qdd) into bufs; returns
        (st, Hd, acc relative to B)."""
        rates_kernel(*self.rates_topo, q, v, qdd, *bufs[:10])
        return self.state(q, v, bufs), bufs[7], bufs[8]

    def finish(self, q, v, terms, bufs, f_extra=EMPTY_F):
        """The residual's second stage (after rates): returns (r, scale);
        bufs then hold acct (with the body motion), f (applied loads incl.
        f_extra) and inert = M acct."""
        E, dE, dEv, d2Ev, T, G, H, Hd, acc, tmp, acct, f, inert, Y, r = bufs
        scale = loads_kernel(*self.loads_topo, T, dE, H, Hd, acc, *terms[:5], f_extra,
                                  *terms[5:], *self.mass, q, v, acct, f, inert, Y, r)
        return r, scale
