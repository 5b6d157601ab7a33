"""Compiled (numba) Newton iterations of one aeroelastic generalized-alpha
step (beam/transient.py; docs/theory/time-integration.md Secs. 2-3).

The iteration of ``Transient._step`` for a model with air loads in
prescribed motion, in one call: per iterate the structural residual's two
stages (:func:`~strainbeam_ros.beam._eom_kernels.rates_kernel` and
:func:`~strainbeam_ros.beam._eom_kernels.loads_kernel`) with the strip
loads of :func:`._kernels.strip_loads` between them (gathered at the strip
nodes, scattered back as node loads), the Peters inflow rows ``mu' -
mu'_model`` of the unsteady strips, the relative residual, the
modified-Newton test for a tangent refresh and the correction by the
condensed coupled solve (:func:`~strainbeam_ros.beam.linalg.condensed_solve_kernel`).
It composes those kernels, the only implementations of the formulas; what
is here is the loop (its constants: beam/newton.py's policy).

Two things the kernel cannot do return to Python and resume:
``NEED_TANGENT`` (refactor the coupled iteration matrix at the iterate,
beam/aero_step.py; on resume info[3] > 0 when that matrix may not be
refreshed again in this step) and ``NEED_GUST`` (a gust field is a Python
callable of the strip positions: after the kinematics of every iterate the
caller evaluates it at ``Hs[:, 0]`` into ``vg``, ``vgd``).  ``stage``
(info[6]) says where to resume: 0 a new iterate, 1 after a refresh (the
residual ``rr`` is that of the current iterate), 2 after a gust
evaluation (kinematics done, strip loads next).
"""

from __future__ import annotations

import numpy as np

from ..beam._eom_kernels import (ACCEPTED, NEED_TANGENT, NON_FINITE, NOT_CONVERGED,
                                 loads_kernel, rates_kernel)
from ..beam._kernels import _jit
from ..beam.linalg import condensed_solve_kernel
from ._kernels import scatter_add, strip_loads

#: status: evaluate the gust at the strips' positions Hs[:, 0], then resume
NEED_GUST = 5

__all__ = ["aero_newton_kernel", "ACCEPTED", "NEED_TANGENT", "NEED_GUST", "NON_FINITE",
           "NOT_CONVERGED"]


@_jit
def _save(info, it, rel, rel_prev, fresh, rate, stage):
    """The loop state into info (aero_newton_kernel) before a return."""
    info[0] = it
    info[1] = rel
    info[2] = rel_prev
    info[3] = 1.0 if fresh else 0.0
    info[4] = rate
    info[6] = stage


@_jit
def aero_newton_kernel(order, parent, joint_of, joint_node, joint_start, emap, Tstat, H_clamp,
                       s_joint, f_grav, Fd, Md, Ff, Mf, body_on, P, Om, a0,
                       m_indptr, m_indices, m_data, Kb, Cb, damped, eps0,
                       nodes, ss, Ps, cld, cmd, air, pet, Ainv, h_inf, rho, delta, gust_on,
                       q, v, qdd, mu, mud, lu, piv, kind, Dinv, G, DinvW, rptr, rlo, rhi,
                       has_lu,
                       bp, gp, cmu, vb, smu_floor, tol, max_iter, refresh_rate, info,
                       E, dE, dEv, d2Ev, T, Gb, H, Hd, acc, tmp, acct, f, inert, Y, r,
                       Hs, Hds, accs, vg, vgd, fs, mudm, det, fa, rr, y):
    """Modified-Newton iterations of one aeroelastic step (module docstring).

    Structure arguments as ``_eom_kernels.newton_kernel`` (``Gb``: its G
    buffer); strips: ``nodes`` (n,) their nodes, ``ss`` the unsteady ones
    (rows of mu with states), ``Ps, cld, cmd, air, pet, Ainv, h_inf, rho``
    the strip constants of :func:`._kernels.strip_loads`, ``delta`` (n_flaps,)
    [rad] held over the step, ``gust_on``: evaluate the gust per iterate
    (NEED_GUST; else vg = vgd = 0).  Iterate q, v, qdd (n_s,) and mu, mud
    (n, N) [m/s, m/s^2], updated in place (dq moves v by gp dq and qdd by
    bp dq; dmu moves mud by dmu / cmu).  lu, piv, kind, Dinv, G, DinvW,
    rptr, rlo, rhi: the condensed iteration matrix (linalg.CondensedInflow
    with its runs; Dinv of zero strips without inflow states).  vb = V / b_min [1/s] and smu_floor
    [m/s^2]: the inflow rows' scale (NewtonPolicy.inflow_floor).  info
    float64[7]: iteration, rel, rel_prev, fresh, rate, scale, stage; read
    on resume, written on return.  Buffers: the structure's (Eom.buffers),
    the strips' Hs, Hds, accs, fs (n, 4, 3), vg, vgd (n, 3), mudm (n, N)
    the model inflow rates, det (n, 12), fa (N, 4, 3) the air node loads,
    rr, y (n_s + n_mu,) the residual / correction and scratch.  Returns a
    status code."""
    ns = q.shape[0]
    n = nodes.shape[0]
    N = mu.shape[1]
    nss = ss.shape[0]
    it = int(info[0])
    rel = info[1]
    rel_prev = info[2]
    fresh = info[3] > 0.0
    rate = info[4]
    stage = int(info[6])
    while it <= max_iter:
        if stage == 0:
            rates_kernel(order, parent, joint_of, joint_start, emap, Tstat, H_clamp, s_joint,
                         q, v, qdd, E, dE, dEv, d2Ev, T, Gb, H, Hd, acc, tmp)
            for i in range(n):
                nd = nodes[i]
                for a in range(4):
                    for c in range(3):
                        Hs[i, a, c] = H[nd, a, c]
                        Hds[i, a, c] = Hd[nd, a, c]
                        accs[i, a, c] = acc[nd, a, c]
            if gust_on:
                _save(info, it, rel, rel_prev, fresh, rate, 2)
                return NEED_GUST
            stage = 2
        if stage == 2:
            strip_loads(Hs, Hds, accs, mu, delta, vg, vgd, Ps, cld, cmd, air, pet, Ainv, h_inf,
                        rho, False, fs, mudm, det)
            fa[:] = 0.0
            scatter_add(fa, nodes, fs)
            scale = loads_kernel(order, parent, joint_node, joint_start, emap, T, dE, H, Hd,
                                 acc, f_grav, Fd, Md, Ff, Mf, fa, body_on, P, Om, a0,
                                 m_indptr, m_indices, m_data, Kb, Cb, damped, eps0, q, v,
                                 acct, f, inert, Y, r)
            info[5] = scale
            rmax = 0.0
            finite = True
            for i in range(ns):
                x = r[i]
                rr[i] = x
                if not np.isfinite(x):
                    finite = False
                if abs(x) > rmax:
                    rmax = abs(x)
            # the inflow rows and their scale (Transient._step)
            m1 = 0.0
            m2 = 0.0
            m3 = 0.0
            mmax = 0.0
            for k in range(nss):
                s = ss[k]
                for j in range(N):
                    x = mud[s, j] - mudm[s, j]
                    rr[ns + k * N + j] = x
                    if not np.isfinite(x):
                        finite = False
                    if abs(x) > mmax:
                        mmax = abs(x)
                    m1 = max(m1, abs(mudm[s, j]))
                    m2 = max(m2, abs(mud[s, j]))
                    m3 = max(m3, abs(mu[s, j]))
            if not finite:
                info[0] = it
                return NON_FINITE
            rel = rmax / scale          # newton.step_residual
            if nss > 0:
                smu = max(max(m1, m2), max(vb * m3, smu_floor))
                rel = max(rel, mmax / smu)
            if rel < tol:
                info[0] = it
                info[1] = rel
                return ACCEPTED
            rate = rel / rel_prev
            if not has_lu or (rate > refresh_rate and not fresh):
                _save(info, it, rel, rel_prev, fresh, rate, 1)
                return NEED_TANGENT
        else:
            # stage 1: resumed with a new matrix at this iterate; info[3]:
            # the caller's word whether it may be refreshed again this step
            fresh = info[3] > 0.0
        stage = 0
        rel_prev = rel
        condensed_solve_kernel(lu, piv, kind, Dinv, G, DinvW, rptr, rlo, rhi, rr, y, rr)
        for i in range(ns):
            di = -rr[i]
            q[i] += di
            v[i] += gp * di
            qdd[i] += bp * di
        for k in range(nss):
            s = ss[k]
            for j in range(N):
                dm = -rr[ns + k * N + j]
                mu[s, j] += dm
                mud[s, j] += dm / cmu
        it += 1
    info[0] = max_iter
    info[1] = rel
    info[6] = 0.0
    return NOT_CONVERGED
