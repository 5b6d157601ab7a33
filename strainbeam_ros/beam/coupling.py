"""Co-simulation with a flight stack that owns the aircraft's rigid body.

The flight stack sends the body motion of B (angular velocity w, angular
acceleration alpha, linear acceleration a of B's origin, B components),
the wing steps one exchange of ``dt`` with that motion held
(:class:`~strainbeam_ros.beam.body_motion.BodyMotion`) and returns the root
wrench (:mod:`.outputs`), which the flight stack puts into its own
equations.  The wrench carries the wing's inertia, so the exchange is only
as stable as the added mass allows (docs/cosimulation.md):

* :func:`added_mass` -- the one-exchange added-mass matrix ``-dW/du``
  (6x6 per root member) of the wing's step, from its iteration matrix;
* :class:`TentativeStep` -- step without committing, retry, commit (what a
  strong coupling needs);
* :class:`RigidBody` and :class:`Cosimulation` -- the offline reference of
  the three coupling schemes: ``loose`` (one-exchange lag), ``added_mass``
  (loose, with the added mass moved to the rigid body's side: the stable
  recipe) and ``strong`` (per-exchange fixed point, Aitken relaxation or
  the interface Newton iteration whose Jacobian is the added mass).

What this module uses of the Transient (named here so that a refactor of
beam/transient.py knows what to keep or to replace): its public ``state``
(a StepState; a step never writes one in place, so a saved one is a
snapshot), ``step``, ``outputs``, ``body_state``, ``set_body_motion``,
``holding`` (beam/step_inputs.py), ``newton_residual``, ``stats``, ``H``,
``cons``, ``aero``, ``sys`` and the generalized-alpha constants ``am, af,
gamma, beta``; beam/linalg.py ``solve``; and three internals: the kept
factorization ``_lu`` / ``_lu_h`` (its factors and step size: put back on
restore, which the ``state`` setter forgets, so that a retried step
repeats bit for bit) and the iteration matrices ``_tangent(q, h, bp, gp)``
and ``_tangent_aero(q, v, qdd, mu, h, bp, gp, cmu)`` of a step of h from
the current state.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..errors import SolverError
from .body_motion import BodyMotion
from .linalg import solve
from .mass_properties import MassProperties, spatial_inertia, wrench_transform
from .outputs import FlightOutputs

__all__ = ["Snapshot", "snapshot", "restore", "TentativeStep", "added_mass", "added_mass_at",
           "RigidBody", "Cosimulation", "DOFS"]

#: the six rigid-body degrees of freedom, in the order of every 6-vector here
DOFS = ("x", "y", "z", "roll", "pitch", "yaw")


# --------------------------------------------------------------------------
# tentative steps

@dataclass(frozen=True)
class Snapshot:
    """What :func:`restore` puts back: the integrator state (a StepState)
    and the kept factorization of the iteration matrix with its step size
    [s] (None: none kept), and the air blocks an aeroelastic step's
    mass-only refresh builds on (beam/aero_step.py ``_aero_mass``)."""

    state: object
    factors: object
    factors_h: float
    aero_mass: object = None


def snapshot(sim) -> Snapshot:
    """The state of a Transient ``sim`` for :func:`restore` (references: a
    step replaces the StepState, never writes it)."""
    return Snapshot(sim.state, sim._lu, sim._lu_h, sim.__dict__.get("_aero_mass"))


def restore(sim, snap: Snapshot):
    """Put ``sim`` back into the state of ``snap``: the StepState (the
    ``state`` setter forgets the kinematics and balance() evaluation, as
    the rollback of a failed step does) and the factorization, so that a
    step from there repeats bit for bit."""
    sim.state = snap.state
    sim._lu, sim._lu_h = snap.factors, snap.factors_h
    sim._aero_mass = snap.aero_mass


class TentativeStep:
    """Steps of a Transient that can be retried before they count.

    ``try_step(dt)`` steps ``dt`` [s] from the committed state with the
    inputs set on ``sim`` at the time of the call (body motion, loads) and
    returns the readings at the end
    (:class:`~strainbeam_ros.beam.outputs.Readings`); a second
    ``try_step`` starts again from the committed state; ``commit()`` makes
    the last try the state, ``discard()`` goes back.  A try from the same
    state with the same inputs repeats bit for bit (the factorization
    is part of the snapshot).  A plain ``sim.step`` while a try is pending
    continues from the tried state: commit or discard first."""

    def __init__(self, sim):
        self.sim = sim
        self._snap = None

    @property
    def pending(self) -> bool:
        """True while a tried step is neither committed nor discarded."""
        return self._snap is not None

    def try_step(self, dt: float):
        sim = self.sim
        if self._snap is None:
            self._snap = snapshot(sim)
        else:
            restore(sim, self._snap)
        try:
            sim.step(dt)
        except SolverError:
            restore(sim, self._snap)
            self._snap = None
            raise
        return sim.outputs()

    def commit(self):
        if self._snap is None:
            raise RuntimeError("TentativeStep.commit: no step tried")
        self._snap = None

    def discard(self):
        if self._snap is not None:
            restore(self.sim, self._snap)
            self._snap = None


# --------------------------------------------------------------------------
# added mass

def _evaluate(sim, x, w, u, h):
    """Full Newton residual (structure [+ constraints] [+ inflow rows]) of a
    step of h ending at the StepState x, and its root wrench (n_roots, 6)
    [N; N m about each root point], with the body motion (w, u) held (u =
    [a; alpha], a the inertial linear acceleration of B's origin).  Leaves
    ``sim`` at x: the caller restores."""
    with sim.holding(body_motion=BodyMotion(w, u[3:], u[:3])):
        sim.state = x
        R = sim.newton_residual(h)
        r = sim.outputs()
    return R, np.concatenate([r.root_force, r.root_moment], axis=1)


def added_mass(sim, dt: float, about: str = "root", eps: float = 1e-3) -> dict:
    """One-exchange added-mass matrices of a Transient ``sim`` for an
    exchange of ``dt`` [s] from its current state.

    For every root member, the 6x6 ``A = -dW/du`` [kg, kg m; kg m, kg m^2]
    with u = [a; alpha] the body acceleration held over the step (a the
    linear acceleration of B's origin [m/s^2], alpha the angular
    acceleration [rad/s^2], B components, as in
    :meth:`~strainbeam_ros.beam.transient.Transient.set_body_motion`) and
    W = [F; M] the root wrench (wing on body [N; N m], B components) at the
    end of the step, moment about the member's root point (``about=
    "root"``, the point of the published root wrench) or about B's origin
    (``about="origin"``).  A rigid wing gives its rigid-body mass matrix
    (:func:`~strainbeam_ros.beam.mass_properties.spatial_inertia`); the
    flexible strains that respond within one step take part of it away.

    How: one tentative step with the current inputs gives the end state
    x1 (then ``sim`` is put back); the step's Newton equations R(x1, u) = 0
    are linearized there with the iteration matrix T of the step
    (generalized-alpha: dv = gamma' dq, dqdd = beta' dq; the inflow
    states and constraint multipliers as in the step), ``dx/du_j = -T^-1
    dR/du_j`` (one solve per column), and the wrench's total derivative
    along (dx_j, e_j) follows.  The residual and the wrench are affine in u
    and in the accelerations, so dR/du and the directional derivative of W
    are central differences of one compiled evaluation each of step ``eps``
    (exact up to the strain curvature terms, O(eps^2)).  T is the solver's
    (modified Newton) tangent: exact at rest, it omits the velocity terms
    of the convective and Coriolis loads in motion (docs/theory/
    time-integration.md Sec. 2).  Returns {member: (6, 6)}.
    """
    dt = float(dt)
    if about not in ("root", "origin"):
        raise ValueError(f"added_mass: about must be 'root' or 'origin', got {about!r}")
    snap = snapshot(sim)
    try:
        sim.step(dt)
        subs = sim.stats.get("substeps", 1)
        x1 = sim.state
    finally:
        restore(sim, snap)
    if subs != 1:
        raise SolverError(f"added_mass: the step of {dt:g} s needed {subs} substeps; use a "
                          f"smaller dt")
    h = dt
    am, af, gamma, beta = sim.am, sim.af, sim.gamma, sim.beta
    bp = (1 - am) / (beta * h * h * (1 - af))
    gp = gamma / (beta * h)
    cmu = h * gamma * (1 - af) / (1 - am)
    q1, v1, qdd1, lam1, mu1, mud1 = x1.q, x1.v, x1.qdd, x1.lam, x1.mu, x1.mud
    # the step's iteration matrix from the committed state, at the end state
    if sim.aero is None:
        fac = sim._tangent(q1, h, bp, gp)
    else:
        fac = sim._tangent_aero(q1, v1, qdd1, mu1, h, bp, gp, cmu)
    bs = sim.body_state(x1.t)
    w = np.zeros(3) if bs is None else np.asarray(bs.w, float)
    u0 = np.zeros(6) if bs is None else np.concatenate([bs.a, bs.alpha])
    fo = FlightOutputs(sim.sys)
    ns = sim.sys.ns
    ss = None if sim.aero is None else sim.aero.state_strips
    dWdu = np.empty((len(fo.root_members), 6, 6))
    try:
        for j in range(6):
            e = np.zeros(6)
            e[j] = eps
            Rp, _ = _evaluate(sim, x1, w, u0 + e, h)
            Rm, _ = _evaluate(sim, x1, w, u0 - e, h)
            d = -solve(fac, (Rp - Rm) / (2 * eps))
            dq = d[:ns]
            dlam = bp * d[ns:] if sim.cons.m else 0.0
            Wpm = []
            for sgn in (1.0, -1.0):
                s = sgn * eps
                x = dict(q=q1 + s * dq, v=v1 + s * gp * dq, qdd=qdd1 + s * bp * dq,
                         lam=lam1 + s * dlam)
                if ss is not None and ss.size:
                    dmu = d[ns:].reshape(len(ss), -1)
                    x["mu"], x["mud"] = mu1.copy(), mud1.copy()
                    x["mu"][ss] += s * dmu
                    x["mud"][ss] += s * dmu / cmu
                Wpm.append(_evaluate(sim, dataclasses.replace(x1, **x), w, u0 + sgn * e, h)[1])
            dWdu[:, :, j] = (Wpm[0] - Wpm[1]) / (2 * eps)
    finally:
        restore(sim, snap)
    out = {}
    H = sim.H
    for i, name in enumerate(fo.root_members):
        A = -dWdu[i]
        if about == "origin":
            A = wrench_transform(H[fo.root_nodes[i], 0]) @ A
        out[name] = A
    return out


def added_mass_at(model, eps, dt: float, loads=None, about: str = "root",
                  system=None) -> dict:
    """:func:`added_mass` of ``model`` at rest at the strain ``eps`` (n_e,
    4) (a static equilibrium: ``strainbeam static --dt``) under ``loads``
    (a LoadSet or None; its body motion held), for an exchange of ``dt``
    [s].  Returns {root member: (6, 6)} [kg, kg m, kg m^2]."""
    from .transient import Transient

    sim = Transient(model, loads, eps=eps, system=system)
    return added_mass(sim, dt, about=about)


# --------------------------------------------------------------------------
# offline co-simulation reference

@dataclass
class RigidBody:
    """The flight stack's rigid body (without the wings): mass [kg],
    center_of_mass (3,) [m, B], inertia_cm (3, 3) [kg m^2 about the centre
    of mass, B axes]; ``dofs``: the free degrees of freedom (names of
    :data:`DOFS`; the others are held, zero acceleration); ``force``: a
    callable ``(t, body) -> (6,)`` external wrench on the body [N; N m
    about B's origin, B components] or None.  Its reference point is B's
    origin: u = [a; alpha] the acceleration of B's origin and the angular
    acceleration, ``velocity`` = [v; w] (B components)."""

    mass: float
    inertia_cm: np.ndarray = field(default_factory=lambda: np.eye(3))
    center_of_mass: np.ndarray = field(default_factory=lambda: np.zeros(3))
    dofs: tuple = DOFS
    force: object = None
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(6))
    accel: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self):
        bad = [d for d in self.dofs if d not in DOFS]
        if bad:
            raise ValueError(f"RigidBody: unknown dofs {bad} (valid: {', '.join(DOFS)})")
        if not float(self.mass) > 0:
            raise ValueError(f"RigidBody: mass must be positive, got {self.mass}")
        self.free = np.array([DOFS.index(d) for d in DOFS if d in self.dofs], int)
        self.M6 = spatial_inertia(MassProperties(float(self.mass),
                                                 np.asarray(self.center_of_mass, float),
                                                 np.asarray(self.inertia_cm, float)))
        self.velocity = np.array(self.velocity, float)
        self.accel = np.array(self.accel, float)

    def bias(self, w) -> np.ndarray:
        """Velocity terms [m w x (w x c); w x (J_O w)] of the Newton-Euler
        equations about B's origin."""
        c = np.asarray(self.center_of_mass, float)
        return np.concatenate([self.mass * np.cross(w, np.cross(w, c)),
                               np.cross(w, self.M6[3:, 3:] @ w)])

    def external(self, t) -> np.ndarray:
        return np.zeros(6) if self.force is None else np.asarray(self.force(t, self), float)


class Cosimulation:
    """A Transient ``sim`` and a :class:`RigidBody` ``body`` closed by the
    root wrench, one exchange of ``dt`` [s] per :meth:`step`.

    The wing's wrench enters the body about B's origin (the sum over root
    members of ``[F; M_root + p_root x F]``).  The body's equations at the
    end of an exchange, ``M_b u1 + bias(w1) = F_ext(t1) + W``, with the
    velocity integrated by the trapezoidal rule, v1 = v0 + dt/2 (u0 + u1)
    (w1 from it; the B-frame transport term w x v is left out: the body's
    velocity does not reach the wing, only w does).  Schemes:

    * ``loose``: the wing steps with the body's last acceleration u0 held
      (the flight stack's one-exchange lag), W = W(u0);
    * ``added_mass``: the same exchange, but the body solves ``(M_b + A)
      u1 = F_ext + W(u0) + A u0 - bias`` with A the wing's added mass about
      B's origin (:func:`added_mass`, computed at the start or given as
      ``added_mass``, the sum over root members): the stable recipe;
    * ``strong``: per exchange, the fixed point ``u1 = M_b^-1 (F_ext + W(u1)
      - bias)`` with tentative wing steps, ``accel='aitken'`` (Aitken's
      dynamic relaxation from ``omega0``) or ``accel='newton'`` (interface
      Newton with the Jacobian ``-(M_b + A)^-1 M_b``, A the added mass),
      until ``|r| <= tol * max(1, |u|)`` on the free DOFs (m/s^2, rad/s^2).
      The wing's own Newton tolerance must keep the wrench's iteration
      noise below that (``Transient(tol=1e-10)`` for ``tol=1e-8``), or the
      interface iteration stalls at the noise.
    """

    def __init__(self, sim, body: RigidBody, dt: float, scheme: str = "loose",
                 added_mass_matrix=None, tol: float = 1e-8, max_iter: int = 50,
                 accel: str = "aitken", omega0: float = 0.5):
        if scheme not in ("loose", "added_mass", "strong"):
            raise ValueError(f"Cosimulation: unknown scheme {scheme!r}")
        if accel not in ("aitken", "newton"):
            raise ValueError(f"Cosimulation: unknown accel {accel!r}")
        self.sim, self.body, self.dt = sim, body, float(dt)
        self.scheme, self.accel = scheme, accel
        self.tol, self.max_iter, self.omega0 = float(tol), int(max_iter), float(omega0)
        self.fo = FlightOutputs(sim.sys)
        self.tent = TentativeStep(sim)
        self._T = [wrench_transform(p) for p in sim.H[self.fo.root_nodes, 0]]
        A = added_mass_matrix
        if A is None and (scheme == "added_mass" or accel == "newton" and scheme == "strong"):
            A = sum(added_mass(sim, self.dt, about="origin").values())
        self.A = None if A is None else np.asarray(A, float)
        self.iterations = []
        self.history = {"t": [sim.t], "u": [body.accel.copy()], "velocity":
                        [body.velocity.copy()], "wrench": [self.wrench()]}

    def wrench(self, readings=None) -> np.ndarray:
        """The wings' wrench on the body (6,) [N; N m about B's origin]."""
        r = self.sim.outputs() if readings is None else readings
        return sum(T @ np.concatenate([r.root_force[i], r.root_moment[i]])
                   for i, T in enumerate(self._T))

    def _hold(self, u):
        b = self.body
        w = b.velocity[3:] + 0.5 * self.dt * (b.accel[3:] + u[3:])
        self.sim.set_body_motion(w, u[3:], u[:3])
        return w

    def _solve_body(self, W, w, extra_M=None, extra_f=None):
        b = self.body
        f = b.external(self.sim.t) + W - b.bias(w)
        M = b.M6 if extra_M is None else b.M6 + extra_M
        if extra_f is not None:
            f = f + extra_f
        u = np.zeros(6)
        k = b.free
        u[k] = np.linalg.solve(M[np.ix_(k, k)], f[k])
        return u

    def step(self):
        """One exchange; returns the body acceleration u1 (6,)."""
        b, dt = self.body, self.dt
        u0 = b.accel.copy()
        if self.scheme in ("loose", "added_mass"):
            self._hold(u0)
            self.sim.step(dt)
            W = self.wrench()
            w1 = b.velocity[3:] + dt * u0[3:]
            if self.scheme == "loose":
                u1 = self._solve_body(W, w1)
            else:
                u1 = self._solve_body(W, w1, self.A, self.A @ u0)
            self.iterations.append(1)
        else:
            u1 = self._strong(u0)
        b.velocity = b.velocity + 0.5 * dt * (u0 + u1)
        b.accel = u1
        h = self.history
        h["t"].append(self.sim.t)
        h["u"].append(u1.copy())
        h["velocity"].append(b.velocity.copy())
        h["wrench"].append(self.wrench())
        return u1

    def _strong(self, u0):
        k = self.body.free
        u = u0.copy()
        r_prev, om = None, self.omega0
        if self.accel == "newton":
            Mb = self.body.M6[np.ix_(k, k)]
            Jn = np.linalg.solve(Mb + self.A[np.ix_(k, k)], Mb)
        for it in range(1, self.max_iter + 1):
            w = self._hold(u)
            W = self.wrench(self.tent.try_step(self.dt))
            ut = self._solve_body(W, w)
            r = (ut - u)[k]
            if np.abs(r).max() <= self.tol * max(1.0, np.abs(u[k]).max()):
                self.tent.commit()
                self.iterations.append(it)
                return u
            if self.accel == "newton":
                du = Jn @ r
            else:
                if r_prev is not None:
                    dr = r - r_prev
                    om = -om * float(r_prev @ dr) / max(float(dr @ dr), 1e-300)
                du = om * r
            r_prev = r
            u = u.copy()
            u[k] += du
        self.tent.discard()
        raise SolverError(f"strong coupling did not converge in {self.max_iter} iterations "
                          f"at t = {self.sim.t:.6g} s (residual {np.abs(r).max():.3g})")

    def run(self, n_steps: int) -> dict:
        """n_steps exchanges; the history as arrays: t (n+1,) [s], u (n+1, 6)
        [m/s^2; rad/s^2], velocity (n+1, 6) [m/s; rad/s], wrench (n+1, 6)
        [N; N m about B's origin]."""
        for _ in range(int(n_steps)):
            self.step()
        return {k: np.asarray(v) for k, v in self.history.items()}
