"""The free-flight step of a :class:`~strainbeam_ros.beam.transient.Transient`:
strains and body motion in one Newton iteration (docs/theory/free-flight.md
Secs. 4-5).

Unknowns of a step: the strain increment dq (q, q', q'' move together:
dq, gamma' dq, beta' dq, as in the structural step) and the body-velocity
increment d(beta) (beta' moves by d(beta) / c_b, c_b = h gamma (1 -
alpha_f) / (1 - alpha_m), the first-order generalized-alpha of Sec. 4; the
attitude and position follow from beta by ``FreeBody.advance``).  The
residual is Eq. 68 at the body state of the iterate (gravity rotated into
B by the iterate's attitude) stacked with the six body equations r_B.

Iteration matrix (Sec. 5; with the air loads' derivatives of
beam/free_inflow.py): the strain block is the tangent of the
structural step (``FreeBody.strain_block``: beta' M_FF + gamma' C + K -
dR_ext/d eps + the centrifugal/Euler stiffness + gamma' times the
gyroscopic matrix); the body coupling (M_FB, M_BF, M_BB, C_FB, the
attitude's effect on g_B) from node-level derivatives
(``_matrix_analytic``), or with ``TANGENT = "fd"`` by forward differences
of the whole residual along the consistent increments (the reference the
tests compare with).  Modified Newton (the policy of beam/newton.py) keeps
the factors over steps of the same size while the residual contracts by
``refresh_rate``, or while the measured contraction would reach the
tolerance within the iterations left, and refreshes them otherwise (within
a step too); acceptance on the residual only.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ..errors import SolverError
from .body_motion import skew
from .free_flight import BodyStep, body_state, mass_blocks, rigid_project
from .initial_state import StepState
from .linalg import factor, solve
from . import free_inflow

#: relative (and absolute floor) forward-difference step of the body
#: coupling columns and rows (docs/theory/free-flight.md Sec. 5): about the
#: square root of the round-off, so truncation and cancellation errors
#: are both near 1e-7 relative
FD_STEP = 1e-7


def sync(sim):
    """Gravity in B and the BodyState of the strain equations at the
    attitude and body motion of ``sim.state`` (after a step, a reset or an
    assigned state)."""
    fb, s = sim.free, sim.state.flight
    g = fb.g_body(s.zeta)
    fb.set_gravity(g)
    sim._ff_body = body_state(s.beta, s.betad, g)
    sim._ff_beta = (s.beta, s.betad, s.zeta)       # the air loads' body state (F2)


def initial_body(sim) -> BodyStep:
    """The file's initial body state (free_flight.initial)."""
    spec = sim.model.free_flight
    v = spec.velocity
    if v is None:
        aero = sim.sys.aero
        air = getattr(aero, "air", None) if aero is not None else None
        v = -np.asarray(air.velocity, float) if air is not None else np.zeros(3)
    beta = np.concatenate([np.asarray(v, float), np.asarray(spec.angular_velocity, float)])
    return BodyStep(np.array(spec.position, float), np.array(spec.quaternion, float), beta,
                    np.zeros(6), np.zeros(6))


def residual(sim, q, v, qdd, beta, betad, zeta, t, mu=None):
    """(st, R (n_s + 6,), scale): Eq. 68 and the body equations at the
    iterate (docs/theory/free-flight.md Sec. 2); scale [N] the force level
    of :func:`~strainbeam_ros.beam.newton.step_residual`."""
    fb = sim.free
    g = fb.g_body(zeta)
    fb.set_gravity(g)
    sim._ff_body = body_state(beta, betad, g)
    sim._ff_beta = (beta, betad, zeta)             # the air loads' body state (F2)
    # inflow states (F2, beam/free_inflow.py): the step's iterate's, else the state's
    if sim.aero is not None and mu is None:
        mu = getattr(sim, "_ff_mu", None)
        s = getattr(sim, "_state", None)
        if mu is None:
            mu = (s.mu if s is not None and s.mu is not None
                  else np.zeros((sim.aero.n, sim.aero.N)))
    st, rF, scale = sim._residual(q, v, qdd, t, mu)
    bufs = sim._last_bufs
    sched = sim._thrust_schedules(t)        # (F2) load-file thrust schedules
    if sched is None:
        rB, big = fb.body_rows(st.H, bufs[11], bufs[12], beta, betad, g)
    else:
        held = fb.thrust
        fb.thrust = held + sched
        try:
            rB, big = fb.body_rows(st.H, bufs[11], bufs[12], beta, betad, g)
        finally:
            fb.thrust = held
    return st, np.concatenate([rF, rB]), max(scale, big)


def set_state(sim, t, q, v, lam, flight: BodyStep):
    """StepState at t with consistent accelerations: the residual is affine
    in (q'', beta'), with the mass matrix [[M_FF, M_FB], [M_FB^T, M_BB]]
    (Sec. 2), solved in the least-squares sense where it is singular
    (massless strains get no acceleration)."""
    fb = sim.free
    ns = sim.sys.ns
    zero = np.zeros(6)
    mu = sim._ff_mu = None
    if free_inflow.active(sim):
        # steady inflow at the body state (F2)
        sim._ff_beta = (flight.beta, zero, flight.zeta)
        fb.set_gravity(fb.g_body(flight.zeta))
        mu = free_inflow.steady(sim, t, sim.sys.kin.evaluate(q.reshape(-1, 4), order=0).H)
    elif sim.aero is not None:
        mu = np.zeros((sim.aero.n, sim.aero.N))
    _, R0, _ = residual(sim, q, v, np.zeros(ns), flight.beta, zero, flight.zeta, t, mu)
    mud = None if mu is None else sim._mud_model.copy()
    st = sim.sys.kin.evaluate(q.reshape(-1, 4), order=1)
    M_FB, M_BB = mass_blocks(sim.sys, st, fb.rigid)
    ev = np.linalg.eigvalsh(M_BB)
    if not ev[0] > 1e-12 * max(ev[-1], 1e-300):
        from ..errors import ModelError
        raise ModelError(sim.model.source, "body",
                         "the free aircraft's rigid-body inertia is singular (no mass, or no "
                         "moment of inertia about some axis through its centre of mass): give "
                         "the body or the sections mass and inertia")
    Mf = np.block([[sim.sys.M_FF(st), M_FB], [M_FB.T, M_BB]])
    d = np.sqrt(np.maximum(np.abs(np.diag(Mf)), 1e-300))
    x = sla.lstsq(Mf / np.outer(d, d), -R0 / d, cond=1e-12)[0] / d
    qdd, betad = x[:ns], x[ns:]
    fl = BodyStep(flight.p, flight.zeta, flight.beta, betad, betad.copy())
    sim._state = StepState(t, q, v, qdd, qdd.copy(), lam, mu=mu, mud=mud,
                           bmu=None if mud is None else mud.copy(), flight=fl)
    sim._drop_caches()
    sync(sim)


#: the iteration matrix's body coupling: "analytic" (the node-level
#: derivatives of Sec. 5) or "fd" (forward differences of the residual:
#: n_s + 6 evaluations, the reference the tests compare with)
TANGENT = "analytic"


def iteration_matrix(sim, s, q, v, qdd, beta, betad, zeta, R0, t1, h, bp, gp, cb,
                     method=None, mu=None):
    """The iteration matrix (n_s + 6, n_s + 6) at the iterate (module
    docstring; docs/theory/free-flight.md Sec. 5) at fixed inflow states
    ``mu`` (default: those of the last evaluation); R0 the residual there
    (the last evaluation, whose node loads the analytic blocks read).  With
    air loads it holds their derivatives (beam/free_inflow.py)."""
    method = TANGENT if method is None else method
    if sim.aero is not None and mu is None:
        mu = _mu_of(sim)
    if method == "fd":
        return _matrix_fd(sim, s, q, v, qdd, beta, betad, zeta, R0, t1, h, bp, gp, cb, mu)
    return _matrix_analytic(sim, s, q, v, qdd, beta, betad, zeta, t1, h, bp, gp, cb, mu)


def _mu_of(sim):
    mu = getattr(sim, "_ff_mu", None)
    if mu is None:
        s = getattr(sim, "_state", None)
        mu = (s.mu if s is not None and s.mu is not None
              else np.zeros((sim.aero.n, sim.aero.N)))
    return mu


def _matrix_analytic(sim, s, q, v, qdd, beta, betad, zeta, t1, h, bp, gp, cb, mu):
    """Sec. 5: the strain block of the structural step and the body rows'
    strain columns (``FreeBody.strain_block``); the body columns from the
    node-level derivatives of H_b, a and g_B(zeta(w)) (J^T and Gamma^T of
    M dA - df); the rigid part by central differences of its six
    closed-form equations; the air loads' derivatives
    (free_inflow.air_blocks).  Left out, as in the structural step: the
    strain derivative of J and J' at fixed node accelerations."""
    fb, sys = sim.free, sim.sys
    ns, N = sys.ns, sys.N
    bufs = sim._last_bufs
    Y = bufs[12] - bufs[11]              # inert - f at the iterate
    body = sim._ff_body
    st2 = sys.kin.evaluate(q.reshape(-1, 4), order=2, direction=v.reshape(-1, 4))
    H = st2.H
    Hd = st2.forward(v)
    J = st2.J.reshape(N, 4, 3, ns)
    if sim.aero is not None:
        fb.groups(sim.aero.nodes)
    T = np.zeros((ns + 6, ns + 6))
    T[:ns, :ns], T[ns:, :ns] = fb.strain_block(st2, J, Hd, sim.loads, t1, body, bp, gp, Y)
    g = fb.g_body(zeta)
    vB, w = beta[:3], beta[3:]
    Om = skew(w)
    I3 = np.eye(3)
    for k in range(6):
        e = I3[k % 3]
        if k < 3:
            D = np.zeros((N, 4, 3))
            D[:, 0] = e / cb + np.cross(w, e)
            dg = np.zeros(3)
        else:
            E = skew(e)
            dP = E / cb + E @ Om + Om @ E
            D = H @ dP.T + 2.0 * Hd @ E.T
            D[:, 0] += np.cross(e, vB)
            # zeta_{n+1} turns by h/2 de: g_B -> g_B + h/2 g_B x de (Sec. 4)
            dg = 0.5 * h * np.cross(g, e)
        dY = sys.mass_times(D) - sys.Nw[:, :, None] * dg[None, None, :]
        T[:ns, ns + k] = st2.adjoint(dY)
        T[ns:, ns + k] = rigid_project(H, dY)
    # the rigid part: central differences of its closed-form rows
    for k in range(6):
        dk = FD_STEP * max(1.0, abs(beta[k]))
        rr = []
        for sgn in (1.0, -1.0):
            b2, bd2 = beta.copy(), betad.copy()
            b2[k] += sgn * dk
            bd2[k] += sgn * dk / cb
            z2, _ = fb.advance(s, b2, h)
            rr.append(fb.rigid_residual(b2, bd2, fb.g_body(z2)))
        T[ns:, ns + k] += (rr[0] - rr[1]) / (2 * dk)
    if sim.aero is not None:
        free_inflow.air_blocks(sim, st2, J, beta, betad, zeta, s, t1, h, bp, gp, cb, mu, T)
    return T


def _matrix_fd(sim, s, q, v, qdd, beta, betad, zeta, R0, t1, h, bp, gp, cb, mu):
    """The iteration matrix by forward differences of the whole residual
    at fixed inflow states (the strain block's strain columns too)."""
    fb, sys = sim.free, sim.sys
    ns = sys.ns
    body = sim._ff_body
    T = np.zeros((ns + 6, ns + 6))
    for k in range(6):
        dk = FD_STEP * max(1.0, abs(beta[k]))
        b2, bd2 = beta.copy(), betad.copy()
        b2[k] += dk
        bd2[k] += dk / cb
        z2, _ = fb.advance(s, b2, h)
        T[:, ns + k] = (residual(sim, q, v, qdd, b2, bd2, z2, t1, mu)[1] - R0) / dk
    for j in range(ns):
        dj = FD_STEP * max(1.0, abs(q[j]))
        q2, v2, a2 = q.copy(), v.copy(), qdd.copy()
        q2[j] += dj
        v2[j] += gp * dj
        a2[j] += bp * dj
        T[:, j] = (residual(sim, q2, v2, a2, beta, betad, zeta, t1, mu)[1] - R0) / dj
    # back to the iterate (its evaluation, gravity and body state)
    residual(sim, q, v, qdd, beta, betad, zeta, t1, mu)
    sim._ff_body = body
    return T


def _converges(rate, rel, tol, left):
    """The linear contraction ``rate`` takes ``rel`` below ``tol`` in at
    most ``left`` more iterations (with one to spare)."""
    if not rate < 1.0:
        return False
    return np.log(tol / rel) / np.log(rate) <= left - 1


def step(sim, h):
    """One generalized-alpha step of size h [s] of a free model (module
    docstring).  Returns the residual evaluations made."""
    from .transient import _same_step
    am, af, gamma, beta_n = sim.am, sim.af, sim.gamma, sim.beta
    fb = sim.free
    ns = sim.sys.ns
    P = sim.policy
    s = sim.state
    fs = s.flight
    t1 = s.t + h
    q, v, qdd, extrapolate = sim._predict(h)
    # body: rates extrapolated like the strain accelerations (the two are
    # coupled through M_FB: a mixed predictor starts far from the solution),
    # first-order generalized-alpha (Sec. 4)
    if extrapolate and fs.betad_prev is not None:
        betad = 2.0 * fs.betad - fs.betad_prev
    else:
        betad = fs.betad.copy()
    b1 = (af * fs.betad - am * fs.b + (1 - af) * betad) / (1 - am)
    beta = fs.beta + h * ((1 - gamma) * fs.b + gamma * b1)
    cb = h * gamma * (1 - af) / (1 - am)
    bp = (1 - am) / (beta_n * h * h * (1 - af))
    gp = gamma / (beta_n * h)
    if sim._lu is not None and not _same_step(sim._lu_h, h):
        sim._lu = None
    inflow = free_inflow.active(sim)
    if inflow:                               # (F2) Peters inflow, staggered
        mu, mud, cmu = free_inflow.predict(sim, s, h)
        blocks = None
    mu_eval = _mu_of(sim) if sim.aero is not None and not inflow else None
    rel_prev = np.inf
    for it in range(1, sim.max_iter + 1):
        zeta, p = fb.advance(fs, beta, h)
        if inflow:
            sim._ff_mu = mu_eval = mu
        st, R, scale = residual(sim, q, v, qdd, beta, betad, zeta, t1)
        if not np.all(np.isfinite(R)):
            raise SolverError("non-finite residual", iterations=it)
        rel = float(np.abs(R).max() / scale)
        if inflow:
            mu, mud, rmu, blocks = free_inflow.correct(sim, st, mu, mud, cmu, blocks)
            rel = max(rel, rmu)
        if rel < sim.tol:
            break
        rate = rel / rel_prev
        # refreshed when the contraction is slow, within a step too (the
        # body coupling is strongly nonlinear in w: quasi-Newton rates),
        # unless the measured rate reaches tol within the iterations left
        # (in a gust the staggered inflow states bound the rate whatever
        # the matrix: a refresh then costs about thirty evaluations and
        # saved 0.4 per step; docs/theory/free-flight.md Sec. 5)
        if sim._lu is None or (rate > P.refresh_rate
                               and not _converges(rate, rel, sim.tol, sim.max_iter - it)):
            # (at the inflow states of the evaluation: the correction
            # above has moved mu on)
            sim._refactor(factor(iteration_matrix(sim, fs, q, v, qdd, beta, betad, zeta, R,
                                                  t1, h, bp, gp, cb, mu=mu_eval)), h)
        rel_prev = rel
        d = solve(sim._lu, R)
        np.negative(d, out=d)
        dq = d[:ns]
        q = q + dq
        v = v + gp * dq
        qdd = qdd + bp * dq
        beta = beta + d[ns:]
        betad = betad + d[ns:] / cb
    else:
        sim._not_converged(rel)
    bufs = sim._last_bufs
    if inflow:
        sim._accept(h, rel, st, q, v, qdd, s.lam, bufs, mu, mud)
        sim._ff_mu = None
    else:
        sim._accept(h, rel, st, q, v, qdd, s.lam, bufs)
    b = (af * fs.betad - am * fs.b + (1 - af) * betad) / (1 - am)
    sim._state.flight = BodyStep(p, zeta, beta, betad, b, fs.betad)
    return it
