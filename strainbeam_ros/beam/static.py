"""Geometrically nonlinear static solution (paper Eqs. 69-70, Sec. 2.8).

Solves ``K (eps - eps0) = R_ext(eps)`` (plus ``A^T lambda`` and
``Phi(eps) = 0`` with constraints).  Two methods:

* ``newton`` (default): Newton's method on the exact tangent ``K -
  dR_ext/d eps`` (load stiffness of gravity, dead and follower loads,
  constraint curvature), with automatic load stepping: the load factor
  grows to 1 in increments that halve on failure and double on easy
  convergence.
* ``fixed_point``: the paper's iteration ``eps_{k+1} = alpha_N eps_k +
  (1 - alpha_N) K^-1 R(eps_k)`` (Eq. 70) with a single factorization of
  ``K`` (constraints: the saddle-point matrix of Eq. 69 is refactored each
  iteration).  It stalls for large loads (docs/theory/statics.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from .body_motion import body_force, body_tangent
from .constraints import ConstraintSet
from ..errors import SolverError
from . import linalg
from .linalg import solve_correction
from .newton import POLICY, NewtonPolicy, static_residual, static_scale
from .system import BeamSystem


@dataclass
class StaticResult:
    """converged, iterations (total Newton/fixed-point iterations),
    eps (n_e, 4), H (N, 4, 3) body-frame positions and frames, residual
    (final relative residual: the 2-norm ratio of
    :func:`~strainbeam_ros.beam.newton.static_residual`), lam (constraint multipliers), reactions
    (list of dicts), load_steps, outputs (root wrench and IMU readings:
    :class:`~strainbeam_ros.beam.outputs.Readings`)."""

    converged: bool
    iterations: int
    eps: np.ndarray
    H: np.ndarray
    residual: float
    lam: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reactions: list = field(default_factory=list)
    load_steps: int = 1
    constraint_violation: float = 0.0
    outputs: object = None


class StaticProblem:
    """Residual and tangent of the static equations of one model and load
    case, reused by the modal analysis and the transient initial state."""

    def __init__(self, system: BeamSystem, loads=None, t: float = 0.0, aero: bool = True,
                 air=None, flaps=None):
        self.sys = system
        self.loads = loads
        self.t = t
        # steady air loads of a model with 'aero' (strainbeam_ros/aero), part
        # of R_ext; air (AirData) and held flaps (n_flaps,) [rad] of this
        # problem, default the system's (the stepper's inputs)
        self.aero = None
        if aero and system.aero is not None:
            self.aero = system.aero.with_air(air, flaps)
        elif air is not None or flaps is not None:
            raise ValueError("air and flaps need a model with 'aero'")
        H0 = system.kin.evaluate(system.eps0.reshape(-1, 4), order=0).H
        self.cons = ConstraintSet(system.model, system.kin, H0)
        # steady body-frame motion (loads.body_motion at t): beam/body_motion.py
        bm = getattr(loads, "body_motion", None)
        self.body = None if bm is None else bm.state(t, system.g)
        if self.body is not None and self.body.is_zero:
            self.body = None

    def external(self, st, tangent=False):
        """R_ext (n_s,), dR_ext/d eps or None, node loads f: the system's
        external force plus the steady air loads (model with 'aero') and the
        inertial force of a steady body motion."""
        R, dR, f = self.sys.external_force(st, self.loads, self.t, tangent=tangent)
        if self.aero is not None:
            # steady air loads, a steady body rotation included (w x p)
            RA, dRA = self.aero.static_force(st, tangent, self._flaps(), body=self._air())
            R = R + RA
            dR = dR + dRA if tangent else dR
        if self.body is not None:
            R = R + body_force(self.sys, st, self.body)[0]
            if tangent:
                dR = dR - body_tangent(self.sys, st, self.body)
        return R, dR, f

    def _air(self):
        """The air-relative body motion the strips see (AeroModel.air_motion)."""
        return self.aero.air_motion(self.body)

    def air_node_loads(self, st):
        """Steady air loads on all nodes (N, 4, 3) at ``st``, or None."""
        if self.aero is None:
            return None
        fs, _ = self.aero.strip_loads(st.H[self.aero.nodes], delta=self._flaps(), steady=True,
                                      body=self._air())
        return self.aero.full_loads(fs, st.H.shape[0])

    def _flaps(self):
        """Flap deflections [rad] of the load case at time t (held plus
        scheduled: AeroModel.flap_deflection)."""
        return self.aero.flap_deflection(self.loads, self.t)

    def residual(self, eps, lam, load_factor=1.0, tangent=True):
        """r (n_s + m,), tangent (n_s+m, n_s+m) or None, KinState, scale."""
        return self.combine(self.evaluate(eps, lam, tangent), lam, load_factor)

    def evaluate(self, eps, lam, tangent=True):
        """The load-factor independent parts of the residual at ``eps``:
        (KinState, K (eps - eps0), R_ext, dR_ext/d eps or None, (Phi, A) or
        None, constraint curvature or None).  Load stepping retries a
        refused step at a smaller load factor from the same state with
        these (:meth:`combine`) instead of evaluating them again."""
        sys = self.sys
        st = sys.kin.evaluate(eps.reshape(-1, 4), order=2 if tangent else 1)
        R, dR, _ = self.external(st, tangent)
        fint = sys.internal_force(eps)
        m = self.cons.m
        cons = self.cons.evaluate(st) if m else None
        hess = self.cons.hessian(st, lam) if (m and tangent) else None
        return st, fint, R, dR, cons, hess

    def combine(self, ev, lam, load_factor=1.0):
        """r, tangent or None, KinState, scale (as :meth:`residual`) from the
        parts ``ev`` of :meth:`evaluate` (taken with the same ``lam``)."""
        st, fint, R, dR, cons, hess = ev
        r = fint - load_factor * R
        scale = static_scale(fint, R, load_factor)
        m = self.cons.m
        T = None
        if m:
            Phi, A = cons
            r = np.concatenate([r + A.T @ lam, Phi])
        if dR is not None:
            Kt = self.sys.K - load_factor * dR
            if m:
                Kt = Kt + hess
                T = np.block([[Kt, A.T], [A, np.zeros((m, m))]])
            else:
                T = Kt
        return r, T, st, scale


def solve_static(model, loads=None, method: str = "newton", t: float = 0.0,
                 eps_start=None, tol: float = 1e-10, max_iter: int = None,
                 relaxation: float = 0.0, system: BeamSystem = None,
                 raise_on_failure: bool = True, policy: NewtonPolicy = None, air=None,
                 flaps=None) -> StaticResult:
    """Static equilibrium of ``model`` under ``loads`` (a LoadSet; signals
    evaluated at time ``t`` [s]) and the model's gravity.

    method: 'newton' or 'fixed_point' (``relaxation`` = alpha_N of Eq. 70).
    eps_start: (n_e, 4) initial guess (default: eps0).  tol: relative
    residual (and relative strain correction) tolerance; ``policy``: the
    Newton constants (default beam/newton.py POLICY).  Raises
    SolverError unless it converges (or returns the unconverged result
    when ``raise_on_failure`` is False).  Models with ``aero``: ``air`` an
    :class:`~strainbeam_ros.aero.strips.AirData` (freestream [m/s, B],
    density [kg/m^3]; default the model's) and ``flaps`` held flap
    deflections [rad] ((n_flaps,) or name -> rad; default none), the same
    input objects as ``Transient.set_inputs``.
    """
    sys = system or BeamSystem(model)
    prob = StaticProblem(sys, loads, t, air=air, flaps=flaps)
    eps = (sys.eps0.copy() if eps_start is None else np.array(eps_start, float).ravel())
    lam = np.zeros(prob.cons.m)
    P = policy or POLICY
    if method == "newton":
        res = _newton(prob, eps, lam, tol, max_iter or P.max_iter_static, P)
    elif method in ("fixed_point", "fixed-point"):
        res = _fixed_point(prob, eps, lam, tol, max_iter or P.max_iter_fixed_point, relaxation)
    else:
        raise ValueError(f"unknown static method {method!r} (newton | fixed_point)")
    if not res.converged and raise_on_failure:
        raise SolverError(
            f"static solution did not converge ({method}, {res.iterations} iterations, "
            f"relative residual {res.residual:.3g})", iterations=res.iterations,
            residual=res.residual)
    return res


def _finish(prob, eps, lam, converged, iters, rel, steps, st=None):
    """The result at ``eps`` (``st``: its KinState of order >= 1, if at hand)."""
    if st is None:
        st = prob.sys.kin.evaluate(eps.reshape(-1, 4), order=1)
    reactions = prob.cons.reactions(st, lam) if prob.cons.items else []
    from .outputs import FlightOutputs
    outputs = FlightOutputs(prob.sys).static(st, lam, prob.loads, prob.t, prob.body, prob.cons,
                                             f_air=prob.air_node_loads(st))
    return StaticResult(converged, iters, eps.reshape(-1, 4).copy(), st.H.copy(), rel,
                        lam.copy(), reactions, steps, prob.cons.violation(st), outputs)


def _increment_rotation(prob, d):
    """Largest rotation [rad] a strain increment d implies along any
    member (sum of |delta kappa| ds): the size measure of a load step."""
    model = prob.sys.model
    dk = np.linalg.norm(d.reshape(-1, 4)[:, 1:], axis=1) * model.ds
    return float(np.bincount(model.elem_member, dk).max())


def _newton_at(prob, eps, lam, lf, tol, max_iter, max_rot=None, ev0=None, policy=POLICY):
    """Newton at fixed load factor; returns (ok, eps, lam, iters, rel, rot,
    ev) where rot is the rotation of the first correction and ev the
    residual parts (StaticProblem.evaluate) at the start state; with
    ``max_rot`` the step is refused (ok False) as soon as that first
    correction is larger, so that a load step cannot jump to another
    equilibrium branch.  ``ev0``: those parts when already evaluated;
    ``policy``: convergence and divergence constants (beam/newton.py)."""
    P = policy
    ns = eps.size
    rel_prev = np.inf
    rot = 0.0
    ev_start = None
    for it in range(1, max_iter + 1):
        ev = ev0 if (it == 1 and ev0 is not None) else prob.evaluate(eps, lam)
        if it == 1:
            ev_start = ev
        r, T, st, scale = prob.combine(ev, lam, lf)
        if not np.all(np.isfinite(r)):
            return False, eps, lam, it, np.inf, rot, ev_start
        rel = static_residual(r[:ns], scale)
        cviol = np.abs(r[ns:]).max() / prob.cons.span if prob.cons.m else 0.0
        if it > 1 and rel < tol and cviol < P.constraint_tol_static:
            # converged at this iterate: a last correction (of relative size
            # ~ rel) would change eps below the tolerance, at one solve
            return True, eps, lam, it, rel, rot, ev_start
        d = solve_correction(T, r)
        if d is None:
            return False, eps, lam, it, rel, rot, ev_start
        if it == 1:
            rot = _increment_rotation(prob, d[:ns])
            if max_rot is not None and rot > max_rot:
                return False, eps, lam, it, rel, rot, ev_start
        eps = eps + d[:ns]
        lam = lam + d[ns:]
        dnorm = np.linalg.norm(d[:ns]) / max(np.linalg.norm(eps), P.correction_floor)
        if (rel < tol or dnorm < tol) and cviol < P.constraint_tol_static:
            return True, eps, lam, it, rel, rot, ev_start
        if (it > P.diverge_after and rel > P.diverge_growth * rel_prev
                and rel > P.diverge_floor):
            return False, eps, lam, it, rel, rot, ev_start
        rel_prev = min(rel, rel_prev)
    r, _, _, scale = prob.residual(eps, lam, lf, tangent=False)
    rel = static_residual(r[:ns], scale)
    return rel < tol, eps, lam, max_iter, rel, rot, ev_start


#: largest rotation [rad] the first Newton correction of a load step may
#: imply; larger steps are cut (keeps load stepping on the loaded branch);
#: NewtonPolicy.max_step_rotation
MAX_STEP_ROTATION = POLICY.max_step_rotation


def _newton(prob, eps, lam, tol, max_iter, policy=POLICY):
    """Newton with automatic load stepping (module docstring; the step
    control constants: beam/newton.py)."""
    P = policy
    max_rot = P.max_step_rotation
    lf, dlf = 0.0, 1.0
    total, steps = 0, 0
    rel = np.inf
    ev = None           # residual parts at eps, kept when a step is refused
    while lf < 1.0:
        target = min(1.0, lf + dlf)
        ok, e2, l2, iters, rel, rot, ev_start = _newton_at(prob, eps, lam, target, tol, max_iter,
                                                           max_rot, ev, P)
        total += iters
        if ok and np.all(np.isfinite(e2)):
            eps, lam, lf = e2, l2, target
            steps += 1
            ev = None
            if iters <= P.easy_iterations and rot < 0.5 * max_rot:
                dlf *= 2.0
        else:
            # the next attempt starts from the same (eps, lam)
            ev = ev_start
            if rot > max_rot and iters == 1:
                dlf *= max(0.1, min(0.5, 0.8 * max_rot / rot))
            else:
                dlf *= 0.5
            if dlf < P.min_load_increment:
                return _finish(prob, eps, lam, False, total, rel, steps)
    r, _, st, scale = prob.residual(eps, lam, 1.0, tangent=False)
    rel = static_residual(r[:eps.size], scale)
    return _finish(prob, eps, lam, True, total, rel, steps, st)


def _fixed_point(prob, eps, lam, tol, max_iter, alpha_N):
    sys = prob.sys
    m = prob.cons.m
    ns = eps.size
    # K factored once for the whole loop (beam/linalg.py; K itself is kept)
    fac = linalg.factor(np.array(sys.K, order="C")) if not m else None
    rel = np.inf
    for it in range(1, max_iter + 1):
        st = sys.kin.evaluate(eps.reshape(-1, 4), order=1)
        R, _, _ = prob.external(st)
        rhs = sys.K @ sys.eps0 + R
        if m:
            Phi, A = prob.cons.evaluate(st)
            Rc = A @ eps - Phi                      # Eq. 54 / 65
            T = np.block([[sys.K, A.T], [A, np.zeros((m, m))]])
            sol = sla.solve(T, np.concatenate([rhs, Rc]))
            new_e, new_l = sol[:ns], sol[ns:]
        else:
            new_e, new_l = linalg.solve(fac, rhs), lam
        if not np.all(np.isfinite(new_e)):
            break
        new_e = alpha_N * eps + (1 - alpha_N) * new_e
        new_l = alpha_N * lam + (1 - alpha_N) * new_l
        d = np.linalg.norm(new_e - eps) / max(np.linalg.norm(new_e), 1e-12)
        eps, lam = new_e, new_l
        r, _, _, scale = prob.residual(eps, lam, 1.0, tangent=False)
        rel = static_residual(r[:ns], scale)
        if not np.isfinite(rel) or rel > 1e6:
            break
        if d < tol or rel < tol:
            return _finish(prob, eps, lam, True, it, rel, 1)
    return _finish(prob, eps, lam, False, it, rel, 1)
