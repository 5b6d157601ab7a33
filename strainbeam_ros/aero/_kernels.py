"""Compiled (numba) kernels of the strip-theory air loads (:mod:`.strips`).

The only implementation of the node-level load function of a strip and of
its derivatives; :mod:`.strips` holds the model (strips, inflow matrices,
generalized matrices) and the Python API, this module the loops over
strips.  Formulas, frames and symbols as in the :mod:`.strips` module
docstring (docs/theory/aerodynamics.md Secs. 2-3).

One strip's loads depend only on its own node's H, H', H'', its own inflow
states, the flap deflections, the gust at the strip and the (real) body
motion, so the derivatives are taken strip by strip: :func:`strip_tangents`
differentiates the load function by hand (forward-mode chain rule through
the section kinematics, the strip loads, the flaps and the inflow,
docs/theory/aerodynamics.md Sec. 5.1) over the ``36 + N + n_flaps + 6``
inputs of that strip, in one pass.  :func:`_strip` is compiled for float64
and, through the public ``strip_loads``, for complex128 arguments (complex
steps: the tests' reference for the analytic tangent); ``cache=True``
keeps both on disk.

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

from ..beam._kernel_cache import package_cache
from ..beam._kernels import _jit, _nb

#: the inlined strip helpers: in the package's kernel cache like every _jit kernel
_jit_inline = package_cache(_nb.njit(cache=True, nogil=True, inline="always"))

_P_SIGN, _P_B, _P_A, _P_CLA, _P_ALPHA0, _P_CD0, _P_CM0, _P_QUASI, _P_WIDTH = range(9)
#: columns of the details array (AeroModel.strip_loads(details=True) keys)
DETAILS = ("U_T", "U_P", "V", "alpha", "q", "lift", "drag", "normal_apparent", "moment",
           "w34", "lambda0", "omega")
#: squared airspeed floor [m^2/s^2] (1e-12 m/s: changes no load above 1e-6 m/s)
V_FLOOR2 = 1e-24


@_jit_inline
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
        # complex step in mu moves it too, one in anything else leaves it real)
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


#: rows of the tangent kernel's work array: the gradients of the strip's
#: intermediate quantities with respect to its inputs (strip_tangents)
(_G_UT, _G_UP, _G_V, _G_AL, _G_OM, _G_OMD, _G_VR, _G_AP, _G_W34, _G_WDM, _G_LAM,
 _G_GAM, _G_L, _G_D, _G_NNC, _G_COS, _G_SIN, _G_M, _G_FY, _G_FZ, _G_Q) = (
    0, 1, 2, 3, 4, 5, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24)
_G_ROWS = 25


@_jit_inline
def _lin(g, dst, a, x, b, y, m):
    """g[dst] = a g[x] + b g[y] (gradient rows of length m)."""
    for k in range(m):
        g[dst, k] = a * g[x, k] + b * g[y, k]


@_jit_inline
def _add(g, dst, a, x, m):
    """g[dst] += a g[x]."""
    for k in range(m):
        g[dst, k] += a * g[x, k]


@_jit
def strip_tangents(H, Hd, Hdd, mu, delta, vg, vgd, P, cld, cmd, air, pet, Ainv, h_inf, rho,
                   steady, df, dm, fo):
    """Analytic derivatives of every strip's (f, mud) with respect to its
    own inputs (docs/theory/aerodynamics.md Sec. 5.1): forward-mode chain
    rule through the section kinematics, the strip loads, the flaps and
    the inflow, one pass per strip.  Column groups (in this order) H, Hd,
    Hdd (12 each, H's row-major entries), mu (N), delta (n_flaps), gust
    (3), gust rate (3): df (n, 12, m), dm (n, N, m) with m = 36 + N +
    n_flaps + 6, every column written; fo (n, 4, 3) the loads themselves.
    Real inputs as :func:`strip_loads`; the values of the loads come from
    the one load function :func:`_strip`, the intermediates it does not
    return are formed here."""
    n = H.shape[0]
    N = mu.shape[1]
    nf = delta.shape[0]
    m = 36 + N + nf + 6
    oHd, oHdd, omu = 12, 24, 36
    odl = 36 + N
    ovg = odl + nf
    ovgd = ovg + 3
    Amu = _times_transpose(mu, Ainv)
    f = np.empty((1, 4, 3))
    md = np.empty((1, N))
    det = np.empty((1, 12))
    g = np.empty((_G_ROWS, m))
    vr = np.empty(3)
    ap = np.empty(3)
    X = np.empty((3, 3))
    w0, w1, w2 = air[1, 0], air[1, 1], air[1, 2]
    e0, e1, e2 = air[2, 0], air[2, 1], air[2, 2]        # w_B'
    for i in range(n):
        _strip(H, Hd, Hdd, mu, Amu, delta, vg, vgd, i, P, cld, cmd, i, air, pet, h_inf, rho,
               steady, f, md, det, 0)
        for r in range(4):
            for j in range(3):
                fo[i, r, j] = f[0, r, j]
        UT, UP, V, alpha, q = det[0, 0], det[0, 1], det[0, 2], det[0, 3], det[0, 4]
        L, D, Nnc, M, w34, lam0, omega = (det[0, 5], det[0, 6], det[0, 7], det[0, 8],
                                          det[0, 9], det[0, 10], det[0, 11])
        s = P[i, _P_SIGN]
        b = P[i, _P_B]
        a = P[i, _P_A]
        cla = P[i, _P_CLA]
        w = P[i, _P_WIDTH]
        quasi = P[i, _P_QUASI] != 0.0
        c = 2.0 * b
        g[:, :] = 0.0
        # --- kinematics: v_rel = V_inf - v_B + v_g - w_B x p - p'
        # d(w_B x p)_j / dp: rows of the cross-product matrix of w_B
        p0, p1, p2 = H[i, 0, 0], H[i, 0, 1], H[i, 0, 2]
        pd0, pd1, pd2 = Hd[i, 0, 0], Hd[i, 0, 1], Hd[i, 0, 2]
        vr[0] = air[0, 0] - (w1 * p2 - w2 * p1) - pd0 + vg[i, 0]
        vr[1] = air[0, 1] - (w2 * p0 - w0 * p2) - pd1 + vg[i, 1]
        vr[2] = air[0, 2] - (w0 * p1 - w1 * p0) - pd2 + vg[i, 2]
        v = _G_VR
        g[v, 1] += w2
        g[v, 2] -= w1
        g[v + 1, 2] += w0
        g[v + 1, 0] -= w2
        g[v + 2, 0] += w1
        g[v + 2, 1] -= w0
        for j in range(3):
            g[v + j, oHd + j] = -1.0
            g[v + j, ovg + j] = 1.0
        # U_T = -v_rel . a_y (a_y = H row 2), U_P = v_rel . a_z (a_z = s H row 3)
        for j in range(3):
            ay = H[i, 2, j]
            az = s * H[i, 3, j]
            _add(g, _G_UT, -ay, v + j, m)
            _add(g, _G_UP, az, v + j, m)
            g[_G_UT, 6 + j] -= vr[j]
            g[_G_UP, 9 + j] += s * vr[j]
        _lin(g, _G_V, UT / V, _G_UT, UP / V, _G_UP, m)
        # alpha = atan2(U_P, U_T) (the kernel's half-angle form differs by
        # the airspeed floor only)
        _lin(g, _G_AL, UT / (V * V), _G_UP, -UP / (V * V), _G_UT, m)
        # omega = w_B . a_x + H'_2 . a_z
        # omega' = w_B' . a_x + s w_B . H'_1 + H''_2 . a_z + s H'_2 . H'_3
        for j in range(3):
            az = s * H[i, 3, j]
            wj = air[1, j]
            g[_G_OM, 3 + j] += s * wj
            g[_G_OM, oHd + 6 + j] += az
            g[_G_OM, 9 + j] += s * Hd[i, 2, j]
            g[_G_OMD, 3 + j] += s * air[2, j]
            g[_G_OMD, oHd + 3 + j] += s * wj
            g[_G_OMD, oHdd + 6 + j] += az
            g[_G_OMD, 9 + j] += s * Hdd[i, 2, j]
            g[_G_OMD, oHd + 6 + j] += s * Hd[i, 3, j]
            g[_G_OMD, oHd + 9 + j] += s * Hd[i, 2, j]
        # A_p = A_0 + w_B' x p + w_B x (w_B x p) + 2 w_B x p' + p''
        wp0 = w1 * p2 - w2 * p1
        wp1 = w2 * p0 - w0 * p2
        wp2 = w0 * p1 - w1 * p0
        ap[0] = (air[3, 0] + (e1 * p2 - e2 * p1) + (w1 * wp2 - w2 * wp1)
                 + 2.0 * (w1 * pd2 - w2 * pd1) + Hdd[i, 0, 0])
        ap[1] = (air[3, 1] + (e2 * p0 - e0 * p2) + (w2 * wp0 - w0 * wp2)
                 + 2.0 * (w2 * pd0 - w0 * pd2) + Hdd[i, 0, 1])
        ap[2] = (air[3, 2] + (e0 * p1 - e1 * p0) + (w0 * wp1 - w1 * wp0)
                 + 2.0 * (w0 * pd1 - w1 * pd0) + Hdd[i, 0, 2])
        # d A_p / d p = [w_B']x + [w_B]x [w_B]x, d A_p / d p' = 2 [w_B]x
        X[0, 0], X[0, 1], X[0, 2] = 0.0, -e2, e1
        X[1, 0], X[1, 1], X[1, 2] = e2, 0.0, -e0
        X[2, 0], X[2, 1], X[2, 2] = -e1, e0, 0.0
        ww = w0 * w0 + w1 * w1 + w2 * w2
        wv = (w0, w1, w2)
        for r in range(3):
            for k in range(3):
                X[r, k] += wv[r] * wv[k] - (ww if r == k else 0.0)
        ap_ = _G_AP
        for r in range(3):
            for k in range(3):
                g[ap_ + r, k] = X[r, k]
            g[ap_ + r, oHdd + r] = 1.0
        g[ap_ + 0, oHd + 1] = -2.0 * w2
        g[ap_ + 0, oHd + 2] = 2.0 * w1
        g[ap_ + 1, oHd + 0] = 2.0 * w2
        g[ap_ + 1, oHd + 2] = -2.0 * w0
        g[ap_ + 2, oHd + 0] = -2.0 * w1
        g[ap_ + 2, oHd + 1] = 2.0 * w0
        # w34 = U_P + b (1/2 - a) omega
        _lin(g, _G_W34, 1.0, _G_UP, b * (0.5 - a), _G_OM, m)
        # wdot_m = -A_p . a_z + U_T omega - a b omega' + v_g' . a_z
        _lin(g, _G_WDM, omega, _G_UT, UT, _G_OM, m)
        _add(g, _G_WDM, -a * b, _G_OMD, m)
        for j in range(3):
            az = s * H[i, 3, j]
            _add(g, _G_WDM, -az, ap_ + j, m)
            g[_G_WDM, 9 + j] += s * (vgd[i, j] - ap[j])
            g[_G_WDM, ovgd + j] += az
        # lambda_0 = b . mu / 2 + h_inf w34 (unsteady, not steady)
        if not (steady or quasi):
            _add(g, _G_LAM, h_inf, _G_W34, m)
            for j in range(N):
                g[_G_LAM, omu + j] += 0.5 * pet[0, j]
        cl_d = 0.0
        cm_d = 0.0
        for k in range(nf):
            cl_d += cld[i, k] * delta[k]
            cm_d += cmd[i, k] * delta[k]
        # q = rho V^2 / 2
        _add(g, _G_Q, rho * V, _G_V, m)
        # Gamma = V (alpha - alpha_0) + b (1/2 - a) omega - lambda_0
        Gam = V * (alpha - P[i, _P_ALPHA0]) + b * (0.5 - a) * omega - lam0
        _lin(g, _G_GAM, alpha - P[i, _P_ALPHA0], _G_V, V, _G_AL, m)
        _lin(g, _G_GAM, 1.0, _G_GAM, b * (0.5 - a), _G_OM, m)
        _add(g, _G_GAM, -1.0, _G_LAM, m)
        # L = rho b cl_a V Gamma + q c cl_d;  D = q c cd0;  Nnc = pi rho b^2 wdot_m
        k0 = rho * b * cla
        _lin(g, _G_L, k0 * Gam, _G_V, k0 * V, _G_GAM, m)
        _add(g, _G_L, c * cl_d, _G_Q, m)
        for k in range(nf):
            g[_G_L, odl + k] += q * c * cld[i, k]
        _add(g, _G_D, c * P[i, _P_CD0], _G_Q, m)
        _add(g, _G_NNC, math.pi * rho * b * b, _G_WDM, m)
        cosa = UT / V
        sina = UP / V
        _lin(g, _G_COS, 1.0 / V, _G_UT, -UT / (V * V), _G_V, m)
        _lin(g, _G_SIN, 1.0 / V, _G_UP, -UP / (V * V), _G_V, m)
        # M = q c^2 (cm0 + cm_d) + b (1/2 + a)(L cos + D sin) + a b Nnc
        #     - pi rho b^3 (U_T omega / 2 + b omega' / 8)
        e = b * (0.5 + a)
        pr = math.pi * rho * b ** 3
        _lin(g, _G_M, c * c * (P[i, _P_CM0] + cm_d), _G_Q, e * cosa, _G_L, m)
        _add(g, _G_M, e * L, _G_COS, m)
        _add(g, _G_M, e * sina, _G_D, m)
        _add(g, _G_M, e * D, _G_SIN, m)
        _add(g, _G_M, a * b, _G_NNC, m)
        _add(g, _G_M, -0.5 * pr * omega, _G_UT, m)
        _add(g, _G_M, -0.5 * pr * UT, _G_OM, m)
        _add(g, _G_M, -0.125 * pr * b, _G_OMD, m)
        for k in range(nf):
            g[_G_M, odl + k] += q * c * c * cmd[i, k]
        # F_y = w (sin L - cos D), F_z = w (cos L + sin D + Nnc)
        _lin(g, _G_FY, w * L, _G_SIN, w * sina, _G_L, m)
        _add(g, _G_FY, -w * D, _G_COS, m)
        _add(g, _G_FY, -w * cosa, _G_D, m)
        _lin(g, _G_FZ, w * L, _G_COS, w * cosa, _G_L, m)
        _add(g, _G_FZ, w * D, _G_SIN, m)
        _add(g, _G_FZ, w * sina, _G_D, m)
        _add(g, _G_FZ, w, _G_NNC, m)
        fy = w * (sina * L - cosa * D)
        fz = w * (cosa * L + sina * D + Nnc)
        wM = w * M
        # f_p = F_y a_y + F_z a_z, f_wy = w M a_z
        for j in range(3):
            ay = H[i, 2, j]
            az = s * H[i, 3, j]
            for k in range(m):
                df[i, j, k] = ay * g[_G_FY, k] + az * g[_G_FZ, k]
                df[i, 6 + j, k] = az * w * g[_G_M, k]
                df[i, 3 + j, k] = 0.0
                df[i, 9 + j, k] = 0.0
            df[i, j, 6 + j] += fy
            df[i, j, 9 + j] += s * fz
            df[i, 6 + j, 9 + j] += s * wM
        # mu' = -(V/b) (A^-1 mu + g w34)
        if quasi:
            for k in range(N):
                for j in range(m):
                    dm[i, k, j] = 0.0
        else:
            r = -V / b
            for k in range(N):
                ck = -(Amu[i, k] + w34 * pet[2, k]) / b
                pk = r * pet[2, k]
                for j in range(m):
                    dm[i, k, j] = ck * g[_G_V, j] + pk * g[_G_W34, j]
                for j in range(N):
                    dm[i, k, omu + j] += r * Ainv[k, j]


@_jit
def scatter_add(f_nodes, nodes, f_strips):
    """f_nodes[nodes[i]] += f_strips[i] (repeated nodes accumulate)."""
    for i in range(nodes.shape[0]):
        nd = nodes[i]
        for r in range(f_strips.shape[1]):
            for j in range(f_strips.shape[2]):
                f_nodes[nd, r, j] += f_strips[i, r, j]


#: the rows of a strip's f (4, 3), row-major, that can be nonzero (a force
#: on the node's position, a moment through a_z: f[1] = f[3] = 0)
F_ROWS = np.array([0, 1, 2, 6, 7, 8])


@_jit
def column_support(J, nodes, lo, hi):
    """lo[i], hi[i]: the range of strain columns outside which the node
    Jacobian rows J[nodes[i]] (., 12, n_s) vanish (the strains between the
    root and the node; lo = hi = 0 for a node that moves with nothing)."""
    ns = J.shape[2]
    for i in range(nodes.shape[0]):
        nd = nodes[i]
        a, b = ns, 0
        for c in range(ns):
            for r in range(12):
                if J[nd, r, c] != 0.0:
                    if c < a:
                        a = c
                    b = c + 1
                    break
        lo[i] = a if b > 0 else 0
        hi[i] = b


@_jit
def chain_kernel(J, nodes, lo, hi, D, out):
    """out (n_s, n_s) += sum_i J_i[F_ROWS]^T D_i J_i: the generalized
    matrix of node-level load derivatives D (n, 6, 12) (rows F_ROWS of the
    loads, columns the 12 entries of H or a rate of H), J_i = J[nodes[i]]
    (12, n_s), over each node's column support [lo, hi) only.  (Row by row
    of ``out``, the six products summed before the store: one pass over
    ``out`` per strip.)"""
    ns = J.shape[2]
    T = np.empty((6, ns))
    for i in range(nodes.shape[0]):
        nd, a, b = nodes[i], lo[i], hi[i]
        for r in range(6):
            for c in range(a, b):
                T[r, c] = 0.0
            for k in range(12):
                d = D[i, r, k]
                if d != 0.0:
                    for c in range(a, b):
                        T[r, c] += d * J[nd, k, c]
        for c1 in range(a, b):
            x0 = J[nd, 0, c1]
            x1 = J[nd, 1, c1]
            x2 = J[nd, 2, c1]
            x3 = J[nd, 6, c1]
            x4 = J[nd, 7, c1]
            x5 = J[nd, 8, c1]
            for c in range(a, b):
                out[c1, c] += (x0 * T[0, c] + x1 * T[1, c] + x2 * T[2, c]
                               + x3 * T[3, c] + x4 * T[4, c] + x5 * T[5, c])


@_jit
def rows_kernel(J, nodes, lo, hi, ss, Dm, out):
    """out (len(ss) N, n_s) = stacked Dm_i J_i over the strips ss: the
    inflow rows of node-level inflow-rate derivatives Dm (n, N, 12)."""
    N = Dm.shape[1]
    out[:, :] = 0.0
    for t in range(ss.shape[0]):
        i = ss[t]
        nd, a, b = nodes[i], lo[i], hi[i]
        for r in range(N):
            o = t * N + r
            for k in range(12):
                d = Dm[i, r, k]
                if d != 0.0:
                    for c in range(a, b):
                        out[o, c] += d * J[nd, k, c]


@_jit
def cols_kernel(J, nodes, lo, hi, ss, Dmu, out):
    """out (n_s, len(ss) N) = J_i[F_ROWS]^T Dmu_i side by side over the
    strips ss: the generalized columns of node-level load derivatives with
    respect to a strip's own states Dmu (n, 6, N)."""
    N = Dmu.shape[2]
    out[:, :] = 0.0
    for t in range(ss.shape[0]):
        i = ss[t]
        nd, a, b = nodes[i], lo[i], hi[i]
        for c in range(a, b):
            for r in range(6):
                x = J[nd, F_ROWS[r], c]
                if x != 0.0:
                    for k in range(N):
                        out[c, t * N + k] += x * Dmu[i, r, k]
