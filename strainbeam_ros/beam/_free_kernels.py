"""Compiled (numba) per-evaluation terms of the free-flight step
(docs/theory/free-flight.md Secs. 2, 4 and 5): the body equations r_B from
the node loads of an Eq. 68 evaluation, the rigid part's Newton-Euler
rows, the attitude and position update of the midpoint rule, and the
staggered Peters-inflow correction with its per-strip block factors kept
for a step (beam/free_inflow.py).

Every term here runs once per residual evaluation of the free step
(about four per step): in numpy each was a dozen small-array calls whose
overhead (np.cross, np.linalg.solve on 8 x 8 blocks) was most of the
evaluation.  The sums keep numpy's order (node by node, row by row, the
left and right wings' contributions in the same sequence as before), so a
mirror-symmetric aircraft's lateral rows see the same round-off.  Frames
and units: B components; forces [N], moments [N m] about B's origin,
velocities [m/s, rad/s], quaternions wxyz (B -> world).
"""

from __future__ import annotations

import math

import numpy as np

from ._exp_kernels import _jit
from .linalg import lu_solve_kernel

__all__ = ["rigid_residual_kernel", "body_rows_kernel", "attitude_matrix", "advance_kernel",
           "inflow_factor_kernel", "inflow_correct_kernel"]


@_jit
def _cross_into(a0, a1, a2, b0, b1, b2, out, o):
    """out[o:o+3] = a x b (numpy's component formulas)."""
    out[o] = a1 * b2 - a2 * b1
    out[o + 1] = a2 * b0 - a0 * b2
    out[o + 2] = a0 * b1 - a1 * b0


@_jit
def rigid_residual_kernel(beta, betad, g, mass, cg, Ic, thrust, t_dir, t_pos, out):
    """Newton-Euler rows of the rigid part about B's origin (Sec. 2) into
    out (6,) [N, N m]: m (a + alpha x c + w x (w x c) - g_B) and c x F +
    I_c alpha + w x I_c w, minus each thruster's force T d and moment
    p x (T d) (thrust (n_t,) [N], t_dir, t_pos (n_t, 3)); a = v' + w x v."""
    v0, v1, v2 = beta[0], beta[1], beta[2]
    w0, w1, w2 = beta[3], beta[4], beta[5]
    al0, al1, al2 = betad[3], betad[4], betad[5]
    c0, c1, c2 = cg[0], cg[1], cg[2]
    t = np.empty(3)
    _cross_into(w0, w1, w2, v0, v1, v2, t, 0)
    a0, a1, a2 = betad[0] + t[0], betad[1] + t[1], betad[2] + t[2]
    u = np.empty(3)
    _cross_into(al0, al1, al2, c0, c1, c2, u, 0)
    _cross_into(w0, w1, w2, c0, c1, c2, t, 0)
    wc0, wc1, wc2 = t[0], t[1], t[2]
    _cross_into(w0, w1, w2, wc0, wc1, wc2, t, 0)
    F0 = mass * (a0 + u[0] + t[0] - g[0])
    F1 = mass * (a1 + u[1] + t[1] - g[1])
    F2 = mass * (a2 + u[2] + t[2] - g[2])
    _cross_into(c0, c1, c2, F0, F1, F2, u, 0)
    Iw0 = Ic[0, 0] * w0 + Ic[0, 1] * w1 + Ic[0, 2] * w2
    Iw1 = Ic[1, 0] * w0 + Ic[1, 1] * w1 + Ic[1, 2] * w2
    Iw2 = Ic[2, 0] * w0 + Ic[2, 1] * w1 + Ic[2, 2] * w2
    _cross_into(w0, w1, w2, Iw0, Iw1, Iw2, t, 0)
    M0 = u[0] + (Ic[0, 0] * al0 + Ic[0, 1] * al1 + Ic[0, 2] * al2) + t[0]
    M1 = u[1] + (Ic[1, 0] * al0 + Ic[1, 1] * al1 + Ic[1, 2] * al2) + t[1]
    M2 = u[2] + (Ic[2, 0] * al0 + Ic[2, 1] * al1 + Ic[2, 2] * al2) + t[2]
    for k in range(thrust.shape[0]):
        T = thrust[k]
        if T != 0.0:
            f0, f1, f2 = T * t_dir[k, 0], T * t_dir[k, 1], T * t_dir[k, 2]
            F0 -= f0
            F1 -= f1
            F2 -= f2
            _cross_into(t_pos[k, 0], t_pos[k, 1], t_pos[k, 2], f0, f1, f2, u, 0)
            M0 -= u[0]
            M1 -= u[1]
            M2 -= u[2]
    out[0], out[1], out[2] = F0, F1, F2
    out[3], out[4], out[5] = M0, M1, M2


@_jit
def body_rows_kernel(H, f, inert, beta, betad, g, mass, cg, Ic, thrust, t_dir, t_pos, rB):
    """The body equations r_B (6,) into rB (Sec. 2): Gamma(H)^T Y (the
    resultant force and moment about B's origin of the node loads Y =
    inert - f, inert = M (H'' + H_b), f the applied loads, (N, 4, 3)) plus
    the rigid part's rows.  Returns the
    force scale [N] of the rigid part's separate terms (its inertial
    force and moments, weight and thrust: they cancel each other in
    torque-free motion)."""
    N = H.shape[0]
    # numpy's order (Y[:, 0].sum(axis=0), np.cross(H, Y).sum(axis=(0, 1))):
    # node by node, row by row
    s0 = s1 = s2 = 0.0
    m0 = m1 = m2 = 0.0
    for n in range(N):
        s0 += inert[n, 0, 0] - f[n, 0, 0]
        s1 += inert[n, 0, 1] - f[n, 0, 1]
        s2 += inert[n, 0, 2] - f[n, 0, 2]
    for n in range(N):
        for a in range(4):
            h0, h1, h2 = H[n, a, 0], H[n, a, 1], H[n, a, 2]
            y0 = inert[n, a, 0] - f[n, a, 0]
            y1 = inert[n, a, 1] - f[n, a, 1]
            y2 = inert[n, a, 2] - f[n, a, 2]
            m0 += h1 * y2 - h2 * y1
            m1 += h2 * y0 - h0 * y2
            m2 += h0 * y1 - h1 * y0
    rigid_residual_kernel(beta, betad, g, mass, cg, Ic, thrust, t_dir, t_pos, rB)
    rB[0] = s0 + rB[0]
    rB[1] = s1 + rB[1]
    rB[2] = s2 + rB[2]
    rB[3] = m0 + rB[3]
    rB[4] = m1 + rB[4]
    rB[5] = m2 + rB[5]
    w0, w1, w2 = beta[3], beta[4], beta[5]
    t = np.empty(3)
    _cross_into(w0, w1, w2, beta[0], beta[1], beta[2], t, 0)
    big = 0.0
    for c in range(3):
        big = max(big, mass * abs(betad[c] + t[c]))
        big = max(big, mass * abs(g[c]))
    Iw = np.empty(3)
    for i in range(3):
        big = max(big, abs(Ic[i, 0] * betad[3] + Ic[i, 1] * betad[4] + Ic[i, 2] * betad[5]))
        Iw[i] = Ic[i, 0] * w0 + Ic[i, 1] * w1 + Ic[i, 2] * w2
    _cross_into(w0, w1, w2, Iw[0], Iw[1], Iw[2], t, 0)
    for c in range(3):
        big = max(big, abs(t[c]))
    for k in range(thrust.shape[0]):
        big = max(big, abs(thrust[k]))
    return big


@_jit
def attitude_matrix(z, R):
    """R (3, 3) of the quaternion z (wxyz, normalized first): world = R @ B."""
    nrm = math.sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2] + z[3] * z[3])
    w, x, y, zz = z[0] / nrm, z[1] / nrm, z[2] / nrm, z[3] / nrm
    R[0, 0] = 1 - 2 * (y * y + zz * zz)
    R[0, 1] = 2 * (x * y - zz * w)
    R[0, 2] = 2 * (x * zz + y * w)
    R[1, 0] = 2 * (x * y + zz * w)
    R[1, 1] = 1 - 2 * (x * x + zz * zz)
    R[1, 2] = 2 * (y * zz - x * w)
    R[2, 0] = 2 * (x * zz - y * w)
    R[2, 1] = 2 * (y * zz + x * w)
    R[2, 2] = 1 - 2 * (x * x + y * y)


@_jit
def advance_kernel(z0, p0, beta0, beta1, h, z1, p1):
    """The midpoint rule of Sec. 4: z1 = z0 * exp(h (w0 + w1) / 4)
    (renormalised) and p1 = p0 + h/2 (R(z0) v0 + R(z1) v1) [m, world];
    z wxyz, beta = [v, w] (B)."""
    th0 = h * (0.5 * (beta0[3] + beta1[3]))
    th1 = h * (0.5 * (beta0[4] + beta1[4]))
    th2 = h * (0.5 * (beta0[5] + beta1[5]))
    a = math.sqrt(th0 * th0 + th1 * th1 + th2 * th2)
    if a < 1e-12:
        ex, ey, ez, ew = 0.5 * th0, 0.5 * th1, 0.5 * th2, 1.0
        n = math.sqrt(ex * ex + ey * ey + ez * ez + ew * ew)
        ex, ey, ez, ew = ex / n, ey / n, ez / n, ew / n
    else:
        s = math.sin(0.5 * a) / a
        ex, ey, ez, ew = s * th0, s * th1, s * th2, math.cos(0.5 * a)
    aw, ax, ay, az = z0[0], z0[1], z0[2], z0[3]
    x = aw * ex + ax * ew + ay * ez - az * ey
    y = aw * ey - ax * ez + ay * ew + az * ex
    zz = aw * ez + ax * ey - ay * ex + az * ew
    w = aw * ew - ax * ex - ay * ey - az * ez
    n = math.sqrt(w * w + x * x + y * y + zz * zz)
    z1[0], z1[1], z1[2], z1[3] = w / n, x / n, y / n, zz / n
    R0 = np.empty((3, 3))
    R1 = np.empty((3, 3))
    attitude_matrix(z0, R0)
    attitude_matrix(z1, R1)
    for i in range(3):
        u0 = R0[i, 0] * beta0[0] + R0[i, 1] * beta0[1] + R0[i, 2] * beta0[2]
        u1 = R1[i, 0] * beta1[0] + R1[i, 1] * beta1[1] + R1[i, 2] * beta1[2]
        p1[i] = p0[i] + 0.5 * h * (u0 + u1)


@_jit
def inflow_factor_kernel(V, b, cmu, Ainv, lu, piv):
    """LU factors (partial pivoting, LAPACK getrf's convention for
    :func:`~.linalg.lu_solve_kernel` kind 0) of each strip's inflow block
    I + c_mu (V_k / b_k) A^-1 (N x N; V [m/s], b [m], c_mu [s]) into lu
    (k, N, N) and piv (k, N) int32 (docs/theory/free-flight.md Sec. 5)."""
    k, N = lu.shape[0], lu.shape[1]
    for s in range(k):
        c = cmu * V[s] / b[s]
        A = lu[s]
        for i in range(N):
            for j in range(N):
                A[i, j] = c * Ainv[i, j]
            A[i, i] += 1.0
        for j in range(N):
            p = j
            big = abs(A[j, j])
            for i in range(j + 1, N):
                if abs(A[i, j]) > big:
                    big = abs(A[i, j])
                    p = i
            piv[s, j] = p
            if p != j:
                for m in range(N):
                    t = A[j, m]
                    A[j, m] = A[p, m]
                    A[p, m] = t
            d = A[j, j]
            for i in range(j + 1, N):
                A[i, j] /= d
            for m in range(j + 1, N):
                am = A[j, m]
                if am != 0.0:
                    for i in range(j + 1, N):
                        A[i, m] -= A[i, j] * am


@_jit
def inflow_correct_kernel(mu, mud, mud_model, ss, lu, piv, cmu, mu_out, mud_out, stats):
    """One staggered Newton correction of the inflow states (n, N) on the
    strips ss (beam/free_inflow.py): r = mu' - mu'_model, d = -B_k^-1 r_k
    with the factors of :func:`inflow_factor_kernel`; mud_out = mud + d,
    mu_out = mu + c_mu d (copies: the other strips unchanged).  stats (4,)
    gets max |r|, max |mu'_model|, max |mu'| and max |mu| over ss (before
    the correction)."""
    n, N = mu.shape[0], mu.shape[1]
    for i in range(n):
        for j in range(N):
            mu_out[i, j] = mu[i, j]
            mud_out[i, j] = mud[i, j]
    r = np.empty(N)
    x = np.empty(N)
    rmax = mmax = dmax = umax = 0.0
    for k in range(ss.shape[0]):
        i = ss[k]
        for j in range(N):
            r[j] = mud[i, j] - mud_model[i, j]
            rmax = max(rmax, abs(r[j]))
            mmax = max(mmax, abs(mud_model[i, j]))
            dmax = max(dmax, abs(mud[i, j]))
            umax = max(umax, abs(mu[i, j]))
        lu_solve_kernel(lu[k], piv[k], 0, r, x)
        for j in range(N):
            d = -x[j]
            mud_out[i, j] += d
            mu_out[i, j] += cmu * d
    stats[0], stats[1], stats[2], stats[3] = rmax, mmax, dmax, umax
