"""Compiled (numba) element exponentials of the kinematics: the closed-form
exponential of an element's strain and its strain derivatives
(docs/theory/beam.md Sec. 2, "Element exponential", and Sec. 3).

Part of the compiled kinematics (index: :mod:`._kernels`).  Scalar loops
over elements compiled once (``cache=True``: the machine code is kept on
disk, in the package's kernel cache, :mod:`._kernel_cache`), so the per-call cost is
the call itself (about a microsecond per array argument).  ``_jit`` is the
one numba decorator of the beam kernels (the tree, mass, equation-of-motion
and linear-algebra kernels import it from here).

Notation as in :mod:`.kinematics`: ``theta = s k``, ``x = |theta|^2``,
``W = s Omega = -[theta]x``, ``T = theta theta^T``, and the series
``f_n(x) = sum_k (-x)^k / (2k+n)!`` (``f_0 = cos phi``, ``f_1 = sin phi /
phi``, ...).  In the 4-row form ``E = [[1, t^T], [0, R]]`` with

    R = F_0(theta),   t = (1 + eps_x) s P(theta)[0],
    F_o(theta) = f_o I + f_{o+1} W + f_{o+2} T,   P = F_1,

and every strain derivative follows from the derivatives of ``F_o`` in
theta (``dx/dtheta_j = 2 theta_j``, ``f_n' = (n f_{n+2} - f_{n+1}) / 2``).
"""

from __future__ import annotations

import math

import numpy as np

try:
    import numba as _nb
except ImportError as exc:  # pragma: no cover - exercised only without numba
    raise ImportError(
        "strainbeam_ros needs numba for its compiled kinematics kernels: install it with "
        "'pip install numba' (or 'pip install -r requirements.txt'; on a ROS 2 install: "
        "rosdep install --from-paths . (python3-numba) or 'sudo apt install python3-numba')"
    ) from exc

from ._kernel_cache import package_cache

# the package's kernel cache (read-only installs, content stamps): _kernel_cache.py
_jit = package_cache(_nb.njit(cache=True, nogil=True, fastmath=False))

_NSER = 8
_XSER = 0.25     # series below (phi < 0.5): truncation < 0.25^8 / 16! ~ 1e-18
_SER = np.array([[(-1.0) ** k / math.factorial(2 * k + n) for n in range(8)]
                 for k in range(_NSER)])                      # (k, n)
_INVF = np.array([1.0 / math.factorial(n) for n in range(8)])


@_jit
def _f_values(x, f, f1, f2, nf):
    """f_0..f_{nf-1}(x) into f; their x-derivatives f1 (n < nf-2) and f2
    (n < nf-4).  Series below _XSER, sin/cos and the recursion
    f_m = (1/(m-2)! - f_{m-2}) / x above (loses at most ~1e-11 relative in
    f_7, used only in second derivatives)."""
    if x < _XSER:
        # powers of x once for all n (the same sums, term by term)
        for n in range(nf):
            f[n] = 0.0
        xp = 1.0
        for k in range(_NSER):
            for n in range(nf):
                f[n] += _SER[k, n] * xp
            xp *= x
    else:
        phi = math.sqrt(x)
        f[0] = math.cos(phi)
        f[1] = math.sin(phi) / phi
        for m in range(2, nf):
            f[m] = (_INVF[m - 2] - f[m - 2]) / x
    for n in range(nf - 2):
        f1[n] = 0.5 * (n * f[n + 2] - f[n + 1])
    for n in range(nf - 4):
        f2[n] = 0.5 * (n * f1[n + 2] - f1[n + 1])


#: _WJ[j, r, b] = d(-[theta]x)[r, b] / d theta_j: W[0,1] = th_z, W[0,2] =
#: -th_y, W[1,2] = th_x (antisymmetric); constant tables instead of index
#: arithmetic in the inner loops
_WJ = np.zeros((3, 3, 3))
_WJ[2, 0, 1], _WJ[2, 1, 0] = 1.0, -1.0
_WJ[1, 0, 2], _WJ[1, 2, 0] = -1.0, 1.0
_WJ[0, 1, 2], _WJ[0, 2, 1] = 1.0, -1.0
_I3 = np.eye(3)


@_jit
def _w_sign(j, r, b):
    """_WJ[j, r, b] (+1, -1 or 0) from the indices: non-zero when r != b
    and j is the third axis, positive for (r, b) in cyclic order."""
    if r == b or j != 3 - r - b:
        return 0
    return 1 if (b - r) % 3 == 1 else -1


@_jit
def _w_entry(th, r, b):
    """W[r, b] = (-[theta]x)[r, b]: 0 on the diagonal, else +-theta of
    the third axis (the table sum of _WJ less its exact-zero terms)."""
    if r == b:
        return 0.0
    m = 3 - r - b
    return th[m] if (b - r) % 3 == 1 else -th[m]


@_jit
def _F_all(th, f, f1, f2, o, nr, level, F, dF, d2F):
    """F_o(theta) rows 0..nr-1 into F (3, 3); for level >= 1 dF[j] =
    dF/dtheta_j; for level >= 2 d2F[i, j] = d2F/dtheta_i dtheta_j.  F and
    dF are written term by term without the products by the exact zeros
    and ones of I, W's and T's derivative tables (the same sums: they
    are the work of every residual evaluation)."""
    for r in range(nr):
        for b in range(3):
            w = _w_entry(th, r, b)
            t = th[r] * th[b]
            diag = r == b
            if diag:
                F[r, b] = f[o] + f[o + 2] * t
            else:
                F[r, b] = f[o + 1] * w + f[o + 2] * t
            if level >= 1:
                if diag:
                    c1 = f1[o] + f1[o + 2] * t                          # dF/dx
                else:
                    c1 = f1[o + 1] * w + f1[o + 2] * t
                for j in range(3):
                    # dW/dtheta_j (0, +-1) and dT/dtheta_j at (r, b)
                    val = 2.0 * th[j] * c1
                    sg = _w_sign(j, r, b)
                    if sg > 0:
                        val += f[o + 1]
                    elif sg < 0:
                        val -= f[o + 1]
                    if r == j and b == j:
                        val += f[o + 2] * (th[b] + th[r])
                    elif r == j:
                        val += f[o + 2] * th[b]
                    elif b == j:
                        val += f[o + 2] * th[r]
                    dF[j, r, b] = val
                    if level >= 2:
                        d = _I3[r, b]
                        wj = _WJ[j, r, b]
                        tj = _I3[r, j] * th[b] + _I3[b, j] * th[r]
                        g1 = f1[o + 1] * wj + f1[o + 2] * tj             # d(dF/dx)/dtheta_j, fixed x part
                        c2 = f2[o] * d + f2[o + 1] * w + f2[o + 2] * t
                        for i in range(j + 1):
                            wi = _WJ[i, r, b]
                            ti = _I3[r, i] * th[b] + _I3[b, i] * th[r]
                            tij = _I3[r, i] * _I3[b, j] + _I3[r, j] * _I3[b, i]
                            val = (4.0 * th[i] * th[j] * c2
                                   + 2.0 * th[j] * (f1[o + 1] * wi + f1[o + 2] * ti)
                                   + 2.0 * th[i] * g1 + f[o + 2] * tij)
                            if i == j:
                                val += 2.0 * c1
                            d2F[i, j, r, b] = val
                            d2F[j, i, r, b] = val


@_jit
def _F_dir(th, dth, f, f1, f2, o, nr, Fd, Fdd):
    """First and second derivatives of F_o(theta) rows 0..nr-1 along dth:
    Fd = 2 (th.dth) C1 + f_{o+1} W(dth) + f_{o+2} (dth th^T + th dth^T),
    Fdd = 2 |dth|^2 C1 + 4 (th.dth)^2 C2
          + 4 (th.dth) (f'_{o+1} W(dth) + f'_{o+2} (dth th^T + th dth^T))
          + 2 f_{o+2} dth dth^T,
    C_l = d^l/dx^l of the coefficients (f_o I + f_{o+1} W + f_{o+2} T)."""
    xd = th[0] * dth[0] + th[1] * dth[1] + th[2] * dth[2]
    xdd = dth[0] * dth[0] + dth[1] * dth[1] + dth[2] * dth[2]
    for r in range(nr):
        for b in range(3):
            w = _w_entry(th, r, b)
            wd = _w_entry(dth, r, b)
            t = th[r] * th[b]
            td = dth[r] * th[b] + th[r] * dth[b]
            if r == b:
                # (the products by d = 1 and w = wd = 0 left out)
                c1 = f1[o] + f1[o + 2] * t
                c2 = f2[o] + f2[o + 2] * t
                Fd[r, b] = 2.0 * xd * c1 + f[o + 2] * td
            else:
                c1 = f1[o + 1] * w + f1[o + 2] * t
                c2 = f2[o + 1] * w + f2[o + 2] * t
                Fd[r, b] = 2.0 * xd * c1 + f[o + 1] * wd + f[o + 2] * td
            Fdd[r, b] = (2.0 * xdd * c1 + 4.0 * xd * xd * c2
                         + 4.0 * xd * (f1[o + 1] * wd + f1[o + 2] * td)
                         + 2.0 * f[o + 2] * dth[r] * dth[b])


@_jit
def exp_kernel(eps, s, emap, order, v, E, dE, d2E, dEv, d2Ev):
    """Element exponentials of the joints k = 0..K-1: strain eps[emap[k]]
    (4,), length s[k].  order 0: E (K, 4, 4); 1: + dE (K, 4, 4, 4); 2: +
    d2E (K, 4, 4, 4, 4).  With v (n, 4) non-empty (order >= 1) also the
    directional derivatives dEv, d2Ev (K, 4, 4) along v[emap[k]]."""
    K = s.shape[0]
    directional = v.shape[0] > 0 and order >= 1
    level = order if order < 2 else 2
    nf = 8 if (order >= 2 or directional) else 2 * level + 4
    dth = np.zeros(3)
    Rd = np.zeros((3, 3))
    Rdd = np.zeros((3, 3))
    Pd = np.zeros((3, 3))
    Pdd = np.zeros((3, 3))
    f = np.zeros(8)
    f1 = np.zeros(8)
    f2 = np.zeros(8)
    th = np.zeros(3)
    R = np.zeros((3, 3))
    P = np.zeros((3, 3))
    dR = np.zeros((3, 3, 3))
    dP = np.zeros((3, 3, 3))
    d2R = np.zeros((3, 3, 3, 3))
    d2P = np.zeros((3, 3, 3, 3))
    for k in range(K):
        e = emap[k]
        sk = s[k]
        one_s = (1.0 + eps[e, 0]) * sk
        x = 0.0
        for c in range(3):
            th[c] = sk * eps[e, 1 + c]
            x += th[c] * th[c]
        _f_values(x, f, f1, f2, nf)
        _F_all(th, f, f1, f2, 0, 3, level, R, dR, d2R)
        _F_all(th, f, f1, f2, 1, 1, level, P, dP, d2P)
        Ek = E[k]
        for a in range(4):
            for b in range(4):
                Ek[a, b] = 0.0
        Ek[0, 0] = 1.0
        for b in range(3):
            Ek[0, 1 + b] = one_s * P[0, b]
            for r in range(3):
                Ek[1 + r, 1 + b] = R[r, b]
        if order < 1:
            continue
        dk = dE[k]
        for j in range(4):
            for a in range(4):
                for b in range(4):
                    dk[j, a, b] = 0.0
        for b in range(3):
            dk[0, 0, 1 + b] = sk * P[0, b]
            for j in range(3):
                dk[1 + j, 0, 1 + b] = one_s * sk * dP[j, 0, b]
                for r in range(3):
                    dk[1 + j, 1 + r, 1 + b] = sk * dR[j, r, b]
        if directional:
            v0s = v[e, 0] * sk
            for c in range(3):
                dth[c] = sk * v[e, 1 + c]
            _F_dir(th, dth, f, f1, f2, 0, 3, Rd, Rdd)
            _F_dir(th, dth, f, f1, f2, 1, 1, Pd, Pdd)
            for a in range(4):
                for b in range(4):
                    dEv[k, a, b] = 0.0
                    d2Ev[k, a, b] = 0.0
            for b in range(3):
                dEv[k, 0, 1 + b] = v0s * P[0, b] + one_s * Pd[0, b]
                d2Ev[k, 0, 1 + b] = 2.0 * v0s * Pd[0, b] + one_s * Pdd[0, b]
                for r in range(3):
                    dEv[k, 1 + r, 1 + b] = Rd[r, b]
                    d2Ev[k, 1 + r, 1 + b] = Rdd[r, b]
        if order < 2:
            continue
        d2k = d2E[k]
        for i in range(4):
            for j in range(4):
                for a in range(4):
                    for b in range(4):
                        d2k[i, j, a, b] = 0.0
        s2 = sk * sk
        for b in range(3):
            for j in range(3):
                d2k[0, 1 + j, 0, 1 + b] = s2 * dP[j, 0, b]
                d2k[1 + j, 0, 0, 1 + b] = s2 * dP[j, 0, b]
                for i in range(3):
                    d2k[1 + i, 1 + j, 0, 1 + b] = one_s * s2 * d2P[i, j, 0, b]
                    for r in range(3):
                        d2k[1 + i, 1 + j, 1 + r, 1 + b] = s2 * d2R[i, j, r, b]
