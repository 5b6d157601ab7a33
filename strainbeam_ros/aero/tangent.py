"""Generalized air-load tangents of :class:`~strainbeam_ros.aero.strips.AeroModel`
(docs/theory/aerodynamics.md Secs. 5 and 5.1): the analytic node-level
derivatives of every strip (:meth:`AeroModel.node_jacobians`, compiled in
aero/_kernels.py ``strip_tangents``) chained with the strip nodes' rows of
J_he into the stiffness, damping, apparent mass and inflow couplings.

The chains run in compiled code (aero/_kernels.py ``chain_kernel``,
``rows_kernel``, ``cols_kernel``) over each strip node's column support:
the strains between the root and the node, outside which its J_he rows
vanish (about a third of the dense products on a wing).  ``aero`` below is
the AeroModel (these are its methods' bodies, kept apart so that the load
model and the tangent assembly stay readable on their own).
"""

from __future__ import annotations

import numpy as np

from . import _kernels as _ak


#: the entries of a strip's f (4, 3), row-major, that can be nonzero: a
#: force on the node's position and a moment through a_z (f[:, 1] and
#: f[:, 3] are zero: module docstring)
F_ROWS = _ak.F_ROWS


def support(Jn):
    """Column support [lo, hi) (n,) of per-strip node Jacobians Jn (n, 12,
    n_s), C-contiguous, and the strip numbers 0..n-1 (the kernels' node
    index into Jn)."""
    n = Jn.shape[0]
    idx = np.arange(n, dtype=np.int64)
    lo = np.empty(n, np.int64)
    hi = np.empty(n, np.int64)
    _ak.column_support(Jn, idx, lo, hi)
    return idx, lo, hi


def chain(Jn, D, sup=None):
    """sum_n Jn_n^T D_n Jn_n for per-strip node Jacobians D (n, 12, 12)
    (loads conjugate to H: only the rows F_ROWS of D carry load) and Jn
    (n, 12, n_s): the generalized matrix of a node-level derivative
    (compiled, over each node's column support: aero/_kernels.py
    chain_kernel)."""
    Jn = np.ascontiguousarray(Jn, float)
    idx, lo, hi = support(Jn) if sup is None else sup
    ns = Jn.shape[2]
    out = np.zeros((ns, ns))
    Df = D[:, F_ROWS] if D.shape[1] == 12 else D
    _ak.chain_kernel(Jn, idx, lo, hi, np.ascontiguousarray(Df, float), out)
    return out


def strip_jacobian_rows(aero, st):
    """(Jn (n, 12, n_s) C-contiguous, its column support): the strip
    nodes' rows of J_he."""
    Jn = np.ascontiguousarray(st.J[aero.nodes].reshape(aero.n, 12, -1))
    return Jn, support(Jn)


def inflow_rows(aero, Jn, sup, Dm):
    """Stacked Dm_s Jn_s (n_mu, n_s) over the state strips."""
    idx, lo, hi = sup
    ss = aero.state_strips.astype(np.int64)
    out = np.empty((len(ss) * aero.N, Jn.shape[2]))
    _ak.rows_kernel(Jn, idx, lo, hi, ss, np.ascontiguousarray(Dm), out)
    return out


def state_columns(aero, Jn, sup, Dmu):
    """G_mu (n_s, n_mu): Jn_s[F_ROWS]^T Dmu_s side by side over the
    state strips (Dmu (n, 6, N))."""
    idx, lo, hi = sup
    ss = aero.state_strips.astype(np.int64)
    out = np.empty((Jn.shape[2], len(ss) * aero.N))
    _ak.cols_kernel(Jn, idx, lo, hi, ss, np.ascontiguousarray(Dmu), out)
    return out


def linear_blocks(aero, st, mu0=None, Hd=None, Hdd=None, inputs=True, delta=None,
                  v_gust=None, vdot_gust=None, body=None):
    """AeroModel.linear_blocks (its docstring): the node tangent at the
    state, chained block by block."""
    H = st.H[aero.nodes]
    mu0 = aero.steady_states(H, body=body) if mu0 is None else mu0
    df, dm, fs = aero._node_tangent(H, Hd, Hdd, mu0, False, delta, v_gust, vdot_gust, body)
    sl = aero._group_slices()
    f = aero.full_loads(fs, st.H.shape[0])
    Jn, sup = strip_jacobian_rows(aero, st)
    n, ns = aero.n, Jn.shape[2]
    fr = F_ROWS
    dfr = df[:, fr]
    KA = st.hessian_contract(f) + chain(Jn, dfr[:, :, sl["H"]], sup)
    CA = chain(Jn, dfr[:, :, sl["Hd"]], sup)
    MA = -chain(Jn, dfr[:, :, sl["Hdd"]], sup)
    ss = aero.state_strips
    N = aero.N
    nss = len(ss)
    G = state_columns(aero, Jn, sup, dfr[:, :, sl["mu"]])
    Weps = inflow_rows(aero, Jn, sup, dm[:, :, sl["H"]])
    Wepsd = inflow_rows(aero, Jn, sup, dm[:, :, sl["Hd"]])
    Amu = np.zeros((nss, N, nss, N))
    ar = np.arange(nss)
    Amu[ar, :, ar, :] = dm[ss][:, :, sl["mu"]]
    Amu = Amu.reshape(nss * N, nss * N)
    out = dict(K_A=KA, C_A=CA, M_A=MA, G_mu=G, W_eps=Weps, W_epsd=Wepsd, A_mu=Amu,
               mu0=mu0, f=f)
    if inputs:
        Jt = np.ascontiguousarray(Jn[:, fr].reshape(6 * n, ns).T)
        for name, key, kmu in (("delta", "B_delta", "Bmu_delta"),
                               ("gust", "B_gust", "Bmu_gust"),
                               ("gust_rate", "B_gust_rate", None)):
            out[key] = Jt @ dfr[:, :, sl[name]].reshape(6 * n, -1)
            if kmu is not None:
                out[kmu] = dm[ss][:, :, sl[name]].reshape(nss * N, -1)
    return out


def iteration_blocks(aero, st, mu, Hd, Hdd, bp, gp, delta=None, v_gust=None,
                     vdot_gust=None, body=None):
    """AeroModel.iteration_blocks (its docstring): one chain of the
    combined node derivative dF/dH + gp dF/dH' + bp dF/dH'' instead of
    three, and the inflow rows of dmu'/dH + gp dmu'/dH'."""
    H = st.H[aero.nodes]
    df, dm, fs = aero._node_tangent(H, Hd, Hdd, mu, False, delta, v_gust, vdot_gust, body)
    sl = aero._group_slices()
    f = aero.full_loads(fs, st.H.shape[0])
    Jn, sup = strip_jacobian_rows(aero, st)
    dfr = df[:, F_ROWS]
    Dc = dfr[:, :, sl["H"]] + gp * dfr[:, :, sl["Hd"]] + bp * dfr[:, :, sl["Hdd"]]
    TA = st.hessian_contract(f) + chain(Jn, Dc, sup)
    ss = aero.state_strips
    W = inflow_rows(aero, Jn, sup, dm[:, :, sl["H"]] + gp * dm[:, :, sl["Hd"]])
    G = state_columns(aero, Jn, sup, dfr[:, :, sl["mu"]])
    return dict(T_A=TA, G_mu=G, W=W, A_mu_blocks=dm[ss][:, :, sl["mu"]], f=f)
