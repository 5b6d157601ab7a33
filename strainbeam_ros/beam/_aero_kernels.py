"""Compiled (numba) kernels of the strip-theory air loads (:mod:`.aero`).

The only implementation of the node-level load function of a strip and of
its derivatives; :mod:`.aero` holds the model (strips, inflow matrices,
generalized matrices) and the Python API, this module the loops over
strips.  Formulas, frames and symbols as in the :mod:`.aero` module
docstring (aeroelastic-notes.md Secs. 2.2-2.3).

One strip's loads depend only on its own node's H, H', H'', its own inflow
states, the flap deflections, the gust at the strip and the (real) body
motion, so the derivatives are taken strip by strip: a complex step
(``x + i h``, ``h = 1e-30``: exact to round-off, no subtractive
cancellation) through the same compiled strip function, over the
``36 + N + n_flaps + 6`` inputs of that strip, instead of a numpy pass
over all strips per input.  numba compiles :func:`_strip` once for float64
and once for complex128 arguments (``cache=True``: kept on disk).

Packed arguments (built once per call by :class:`.aero.AeroModel`):

* ``P`` (n, 9) per-strip constants, columns ``_P_*``: upper-surface sign
  s, semichord b [m], Theodorsen a, cl_alpha [1/rad], alpha_0 [rad], cd0,
  cm0, quasi-steady flag (1.0/0.0), width [m];
* ``cld``, ``cmd`` (n, n_flaps) flap derivatives [1/rad];
* ``air`` (4, 3) real body-frame vectors: ``V_inf - v_B`` [m/s], w_B
  [rad/s], w_B' [rad/s^2], A_0 [m/s^2] (B's origin's inertial acceleration
  relative to the air);
* ``pet`` (2, N): Peters' b and g vectors; ``Ainv`` (N, N) = A^-1;
  ``h_inf``; ``rho`` [kg/m^3]; ``steady`` (lambda_0 = 0 when true).
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels import _jit

_P_SIGN, _P_B, _P_A, _P_CLA, _P_ALPHA0, _P_CD0, _P_CM0, _P_QUASI, _P_WIDTH = range(9)
#: columns of the details array (AeroModel.strip_loads(details=True) keys)
DETAILS = ("U_T", "U_P", "V", "alpha", "q", "lift", "drag", "normal_apparent", "moment",
           "w34", "lambda0", "omega")
#: squared airspeed floor [m^2/s^2] (1e-12 m/s: changes no load above 1e-6 m/s)
V_FLOOR2 = 1e-24
#: complex step
_H = 1e-30


@_jit
def _strip(H, Hd, Hdd, mu, delta, vg, vgd, P, cld, cmd, air, pet, Ainv, h_inf, rho, steady,
           f, mud, det):
    """Loads of one strip: f (4, 3) conjugate to its node's H [N, N m],
    mud (N,) inflow rates [m/s^2], det (12,) the DETAILS quantities.
    H, Hd, Hdd (4, 3), mu (N,), delta (n_flaps,), vg, vgd (3,) of this
    strip; P, cld, cmd its rows (module docstring).  Real or complex."""
    s = P[_P_SIGN]
    b = P[_P_B]
    a = P[_P_A]
    quasi = P[_P_QUASI] != 0.0
    wB = air[1]
    wBd = air[2]
    p0, p1, p2 = H[0, 0], H[0, 1], H[0, 2]
    ax0, ax1, ax2 = s * H[1, 0], s * H[1, 1], s * H[1, 2]
    ay0, ay1, ay2 = H[2, 0], H[2, 1], H[2, 2]
    az0, az1, az2 = s * H[3, 0], s * H[3, 1], s * H[3, 2]
    pd0, pd1, pd2 = Hd[0, 0], Hd[0, 1], Hd[0, 2]
    # w_B x p
    wp0 = wB[1] * p2 - wB[2] * p1
    wp1 = wB[2] * p0 - wB[0] * p2
    wp2 = wB[0] * p1 - wB[1] * p0
    # air velocity relative to the strip, B components
    vr0 = air[0, 0] - wp0 - pd0 + vg[0]
    vr1 = air[0, 1] - wp1 - pd1 + vg[1]
    vr2 = air[0, 2] - wp2 - pd2 + vg[2]
    UT = -(vr0 * ay0 + vr1 * ay1 + vr2 * ay2)
    UP = vr0 * az0 + vr1 * az1 + vr2 * az2
    # floored: a strip without in-plane flow gets no load instead of NaN
    V = np.sqrt(UT * UT + UP * UP + V_FLOOR2)
    alpha = 2.0 * np.arctan(UP / (V + UT))             # atan2(UP, UT), complex-safe
    omega = (wB[0] * ax0 + wB[1] * ax1 + wB[2] * ax2
             + Hd[2, 0] * az0 + Hd[2, 1] * az1 + Hd[2, 2] * az2)
    omegad = (wBd[0] * ax0 + wBd[1] * ax1 + wBd[2] * ax2
              + s * (wB[0] * Hd[1, 0] + wB[1] * Hd[1, 1] + wB[2] * Hd[1, 2])
              + Hdd[2, 0] * az0 + Hdd[2, 1] * az1 + Hdd[2, 2] * az2
              + s * (Hd[2, 0] * Hd[3, 0] + Hd[2, 1] * Hd[3, 1] + Hd[2, 2] * Hd[3, 2]))
    # inertial acceleration of the strip point relative to the air:
    # A0 + w_B' x p + w_B x (w_B x p) + 2 w_B x p' + p''
    ap0 = (air[3, 0] + (wBd[1] * p2 - wBd[2] * p1) + (wB[1] * wp2 - wB[2] * wp1)
           + 2.0 * (wB[1] * pd2 - wB[2] * pd1) + Hdd[0, 0])
    ap1 = (air[3, 1] + (wBd[2] * p0 - wBd[0] * p2) + (wB[2] * wp0 - wB[0] * wp2)
           + 2.0 * (wB[2] * pd0 - wB[0] * pd2) + Hdd[0, 1])
    ap2 = (air[3, 2] + (wBd[0] * p1 - wBd[1] * p0) + (wB[0] * wp1 - wB[1] * wp0)
           + 2.0 * (wB[0] * pd1 - wB[1] * pd0) + Hdd[0, 2])
    c = 2.0 * b
    w34 = UP + b * (0.5 - a) * omega
    wdm = (-(ap0 * az0 + ap1 * az1 + ap2 * az2) + UT * omega - a * b * omegad
           + (vgd[0] * az0 + vgd[1] * az1 + vgd[2] * az2))
    lam0 = 0.0 * w34
    if not (steady or quasi):
        acc = 0.0 * w34
        for j in range(mu.shape[0]):
            acc += mu[j] * pet[0, j]
        lam0 = 0.5 * acc + h_inf * w34
    cl_d = 0.0 * w34
    cm_d = 0.0 * w34
    for k in range(delta.shape[0]):
        cl_d += cld[k] * delta[k]
        cm_d += cmd[k] * delta[k]
    q = 0.5 * rho * V * V
    Gam = V * (alpha - P[_P_ALPHA0]) + b * (0.5 - a) * omega - lam0
    L = rho * b * P[_P_CLA] * V * Gam + q * c * cl_d
    D = q * c * P[_P_CD0]
    Nnc = math.pi * rho * b * b * wdm
    cosa = UT / V
    sina = UP / V
    M = (q * c * c * (P[_P_CM0] + cm_d)
         + b * (0.5 + a) * (L * cosa + D * sina) + a * b * Nnc
         - math.pi * rho * b ** 3 * (0.5 * UT * omega + 0.125 * b * omegad))
    w = P[_P_WIDTH]
    fy = w * (sina * L - cosa * D)                     # along a_y
    fz = w * (cosa * L + sina * D + Nnc)               # along a_z
    wM = w * M
    f[0, 0] = fy * ay0 + fz * az0
    f[0, 1] = fy * ay1 + fz * az1
    f[0, 2] = fy * ay2 + fz * az2
    f[2, 0] = wM * az0
    f[2, 1] = wM * az1
    f[2, 2] = wM * az2
    for j in range(3):
        f[1, j] = 0.0
        f[3, j] = 0.0
    N = mu.shape[0]
    if quasi:
        for k in range(N):
            mud[k] = 0.0
    else:
        r = -V / b
        for k in range(N):
            acc = 0.0 * w34
            for j in range(N):
                acc += (mu[j] + w34 * pet[1, j]) * Ainv[k, j]
            mud[k] = r * acc
    det[0] = UT
    det[1] = UP
    det[2] = V
    det[3] = alpha
    det[4] = q
    det[5] = L
    det[6] = D
    det[7] = Nnc
    det[8] = M
    det[9] = w34
    det[10] = lam0
    det[11] = omega


@_jit
def strip_loads(H, Hd, Hdd, mu, delta, vg, vgd, P, cld, cmd, air, pet, Ainv, h_inf, rho,
                steady, f, mud, det):
    """Every strip's loads: H, Hd, Hdd (n, 4, 3), mu (n, N), delta
    (n_flaps,), vg, vgd (n, 3) (all of one dtype, float or complex) into f
    (n, 4, 3), mud (n, N), det (n, 12)."""
    for i in range(H.shape[0]):
        _strip(H[i], Hd[i], Hdd[i], mu[i], delta, vg[i], vgd[i], P[i], cld[i], cmd[i], air,
               pet, Ainv, h_inf, rho, steady, f[i], mud[i], det[i])


@_jit
def strip_jacobians(H, Hd, Hdd, mu, delta, vg, vgd, P, cld, cmd, air, pet, Ainv, h_inf, rho,
                    steady, groups, df, dm):
    """Complex-step derivatives of every strip's (f, mud) with respect to
    its own inputs, column groups (in this order) H, Hd, Hdd (12 each, H's
    row-major entries), mu (N), delta (n_flaps), gust (3), gust rate (3);
    ``groups`` (7,) flags which groups to fill (the other columns are left
    as they are).  Real inputs; df (n, 12, m), dm (n, N, m) with m = 36 +
    N + n_flaps + 6."""
    n = H.shape[0]
    N = mu.shape[1]
    nf = delta.shape[0]
    cH = np.empty((4, 3), np.complex128)
    cHd = np.empty((4, 3), np.complex128)
    cHdd = np.empty((4, 3), np.complex128)
    cmu = np.empty(N, np.complex128)
    cdl = np.empty(nf, np.complex128)
    cvg = np.empty(3, np.complex128)
    cvgd = np.empty(3, np.complex128)
    f = np.empty((4, 3), np.complex128)
    md = np.empty(N, np.complex128)
    det = np.empty(12, np.complex128)
    sizes = (12, 12, 12, N, nf, 3, 3)
    for i in range(n):
        for r in range(4):
            for j in range(3):
                cH[r, j] = H[i, r, j]
                cHd[r, j] = Hd[i, r, j]
                cHdd[r, j] = Hdd[i, r, j]
        for j in range(N):
            cmu[j] = mu[i, j]
        for j in range(nf):
            cdl[j] = delta[j]
        for j in range(3):
            cvg[j] = vg[i, j]
            cvgd[j] = vgd[i, j]
        col = 0
        for grp in range(7):
            m = sizes[grp]
            if groups[grp]:
                for k in range(m):
                    # perturb input k of the group, evaluate, restore
                    if grp == 0:
                        x0 = cH[k // 3, k % 3]
                        cH[k // 3, k % 3] = x0 + 1j * _H
                    elif grp == 1:
                        x0 = cHd[k // 3, k % 3]
                        cHd[k // 3, k % 3] = x0 + 1j * _H
                    elif grp == 2:
                        x0 = cHdd[k // 3, k % 3]
                        cHdd[k // 3, k % 3] = x0 + 1j * _H
                    elif grp == 3:
                        x0 = cmu[k]
                        cmu[k] = x0 + 1j * _H
                    elif grp == 4:
                        x0 = cdl[k]
                        cdl[k] = x0 + 1j * _H
                    elif grp == 5:
                        x0 = cvg[k]
                        cvg[k] = x0 + 1j * _H
                    else:
                        x0 = cvgd[k]
                        cvgd[k] = x0 + 1j * _H
                    _strip(cH, cHd, cHdd, cmu, cdl, cvg, cvgd, P[i], cld[i], cmd[i], air, pet,
                           Ainv, h_inf, rho, steady, f, md, det)
                    for r in range(4):
                        for j in range(3):
                            df[i, 3 * r + j, col + k] = f[r, j].imag / _H
                    for j in range(N):
                        dm[i, j, col + k] = md[j].imag / _H
                    if grp == 0:
                        cH[k // 3, k % 3] = x0
                    elif grp == 1:
                        cHd[k // 3, k % 3] = x0
                    elif grp == 2:
                        cHdd[k // 3, k % 3] = x0
                    elif grp == 3:
                        cmu[k] = x0
                    elif grp == 4:
                        cdl[k] = x0
                    elif grp == 5:
                        cvg[k] = x0
                    else:
                        cvgd[k] = x0
            col += m


@_jit
def scatter_add(f_nodes, nodes, f_strips):
    """f_nodes[nodes[i]] += f_strips[i] (repeated nodes accumulate)."""
    for i in range(nodes.shape[0]):
        nd = nodes[i]
        for r in range(f_strips.shape[1]):
            for j in range(f_strips.shape[2]):
                f_nodes[nd, r, j] += f_strips[i, r, j]
