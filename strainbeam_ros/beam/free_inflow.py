"""Peters inflow states in the free-flight step (F2; docs/theory/flight-dynamics.md
Sec. 3, docs/theory/time-integration.md Sec. 3).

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
the step is accepted on both residuals)."""

from __future__ import annotations

import numpy as np

from . import _eom_kernels as _eom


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
    inflow residual relative to its scale (as the prescribed step's)."""
    aero = sim.aero
    ss = aero.state_strips
    r = (mud - sim._mud_model)
    vb = aero.speed / aero.b.min()
    smu = max(float(np.abs(sim._mud_model[ss]).max(initial=0.0)),
              float(np.abs(mud[ss]).max(initial=0.0)),
              vb * float(np.abs(mu[ss]).max(initial=0.0)),
              sim.policy.inflow_floor * vb * max(aero.speed, 1e-6))
    rel = float(np.abs(r[ss]).max() / smu)
    if blocks is None:
        V = _speed(sim, st)[ss]
        b = aero.b[ss]
        N = aero.N
        blocks = np.eye(N)[None] + (cmu * V / b)[:, None, None] * aero.Ainv[None]
    d = -np.linalg.solve(blocks, r[ss][..., None])[..., 0]
    mud = mud.copy()
    mu = mu.copy()
    mud[ss] += d
    mu[ss] += cmu * d
    return mu, mud, rel, blocks
