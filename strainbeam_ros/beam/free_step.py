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

Iteration matrix (Sec. 5): the strain block is the exact tangent of the
structural step (``FreeBody.strain_block``: beta' M_FF + gamma' C + K -
dR_ext/d eps + the centrifugal/Euler stiffness + gamma' times the
gyroscopic matrix); the six body columns (every row) and the body rows'
strain columns are forward differences of the whole residual with the
consistent increments above (step 1e-7 relative, floor 1e-7 absolute),
so they hold every coupling (M_FB, M_BF, C_FB, the attitude's effect on
g_B, the thrust) without a hand-derived term that could drift from the
residual.  Modified Newton (the policy of beam/newton.py) keeps the
factors over steps of the same size; acceptance on the residual only.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ..errors import SolverError
from . import _eom_kernels as _eom
from .free_flight import BodyStep, body_state, mass_blocks
from .initial_state import StepState
from .linalg import factor, solve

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


def residual(sim, q, v, qdd, beta, betad, zeta, t):
    """(st, R (n_s + 6,), scale): Eq. 68 and the body equations at the
    iterate (docs/theory/free-flight.md Sec. 2); scale [N] the force level
    of :func:`~strainbeam_ros.beam.newton.step_residual`."""
    fb = sim.free
    g = fb.g_body(zeta)
    fb.set_gravity(g)
    sim._ff_body = body_state(beta, betad, g)
    st, rF, scale = sim._residual(q, v, qdd, t)
    bufs = sim._last_bufs
    rB, big = fb.body_rows(st.H, bufs[11], bufs[12], beta, betad, g)
    return st, np.concatenate([rF, rB]), max(scale, big)


def set_state(sim, t, q, v, lam, flight: BodyStep):
    """StepState at t with consistent accelerations: the residual is affine
    in (q'', beta'), with the mass matrix [[M_FF, M_FB], [M_FB^T, M_BB]]
    (Sec. 2), solved in the least-squares sense where it is singular
    (massless strains get no acceleration)."""
    fb = sim.free
    ns = sim.sys.ns
    zero = np.zeros(6)
    _, R0, _ = residual(sim, q, v, np.zeros(ns), flight.beta, zero, flight.zeta, t)
    st = sim.sys.kin.evaluate(q.reshape(-1, 4), order=1)
    M_FB, M_BB = mass_blocks(sim.sys, st, fb.rigid)
    Mf = np.block([[sim.sys.M_FF(st), M_FB], [M_FB.T, M_BB]])
    d = np.sqrt(np.maximum(np.abs(np.diag(Mf)), 1e-300))
    x = sla.lstsq(Mf / np.outer(d, d), -R0 / d, cond=1e-12)[0] / d
    qdd, betad = x[:ns], x[ns:]
    fl = BodyStep(flight.p, flight.zeta, flight.beta, betad, betad.copy())
    sim._state = StepState(t, q, v, qdd, qdd.copy(), lam, flight=fl)
    sim._drop_caches()
    sync(sim)


def _tangent(sim, s, q, v, qdd, beta, betad, zeta, R0, t1, h, bp, gp, cb):
    """The iteration matrix (module docstring) at the iterate, factored."""
    fb, sys = sim.free, sim.sys
    ns = sys.ns
    body = sim._ff_body
    st2 = sys.kin.evaluate(q.reshape(-1, 4), order=2, direction=v.reshape(-1, 4))
    Hd = st2.forward(v)
    T = np.zeros((ns + 6, ns + 6))
    T[:ns, :ns] = fb.strain_block(st2, Hd, sim.loads, t1, body, bp, gp)
    for k in range(6):
        dk = FD_STEP * max(1.0, abs(beta[k]))
        b2, bd2 = beta.copy(), betad.copy()
        b2[k] += dk
        bd2[k] += dk / cb
        z2, _ = fb.advance(s, b2, h)
        T[:, ns + k] = (residual(sim, q, v, qdd, b2, bd2, z2, t1)[1] - R0) / dk
    for j in range(ns):
        dj = FD_STEP * max(1.0, abs(q[j]))
        q2, v2, a2 = q.copy(), v.copy(), qdd.copy()
        q2[j] += dj
        v2[j] += gp * dj
        a2[j] += bp * dj
        T[ns:, j] = (residual(sim, q2, v2, a2, beta, betad, zeta, t1)[1][ns:] - R0[ns:]) / dj
    # back to the iterate (gravity and body state of the strain equations)
    fb.set_gravity(fb.g_body(zeta))
    sim._ff_body = body
    return factor(T)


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
    extrapolate = s.qdd_prev is not None and _same_step(s.h_prev, h)
    q, v, qdd = np.empty(ns), np.empty(ns), np.empty(ns)
    _eom.predict_kernel(s.q, s.v, s.a, s.qdd, s.qdd_prev if extrapolate else s.qdd,
                        extrapolate, h, am, af, gamma, beta_n, q, v, qdd)
    # body: rates held, first-order generalized-alpha (Sec. 4)
    betad = fs.betad.copy()
    b1 = (af * fs.betad - am * fs.b + (1 - af) * betad) / (1 - am)
    beta = fs.beta + h * ((1 - gamma) * fs.b + gamma * b1)
    cb = h * gamma * (1 - af) / (1 - am)
    bp = (1 - am) / (beta_n * h * h * (1 - af))
    gp = gamma / (beta_n * h)
    if sim._lu is not None and not _same_step(sim._lu_h, h):
        sim._lu = None
    rel_prev = np.inf
    for it in range(1, sim.max_iter + 1):
        zeta, p = fb.advance(fs, beta, h)
        st, R, scale = residual(sim, q, v, qdd, beta, betad, zeta, t1)
        if not np.all(np.isfinite(R)):
            raise SolverError("non-finite residual", iterations=it)
        rel = float(np.abs(R).max() / scale)
        if rel < sim.tol:
            break
        rate = rel / rel_prev
        # refreshed whenever the contraction is slow, within a step too
        # (the body coupling is strongly nonlinear in w: quasi-Newton rates)
        if sim._lu is None or rate > P.refresh_rate:
            sim._refactor(_tangent(sim, fs, q, v, qdd, beta, betad, zeta, R, t1, h, bp, gp,
                                   cb), h)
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
    sim._accept(h, rel, st, q, v, qdd, s.lam, bufs)
    b = (af * fs.betad - am * fs.b + (1 - af) * betad) / (1 - am)
    sim._state.flight = BodyStep(p, zeta, beta, betad, b)
    return it
