"""Air loads and Peters inflow states in the free-flight step (F2;
docs/theory/flight-dynamics.md Sec. 3, docs/theory/time-integration.md
Sec. 3, docs/theory/free-flight.md Sec. 5).

The free step (beam/free_step.py) integrates the inflow states of the
unsteady strips with the same first-order generalized-alpha form as the
prescribed-motion step (the auxiliary rate ``bmu``, the same alpha_m,
alpha_f, gamma).  Inside its Newton loop the inflow equations are solved
staggered: after each residual evaluation (which leaves the model rates
``mu'_model(mu, eps, beta)`` in ``sim._mud_model``) the inflow residual
``r_mu = mu' - mu'_model`` is corrected by one Newton step of its own exact
block per strip, ``(I + c_mu (V/b) A^-1) d(mu') = -r_mu`` (``mu'_model`` is
affine in mu with slope ``-(V/b) A^-1``; V the strip's airspeed of the last
evaluation), ``mu += c_mu d(mu')``; the structural and body unknowns see
the updated states at the next evaluation (block Gauss-Seidel: the coupling
through the lift is weak against the mass term at flight time steps, and
the step is accepted on both residuals).  (Measured: solving the inflow
states in the same linear system as the strains, with the lift's
dependence on mu and mu'_model's on the strains and body velocities in the
iteration matrix, took 15 % fewer iterations on the HALE aircraft but let
the round-off in a mirror-symmetric aircraft's lateral motion grow ten
times faster than this correction does.)

The strain and body block of the iteration matrix carries the air loads'
derivatives at the inflow states of the iterate (:func:`air_blocks`):

* strain and body rows, strain columns: the strips' node Jacobians
  (``AeroModel.node_jacobians``) along the consistent increments
  ``dH = J dq``, ``dH' = gamma' J dq``, ``dH'' = beta' J dq`` (with the load
  Hessian of the air loads), projected by J^T and by the rigid motions;
* every row, body columns: central differences of the strip evaluation
  along the consistent body increment (beta, beta' = beta / c_b and the
  attitude the step's midpoint rule gives), which covers the air velocity,
  the rotation terms, the apparent mass of B's acceleration and a world
  gust's dependence on where B is.

The node-level products run over the strips of one member tree at a time
(a strip's loads depend only on the strains of its own tree), so their
cost grows with the trees' sizes, not with n_s^2 per strip."""

from __future__ import annotations

import numpy as np

from . import _eom_kernels as _eom
from . import _free_kernels as _fk
from .free_flight import moment_sum

#: the strip rows of f (4, 3), row-major, that carry load (a force on the
#: position row and a moment through a_z: aero/strips.py)
_F_ROWS = np.array([0, 1, 2, 6, 7, 8])


def active(sim) -> bool:
    """True when the model has unsteady strips (inflow states)."""
    aero = sim.aero
    return aero is not None and bool(aero.n_states)


def steady(sim, t, H):
    """Steady inflow states (n, N) at the body state of ``sim._ff_beta``."""
    aero = sim.aero
    vg = sim._gust(t, H)[0]
    return aero.steady_states(H[aero.nodes], v_gust=vg, body=sim._air(t))


def predict(sim, s, h):
    """(mu, mud, cmu): the constant-rate predictor of the step's start."""
    mud = s.mud.copy()
    b1 = np.empty(mud.size)
    _eom.alpha_rate_kernel(sim.af, sim.am, s.mud.ravel(), s.bmu.ravel(), mud.ravel(), b1)
    mu = s.mu + h * ((1 - sim.gamma) * s.bmu + sim.gamma * b1.reshape(mud.shape))
    cmu = h * sim.gamma * (1 - sim.af) / (1 - sim.am)
    return mu, mud, cmu


def air_blocks(sim, st2, J, beta, betad, zeta, s, t1, h, bp, gp, cb, mu, T):
    """Add the air loads' derivatives to the (n_s + 6) iteration matrix T
    (in place) at the iterate of the last residual evaluation (module
    docstring): J (N, 4, 3, n_s) the node Jacobian there, mu (n, N) its
    inflow states [m/s]; h [s] the step, bp, gp, cb its generalized-alpha
    factors (beam/free_step.py)."""
    aero, sys, fb = sim.aero, sim.sys, sim.free
    ns, N = sys.ns, sys.N
    nd = aero.nodes
    bufs = sim._last_bufs
    H = st2.H
    Hd, acc = bufs[7], bufs[8]
    vg, vgd = sim._gust(t1, H)
    delta = sim._flaps(t1)
    air = sim._air(t1)
    jac = aero.node_jacobians(H[nd], Hd[nd], acc[nd], mu=mu, wrt=("H", "Hd", "Hdd"),
                              delta=delta, v_gust=vg, vdot_gust=vgd, body=air)
    fs, _ = aero.strip_loads(H[nd], Hd[nd], acc[nd], mu, delta=delta, v_gust=vg,
                                vdot_gust=vgd, body=air)
    # the load Hessian of the air loads (their f at fixed node loads)
    T[:ns, :ns] -= st2.hessian_contract(aero.full_loads(fs, N))
    Dn = jac["H"][0] + gp * jac["Hd"][0] + bp * jac["Hdd"][0]        # (n, 12, 12)
    Hs = H[nd]
    for nodes, cols, strips, _ in sim.free.groups(nd):
        if not strips.size:
            continue
        Jn = J[nd[strips]][..., cols].reshape(len(strips), 12, len(cols))
        X = Dn[strips] @ Jn                                           # (k, 12, nc)
        Jr = Jn[:, _F_ROWS].reshape(-1, len(cols))
        T[np.ix_(cols, cols)] -= Jr.T @ X[:, _F_ROWS].reshape(-1, len(cols))
        X4 = X.reshape(len(strips), 4, 3, len(cols))
        T[ns:ns + 3, cols] -= X4[:, 0].sum(axis=0)
        T[ns + 3:, cols] -= moment_sum(Hs[strips], X4)
    # body columns: central differences of the strips along the consistent
    # body increment (central: a mirror-symmetric state gets lateral
    # columns without the even, symmetric part a one-sided difference
    # leaves); the strips' body state is sim._ff_beta, restored after
    held = sim._ff_beta
    try:
        for k in range(6):
            dk = _FD_STEP * max(1.0, abs(beta[k]))
            ev = []
            for sgn in (1.0, -1.0):
                b2, bd2 = beta.copy(), betad.copy()
                b2[k] += sgn * dk
                bd2[k] += sgn * dk / cb
                z2, _ = fb.advance(s, b2, h)
                sim._ff_beta = (b2, bd2, z2)
                ev.append(sim._strip_eval(st2, Hd, acc, mu, t1))
            df = aero.full_loads((ev[0][0] - ev[1][0]) / (2.0 * dk), N)
            T[:ns, ns + k] -= st2.adjoint(df)
            T[ns:ns + 3, ns + k] -= df[:, 0].sum(axis=0)
            T[ns + 3:, ns + k] -= moment_sum(H, df)
    finally:
        sim._ff_beta = held
def _speed(sim, st):
    """Per-strip airspeed [m/s] of the last evaluation's body motion (its
    rigid part: enough for the Newton block)."""
    aero = sim.aero
    H = st.H[aero.nodes]
    _, _, d = aero.strip_loads(H, steady=True, details=True, body=sim._air(sim.t))
    return np.maximum(np.asarray(d["V"], float), 1e-6)


def correct(sim, st, mu, mud, cmu, blocks=None):
    """One staggered Newton correction of the inflow states after a
    residual evaluation at ``st``: returns (mu, mud, rel, blocks), rel the
    inflow residual relative to its scale (as the prescribed step's);
    ``blocks`` the LU factors (lu (k, N, N), piv (k, N)) of the strips'
    blocks and the scale's speeds (V/b [1/s], the floor [m/s^2]), made at the first correction of a step (the airspeed of its
    evaluation) and kept for the step's later ones (compiled:
    beam/_free_kernels.py)."""
    aero = sim.aero
    ss = aero.state_strips
    if blocks is None:
        V = np.ascontiguousarray(_speed(sim, st)[ss])
        N = aero.N
        lu = np.empty((len(ss), N, N))
        piv = np.empty((len(ss), N), np.int32)
        _fk.inflow_factor_kernel(V, np.ascontiguousarray(aero.b[ss], float), float(cmu),
                                 np.ascontiguousarray(aero.Ainv, float), lu, piv)
        vb = aero.speed / aero.b.min()
        blocks = (lu, piv, vb, sim.policy.inflow_floor * vb * max(aero.speed, 1e-6))
    lu, piv, vb, floor = blocks
    mu2, mud2, stats = np.empty_like(mu), np.empty_like(mud), np.empty(4)
    _fk.inflow_correct_kernel(mu, mud, sim._mud_model, ss, lu, piv, float(cmu), mu2, mud2, stats)
    smu = max(stats[1], stats[2], vb * stats[3], floor)
    return mu2, mud2, float(stats[0] / smu), blocks


#: relative (and absolute floor) step of the central differences of the air
#: loads' body columns: about the cube root of the round-off, where the
#: truncation (1e-10 relative, even in the step: it keeps a symmetric state's
#: symmetry) and the round-off of the difference (1e-11) balance; the
#: lateral rows of a mirror-symmetric aircraft see only the round-off
_FD_STEP = 1e-4
