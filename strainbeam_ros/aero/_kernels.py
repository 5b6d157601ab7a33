"""Compiled (numba) kernels of the strip-theory air loads (:mod:`.strips`).

The only implementation of the node-level load function of a strip and of
its derivatives; :mod:`.strips` holds the model (strips, inflow matrices,
generalized matrices) and the Python API, this module the loops over
strips.  Formulas, frames and symbols as in the :mod:`.strips` module
docstring (docs/theory/aerodynamics.md Secs. 2-3).

One strip's loads depend only on its own node's H, H', H'', its own inflow
states, the flap deflections, the gust at the strip and the (real) body
motion, so the derivatives are taken strip by strip: a complex step
(``x + i h``, ``h = 1e-30``: exact to round-off, no subtractive
cancellation) through the same compiled strip function, over the
``36 + N + n_flaps + 6`` inputs of that strip, instead of a numpy pass
over all strips per input.  numba compiles :func:`_strip` once for float64
and once for complex128 arguments (``cache=True``: kept on disk).

Packed arguments (built once per call by :class:`.strips.AeroModel`):

* ``P`` (n, 9) per-strip constants, columns ``_P_*``: upper-surface sign
  s, semichord b [m], Theodorsen a, cl_alpha [1/rad], alpha_0 [rad], cd0,
  cm0, quasi-steady flag (1.0/0.0), width [m];
* ``cld``, ``cmd`` (n, n_flaps) flap derivatives [1/rad];
* ``air`` (4, 3) real body-frame vectors: ``V_inf - v_B`` [m/s], w_B
  [rad/s], w_B' [rad/s^2], A_0 [m/s^2] (B's origin's inertial acceleration
  relative to the air);
* ``pet`` (3, N): Peters' b and g vectors and A^-1 g; ``Ainv`` (N, N) = A^-1;
  ``h_inf``; ``rho`` [kg/m^3]; ``steady`` (lambda_0 = 0 when true).
"""

from __future__ import annotations

import math

import numpy as np

from ..beam._kernels import _jit, _nb

_P_SIGN, _P_B, _P_A, _P_CLA, _P_ALPHA0, _P_CD0, _P_CM0, _P_QUASI, _P_WIDTH = range(9)
#: columns of the details array (AeroModel.strip_loads(details=True) keys)
DETAILS = ("U_T", "U_P", "V", "alpha", "q", "lift", "drag", "normal_apparent", "moment",
           "w34", "lambda0", "omega")
#: squared airspeed floor [m^2/s^2] (1e-12 m/s: changes no load above 1e-6 m/s)
V_FLOOR2 = 1e-24
#: complex step
_H = 1e-30


@_nb.njit(cache=True, nogil=True, inline="always")
def _strip(H, Hd, Hdd, mu, Amu, delta, vg, vgd, u, P, cld, cmd, i, air, pet, h_inf, rho,
           steady, f, mud, det, o):
    """Loads of strip i into f[o] (4, 3) conjugate to its node's H [N, N m],
    mud[o] (N,) inflow rates [m/s^2], det[o] (12,) the DETAILS quantities,
    from row u of the inputs H, Hd, Hdd (., 4, 3), mu (., N), Amu = mu
    A^-T (., N), vg, vgd (., 3) and delta (n_flaps,), row i of P, cld, cmd
    (module docstring).  Real
    or complex.  (Whole arrays and row numbers rather than row views: a
    view costs two atomic reference counts, more than the arithmetic.)"""
    s = P[i, _P_SIGN]
    b = P[i, _P_B]
    a = P[i, _P_A]
    quasi = P[i, _P_QUASI] != 0.0
    p0, p1, p2 = H[u, 0, 0], H[u, 0, 1], H[u, 0, 2]
    ax0, ax1, ax2 = s * H[u, 1, 0], s * H[u, 1, 1], s * H[u, 1, 2]
    ay0, ay1, ay2 = H[u, 2, 0], H[u, 2, 1], H[u, 2, 2]
    az0, az1, az2 = s * H[u, 3, 0], s * H[u, 3, 1], s * H[u, 3, 2]
    pd0, pd1, pd2 = Hd[u, 0, 0], Hd[u, 0, 1], Hd[u, 0, 2]
    # w_B x p
    wp0 = air[1, 1] * p2 - air[1, 2] * p1
    wp1 = air[1, 2] * p0 - air[1, 0] * p2
    wp2 = air[1, 0] * p1 - air[1, 1] * p0
    # air velocity relative to the strip, B components
    vr0 = air[0, 0] - wp0 - pd0 + vg[u, 0]
    vr1 = air[0, 1] - wp1 - pd1 + vg[u, 1]
    vr2 = air[0, 2] - wp2 - pd2 + vg[u, 2]
    UT = -(vr0 * ay0 + vr1 * ay1 + vr2 * ay2)
    UP = vr0 * az0 + vr1 * az1 + vr2 * az2
    # floored: a strip without in-plane flow gets no load instead of NaN
    V = np.sqrt(UT * UT + UP * UP + V_FLOOR2)
    alpha = 2.0 * np.arctan(UP / (V + UT))             # atan2(UP, UT), complex-safe
    omega = (air[1, 0] * ax0 + air[1, 1] * ax1 + air[1, 2] * ax2
             + Hd[u, 2, 0] * az0 + Hd[u, 2, 1] * az1 + Hd[u, 2, 2] * az2)
    omegad = (air[2, 0] * ax0 + air[2, 1] * ax1 + air[2, 2] * ax2
              + s * (air[1, 0] * Hd[u, 1, 0] + air[1, 1] * Hd[u, 1, 1] + air[1, 2] * Hd[u, 1, 2])
              + Hdd[u, 2, 0] * az0 + Hdd[u, 2, 1] * az1 + Hdd[u, 2, 2] * az2
              + s * (Hd[u, 2, 0] * Hd[u, 3, 0] + Hd[u, 2, 1] * Hd[u, 3, 1] + Hd[u, 2, 2] * Hd[u, 3, 2]))
    # inertial acceleration of the strip point relative to the air:
    # A0 + w_B' x p + w_B x (w_B x p) + 2 w_B x p' + p''
    ap0 = (air[3, 0] + (air[2, 1] * p2 - air[2, 2] * p1) + (air[1, 1] * wp2 - air[1, 2] * wp1)
           + 2.0 * (air[1, 1] * pd2 - air[1, 2] * pd1) + Hdd[u, 0, 0])
    ap1 = (air[3, 1] + (air[2, 2] * p0 - air[2, 0] * p2) + (air[1, 2] * wp0 - air[1, 0] * wp2)
           + 2.0 * (air[1, 2] * pd0 - air[1, 0] * pd2) + Hdd[u, 0, 1])
    ap2 = (air[3, 2] + (air[2, 0] * p1 - air[2, 1] * p0) + (air[1, 0] * wp1 - air[1, 1] * wp0)
           + 2.0 * (air[1, 0] * pd1 - air[1, 1] * pd0) + Hdd[u, 0, 2])
    c = 2.0 * b
    w34 = UP + b * (0.5 - a) * omega
    wdm = (-(ap0 * az0 + ap1 * az1 + ap2 * az2) + UT * omega - a * b * omegad
           + (vgd[u, 0] * az0 + vgd[u, 1] * az1 + vgd[u, 2] * az2))
    lam0 = 0.0 * w34
    if not (steady or quasi):
        acc = 0.0 * w34
        for j in range(mu.shape[1]):
            acc += mu[u, j] * pet[0, j]
        lam0 = 0.5 * acc + h_inf * w34
    cl_d = 0.0 * w34
    cm_d = 0.0 * w34
    for k in range(delta.shape[0]):
        cl_d += cld[i, k] * delta[k]
        cm_d += cmd[i, k] * delta[k]
    q = 0.5 * rho * V * V
    Gam = V * (alpha - P[i, _P_ALPHA0]) + b * (0.5 - a) * omega - lam0
    L = rho * b * P[i, _P_CLA] * V * Gam + q * c * cl_d
    D = q * c * P[i, _P_CD0]
    Nnc = math.pi * rho * b * b * wdm
    cosa = UT / V
    sina = UP / V
    M = (q * c * c * (P[i, _P_CM0] + cm_d)
         + b * (0.5 + a) * (L * cosa + D * sina) + a * b * Nnc
         - math.pi * rho * b ** 3 * (0.5 * UT * omega + 0.125 * b * omegad))
    w = P[i, _P_WIDTH]
    fy = w * (sina * L - cosa * D)                     # along a_y
    fz = w * (cosa * L + sina * D + Nnc)               # along a_z
    wM = w * M
    f[o, 0, 0] = fy * ay0 + fz * az0
    f[o, 0, 1] = fy * ay1 + fz * az1
    f[o, 0, 2] = fy * ay2 + fz * az2
    f[o, 2, 0] = wM * az0
    f[o, 2, 1] = wM * az1
    f[o, 2, 2] = wM * az2
    for j in range(3):
        f[o, 1, j] = 0.0
        f[o, 3, j] = 0.0
    N = mu.shape[1]
    if quasi:
        for k in range(N):
            mud[o, k] = 0.0
    else:
        # mu' = -(V/b) A^-1 (mu + g w34), A^-1 mu given (the caller's: a
        # complex step in anything but mu leaves it real)
        r = -V / b
        for k in range(N):
            mud[o, k] = r * (Amu[u, k] + w34 * pet[2, k])
    det[o, 0] = UT
    det[o, 1] = UP
    det[o, 2] = V
    det[o, 3] = alpha
    det[o, 4] = q
    det[o, 5] = L
    det[o, 6] = D
    det[o, 7] = Nnc
    det[o, 8] = M
    det[o, 9] = w34
    det[o, 10] = lam0
    det[o, 11] = omega


@_jit
def _times_transpose(X, A):
    """X A^T for X (n, N), A (N, N), in X's dtype."""
    out = np.zeros(X.shape, X.dtype)
    for i in range(X.shape[0]):
        for k in range(A.shape[0]):
            acc = out[i, k]
            for j in range(A.shape[1]):
                acc += A[k, j] * X[i, j]
            out[i, k] = acc
    return out


@_jit
def strip_loads(H, Hd, Hdd, mu, delta, vg, vgd, P, cld, cmd, air, pet, Ainv, h_inf, rho,
                steady, f, mud, det):
    """Every strip's loads: H, Hd, Hdd (n, 4, 3), mu (n, N), delta
    (n_flaps,), vg, vgd (n, 3) (all of one dtype, float or complex) into f
    (n, 4, 3), mud (n, N), det (n, 12)."""
    Amu = _times_transpose(mu, Ainv)
    for i in range(H.shape[0]):
        _strip(H, Hd, Hdd, mu, Amu, delta, vg, vgd, i, P, cld, cmd, i, air, pet, h_inf, rho,
               steady, f, mud, det, i)


@_jit
def strip_jacobians(H, Hd, Hdd, mu, delta, vg, vgd, P, cld, cmd, air, pet, Ainv, h_inf, rho,
                    steady, groups, df, dm):
    """Complex-step derivatives of every strip's (f, mud) with respect to
    its own inputs, column groups (in this order) H, Hd, Hdd (12 each, H's
    row-major entries), mu (N), delta (n_flaps), gust (3), gust rate (3);
    ``groups`` (7,) flags which groups to fill (the other columns, and the
    H'' rows 1 and 3 that no load depends on, are left as they are).  Real inputs; df (n, 12, m), dm (n, N, m) with m = 36 +
    N + n_flaps + 6."""
    n = H.shape[0]
    N = mu.shape[1]
    nf = delta.shape[0]
    # one strip's inputs and outputs as complex rows (row 0)
    cH = np.empty((1, 4, 3), np.complex128)
    cHd = np.empty((1, 4, 3), np.complex128)
    cHdd = np.empty((1, 4, 3), np.complex128)
    cmu = np.empty((1, N), np.complex128)
    cAmu = np.empty((1, N), np.complex128)
    Amu = _times_transpose(mu, Ainv)
    cdl = np.empty(nf, np.complex128)
    cvg = np.empty((1, 3), np.complex128)
    cvgd = np.empty((1, 3), np.complex128)
    f = np.empty((1, 4, 3), np.complex128)
    md = np.empty((1, N), np.complex128)
    det = np.empty((1, 12), np.complex128)
    sizes = (12, 12, 12, N, nf, 3, 3)
    for i in range(n):
        for r in range(4):
            for j in range(3):
                cH[0, r, j] = H[i, r, j]
                cHd[0, r, j] = Hd[i, r, j]
                cHdd[0, r, j] = Hdd[i, r, j]
        for j in range(N):
            cmu[0, j] = mu[i, j]
            cAmu[0, j] = Amu[i, j]
        for j in range(nf):
            cdl[j] = delta[j]
        for j in range(3):
            cvg[0, j] = vg[i, j]
            cvgd[0, j] = vgd[i, j]
        col = 0
        for grp in range(7):
            m = sizes[grp]
            if groups[grp]:
                for k in range(m):
                    # perturb input k of the group, evaluate, restore
                    r, j = k // 3, k % 3
                    if grp == 2 and (r == 1 or r == 3):
                        continue        # H'' enters through p'' and w_y'' only: zero
                    if grp == 0:
                        x0 = cH[0, r, j]
                        cH[0, r, j] = x0 + 1j * _H
                    elif grp == 1:
                        x0 = cHd[0, r, j]
                        cHd[0, r, j] = x0 + 1j * _H
                    elif grp == 2:
                        x0 = cHdd[0, r, j]
                        cHdd[0, r, j] = x0 + 1j * _H
                    elif grp == 3:
                        x0 = cmu[0, k]
                        cmu[0, k] = x0 + 1j * _H
                        for jj in range(N):
                            cAmu[0, jj] = Amu[i, jj] + 1j * _H * Ainv[jj, k]
                    elif grp == 4:
                        x0 = cdl[k]
                        cdl[k] = x0 + 1j * _H
                    elif grp == 5:
                        x0 = cvg[0, k]
                        cvg[0, k] = x0 + 1j * _H
                    else:
                        x0 = cvgd[0, k]
                        cvgd[0, k] = x0 + 1j * _H
                    _strip(cH, cHd, cHdd, cmu, cAmu, cdl, cvg, cvgd, 0, P, cld, cmd, i, air,
                           pet, h_inf, rho, steady, f, md, det, 0)
                    for rr in range(4):
                        for jj in range(3):
                            df[i, 3 * rr + jj, col + k] = f[0, rr, jj].imag / _H
                    for jj in range(N):
                        dm[i, jj, col + k] = md[0, jj].imag / _H
                    if grp == 0:
                        cH[0, r, j] = x0
                    elif grp == 1:
                        cHd[0, r, j] = x0
                    elif grp == 2:
                        cHdd[0, r, j] = x0
                    elif grp == 3:
                        cmu[0, k] = x0
                        for jj in range(N):
                            cAmu[0, jj] = Amu[i, jj]
                    elif grp == 4:
                        cdl[k] = x0
                    elif grp == 5:
                        cvg[0, k] = x0
                    else:
                        cvgd[0, k] = x0
            col += m


@_jit
def scatter_add(f_nodes, nodes, f_strips):
    """f_nodes[nodes[i]] += f_strips[i] (repeated nodes accumulate)."""
    for i in range(nodes.shape[0]):
        nd = nodes[i]
        for r in range(f_strips.shape[1]):
            for j in range(f_strips.shape[2]):
                f_nodes[nd, r, j] += f_strips[i, r, j]
