"""The Newton iterations of an aeroelastic step in prescribed motion
(beam/transient.py ``Transient._step``; docs/theory/time-integration.md
Secs. 2-3): the unknowns are the strain acceleration and the Peters inflow
states of the unsteady strips, the residual the structure with the air
loads at the iterate plus the inflow rows ``mu' - mu'_model``.

The loop runs in one compiled call (``AeroModel.newton_kernel``,
strainbeam_ros/aero/_step_kernels.py: the beam reaches it through the
model's AeroModel, never by import), which returns here only to refactor
the coupled iteration matrix (``Transient._tangent_aero``, modified Newton:
when the residual contracts by less than ``policy.refresh_rate``) and, with
a gust field, to evaluate the gust (a Python callable) at the iterate's
strip positions.  A step accepts when the relative residual is below
``tol`` (no a-posteriori shortcut: module docstring of transient.py).
"""

from __future__ import annotations

import numpy as np

from ..errors import SolverError
from . import _eom_kernels as _eom
from .linalg import NO_FACTORS, CondensedInflow, Factors, factor
from .step_inputs import UniformGust

__all__ = ["iterate"]


def _buffers(sim):
    """Two sets (structure, strips) in turn: the accepted state's
    kinematics and balance() cache live in one while the next step fills
    the other (as Transient._iterate_compiled)."""
    sets = sim.__dict__.get("_aero_bufsets")
    if sets is None:
        aero, eom = sim.aero, sim._eom
        n, N, Nn = aero.n, aero.N, sim.sys.N
        nr = sim.sys.ns + aero.n_states
        e = np.empty

        def strips():
            return (e((n, 4, 3)), e((n, 4, 3)), e((n, 4, 3)), np.zeros((n, 3)),
                    np.zeros((n, 3)), e((n, 4, 3)), e((n, N)), e((n, 12)), e((Nn, 4, 3)),
                    e(nr), e(nr))
        sets = sim._aero_bufsets = [(eom.buffers(), strips()), (eom.buffers(), strips())]
    sets.reverse()
    return sets[0]


def _factors(fac, aero, ns, has_lu=True):
    """(lu, piv, kind, Dinv, G, DinvW) of the iteration matrix for the
    kernel: a CondensedInflow, or the plain Factors of a model without
    inflow states (quasi-steady strips only; ``has_lu`` False: the
    placeholder NO_FACTORS, never solved with)."""
    if isinstance(fac, CondensedInflow):
        return (*fac.fac, fac.Dinv, fac.G, fac.DinvW, *fac.runs)
    if not isinstance(fac, Factors) or (aero.n_states and has_lu):
        raise TypeError(f"aeroelastic iteration matrix: expected the condensed inflow form, "
                        f"got {type(fac).__name__}")
    # (no strips: G and D^-1 W are never read; two unused columns keep them
    # Fortran-only, the layout the kernel is compiled for)
    e = np.zeros(0, np.int64)
    return (*fac, np.zeros((0, aero.N, aero.N)), np.zeros((ns, 2), order="F"),
            np.zeros((2, ns), order="F"), np.zeros(1, np.int64), e, e)


def _gust_mode(sim, t1, H, vg, vgd):
    """How the step sees the gust: 0 none (vg = vgd = 0), 1 a field of the
    strip positions (evaluated per iterate), 2 uniform (filled here once).
    The presence of a field depends only on the inputs (gust input, load
    set), so it is looked up once per input change."""
    key = (id(sim._gust_field), id(sim._loads))
    cache = sim.__dict__.get("_gust_presence")
    if cache is None or cache[0] != key:
        field = sim._gust_field
        if field is None:
            field = sim.aero.gust_field(sim._loads)
        kind = 0 if field is None else 2 if isinstance(field, UniformGust) else 1
        sim._gust_presence = cache = (key, kind)
    kind = cache[1]
    if kind == 0:
        vg[:] = 0.0
        vgd[:] = 0.0
    elif kind == 2:
        vg[:], vgd[:] = sim._gust(t1, H)
    return kind


def _mass(sim, q, v, bp, bufs):
    """beta' M_FF (n_s, n_s) at the strains q, from the kinematics the
    kernel left in ``bufs`` at q (it asks for a refresh right after the
    residual there)."""
    M = sim.sys.M_FF(sim._eom.state(q, v, bufs))
    M *= bp
    return M


def _refresh(sim, q, v, qdd, mu, h, bp, gp, cmu, mass_done, bufs):
    """A new iteration matrix at the iterate, in two levels.  The matrix
    goes stale mostly through its structural mass: in a moving body
    frame the strains drift and beta' M_FF(q), by far the largest term,
    changes by about 2e-4 of itself per millisecond of the flying wing,
    while the air blocks (M_A, C_A, K_A, G_mu, W, D) stay good for tens of
    steps (docs/theory/time-integration.md Sec. 3).  So the first refresh
    of a step re-forms only the mass part, ``Sc - beta' M_FF(q_0) +
    beta' M_FF(q)`` on the air blocks of the last full refresh at q_0, and
    refactors that; only when the iteration still contracts too slowly in
    the same step (or there is no such matrix: first step, new step size,
    new state) is the whole matrix rebuilt (Transient._tangent_aero).
    Returns True after the mass-only refresh (the step may refresh again)."""
    cache = sim.__dict__.get("_aero_mass")
    if (not mass_done and cache is not None and sim._lu is not None
            and cache[0] is sim._lu and cache[1] == h):
        fac = sim._lu
        Sc = cache[2] + _mass(sim, q, v, bp, bufs)
        new = CondensedInflow(fac.Dinv, fac.G, fac.DinvW, factor(Sc), fac.runs)
        sim._refactor(new, h)
        sim._aero_mass = (new, h, cache[2])
        return True
    fac = sim._tangent_aero(q, v, qdd, mu, h, bp, gp, cmu)
    sim._refactor(fac, h)
    sim._aero_mass = ((fac, h, fac.Sc - _mass(sim, q, v, bp, bufs)) if hasattr(fac, "Sc")
                      else None)
    return False


def _inflow_scale(sim):
    """(V / b_min [1/s], the inflow rows' scale floor [m/s^2]: a wing at
    rest at zero incidence, NewtonPolicy.inflow_floor), per air data."""
    aero = sim.aero
    key = (aero.air, sim.policy.inflow_floor)
    cache = sim.__dict__.get("_inflow_scale")
    if cache is None or cache[0] != key:
        vb = aero.speed / aero.b.min()
        sim._inflow_scale = cache = (key, (vb, sim.policy.inflow_floor * vb * aero.speed))
    return cache[1]


def iterate(sim, q, v, qdd, mu, mud, h, bp, gp):
    """Newton iterations of the step of ``h`` [s] of the Transient ``sim``
    from the predictor q, v, qdd (n_s,), mu, mud (n, N) (new arrays,
    updated in place to the converged iterate); bp, gp the
    generalized-alpha factors beta', gamma'.  Returns (iterations, rel, st,
    bufs): the residual evaluations made, the relative residual, the
    KinState and the residual buffers at the converged iterate (the
    balance() cache).  Raises SolverError (non-finite residual, no
    convergence in ``sim.max_iter``)."""
    aero, eom, P = sim.aero, sim._eom, sim.policy
    am, af, gamma = sim.am, sim.af, sim.gamma
    t1 = sim.t + h
    cmu = h * gamma * (1 - af) / (1 - am)
    vb, smu_floor = _inflow_scale(sim)
    terms = eom.load_terms(sim.loads, t1, sim.body_state(t1))
    strips = aero.kernel_args(sim._flaps(t1), sim._air(t1))
    bufs, sb = _buffers(sim)
    H, vg, vgd = bufs[6], sb[3], sb[4]
    # (a uniform gust reads only the number of positions: H is not filled yet)
    gust = _gust_mode(sim, t1, H, vg, vgd)
    info = np.array([1.0, 0.0, np.inf, 0.0, 0.0, 0.0, 0.0])
    kernel = aero.newton_kernel
    mass_done = False
    # the arguments before and after the matrix, built once per step
    head = (*eom.newton_topo, *terms, *eom.mass, *strips, gust == 1, q, v, qdd, mu, mud)
    tail = (bp, gp, cmu, vb, smu_floor, sim.tol, sim.max_iter, P.refresh_rate, info,
            *bufs, *sb)
    fac, args = None, None
    while True:
        if args is None or fac is not sim._lu:
            fac = sim._lu
            has_lu = fac is not None
            args = (*head, *_factors(fac if has_lu else NO_FACTORS, aero, sim.sys.ns, has_lu),
                    has_lu, *tail)
        status = kernel(*args)
        if status == aero.NEED_GUST:
            vg[:], vgd[:] = sim._gust(t1, H)
        elif status == _eom.NEED_TANGENT:
            mass_done = _refresh(sim, q, v, qdd, mu, h, bp, gp, cmu, mass_done, bufs)
            info[3] = 0.0 if mass_done else 1.0
        else:
            break
    it, rel = int(info[0]), float(info[1])
    if status == _eom.NON_FINITE:
        raise SolverError("non-finite residual", iterations=it)
    if status != _eom.ACCEPTED:
        sim._not_converged(rel)
    sim._last_bufs = bufs
    sim._mud_model = sb[6]
    sim._last_rates = (bufs[7], bufs[8])
    return it, rel, eom.state(q, v, bufs), bufs
