"""Transient solution of Eq. 68: generalized-alpha with Newton iterations.

The integrator is the Chung-Hulbert generalized-alpha method (parameters
from ``rho_inf``, docs/theory/time-integration.md Sec. 1) in the form of Arnold & Bruls
(2007, Multibody Syst. Dyn. 18:185) for nonlinear second-order systems:
the equations of motion hold exactly at the end of every step,

    M_FF(q) qdd + J^T M (J' qd) + C qd + K (q - eps0) - R_ext(q, t) [+ A^T lam] = 0
    [Phi(q) = 0]

with the auxiliary acceleration ``a``:
``(1 - alpha_m) a_{n+1} + alpha_m a_n = (1 - alpha_f) qdd_{n+1} + alpha_f qdd_n``,
``q_{n+1} = q_n + h qd_n + h^2 (1/2 - beta) a_n + h^2 beta a_{n+1}``,
``qd_{n+1} = qd_n + h (1 - gamma) a_n + h gamma a_{n+1}``.
For linear systems it is the Chung-Hulbert scheme (second order,
unconditionally stable, energy conserving at rho_inf = 1).

Newton iterations use the tangent ``beta' M_FF + gamma' C + K - dR_ext/d
eps`` evaluated at the predictor (modified Newton; refactored when the
convergence slows); the residual itself is exact, including the ``C_FF``
term ``J_he^T M J_he' eps'`` (docs/theory/equations-of-motion.md).  A step converges
when the relative residual (the max-norm ratio of beam/newton.py
``step_residual``) is below ``tol``, or (unconstrained models) when the
measured contraction rate of the last two residuals is below 0.1 and
predicts the residual after the current correction below tol/2: the
usual a-posteriori test of a linearly converging iteration, which saves
the confirming evaluation.  These constants are the Newton policy
(``Transient.policy``, beam/newton.py; docs/theory/time-integration.md
Sec. 2).  The integrator state is a StepState and the consistent initial
state is computed in beam/initial_state.py.  Constraints are
enforced at position level (index 3) every step, with the multiplier rows
scaled by ``beta'`` so that the saddle-point matrix stays well conditioned
for any step size.  A step that does not converge is retried in 2, 4, 8 and
16 substeps; if it still fails, ``SolverError`` is raised and the state
is left at the last good step.

Aeroelastic models (a model with ``aero``, strainbeam_ros/aero) are stepped by
the same class: the unknowns per step are then the strain acceleration and
the Peters inflow states ``mu`` of the unsteady strips, the latter a
first-order variable with its own auxiliary rate ``b`` in the same
Chung-Hulbert scheme (docs/theory/time-integration.md Sec. 3):

    (1 - alpha_m) b_{n+1} + alpha_m b_n = (1 - alpha_f) mu'_{n+1} + alpha_f mu'_n
    mu_{n+1} = mu_n + h (1 - gamma) b_n + h gamma b_{n+1}

and the equations (structure with air loads, inflow) hold exactly at
``t_{n+1}``.  The structural residual includes the air loads at the
iterate (``H, H', H''`` of the nodes: apparent mass enters through
``H''``, hence ``M_A`` in the iteration matrix), which is

    [[beta' (M_FF + M_A) + gamma' (C - C_A) + K - dR_ext - K_A,   -G_mu],
     [-(W_eps + gamma' W_epsd),            I / c_mu - A_mu]],
    c_mu = h gamma (1 - alpha_f) / (1 - alpha_m)

from :meth:`AeroModel.linear_blocks` at the iterate, plus the body-motion
blocks of a moving body frame.  The iteration runs in one compiled call
(beam/aero_step.py), with a quadratic acceleration and linear inflow-rate
predictor and a mass-only refresh of that matrix before a full one
(docs/theory/time-integration.md Sec. 3).  The body frame's rotation (w, alpha of the
BodyMotion) enters the strips' air velocities (``w x p``), so a rolling
wing gets its roll damping.  Aeroelastic steps accept on the residual only
(no a-posteriori shortcut); constrained aeroelastic models are refused.

Inputs (loads, body motion, air data, gust, held flap deflections) reach
the stepper through one call, :meth:`Transient.set_inputs`, and take
effect at the next step (beam/step_inputs.py: one home per input).
"""

from __future__ import annotations

import dataclasses
import time as _time
import warnings

import numpy as np

from ..errors import ModelError, SolverError
from . import _eom_kernels as _eom, aero_step
from .body_motion import body_tangent, gyroscopic
from .initial_state import StepState, initial_acceleration, settle_massless
from . import articulated as _articulated
from .linalg import NO_FACTORS, CondensedInflow, Factors, factor, solve
from .loads import LoadSet
from .static import StaticProblem, solve_static
from .newton import POLICY, step_residual
from .step_inputs import StepperInputs
from .system import BeamSystem


#: largest rho_inf without a warning for constrained models: at rho_inf = 1
#: the index-3 scheme was seen to blow up on a joined beam released from a
#: 12%-of-span deflection (0.99: after 2 s; 0.95 and 0.9: stable)
RHO_INF_CONSTRAINED_MAX = 0.95


def _same_step(h1, h2) -> bool:
    """Step sizes equal up to round-off (a caller stepping to a target time
    produces steps that differ in the last bits)."""
    return h1 is not None and abs(h1 - h2) <= 1e-9 * abs(h2)


def alpha_parameters(rho_inf: float):
    """(alpha_m, alpha_f, gamma, beta) of Chung & Hulbert (1993)."""
    r = float(rho_inf)
    if not 0.0 <= r <= 1.0:
        raise ValueError(f"rho_inf must be in [0, 1], got {rho_inf}")
    am = (2 * r - 1) / (r + 1)
    af = r / (r + 1)
    gamma = 0.5 - am + af
    beta = 0.25 * (1 - am + af) ** 2
    return am, af, gamma, beta


class Transient(StepperInputs):
    """Time stepper for one model.  See docs/api.md.

    model: a Model; loads: LoadSet (signals evaluated at the simulated
    time); rho_inf: spectral radius at infinity in [0, 1] (1 = no numerical
    dissipation); tol: relative residual tolerance of the Newton
    iterations; max_iter: iterations per step before the step is retried
    in substeps (default ``policy.max_iter_transient``, 12).  Initial
    state: ``eps`` (n_e, 4, default eps0) at rest.

    Models with ``aero`` (module docstring): ``speed`` [m/s] scales the
    freestream; ``mu`` initial inflow states (n_strips, N) [m/s] (default:
    the steady ones of the initial strain, lambda = 0); ``gust`` a gust
    field or uniform gust velocity (default: the load set's gusts).
    ``self.aero`` is the AeroModel (None without aero).  Later inputs:
    :meth:`set_inputs` (beam/step_inputs.py).

    ``state`` is the integrator state (:class:`~.initial_state.StepState`;
    ``t``, ``q``, ``v``, ``qdd``, ``a``, ``lam``, ``mu`` read it);
    ``stats['residual']`` is the last step's relative residual in the
    max-norm of :func:`~strainbeam_ros.beam.newton.step_residual`.
    """

    #: the Newton constants (beam/newton.py); assign a NewtonPolicy to change
    policy = POLICY
    #: unconstrained structural models iterate in compiled code
    #: (_eom_kernels.newton_kernel, the same iteration as the Python loop
    #: of _step, which constrained models take); False makes them take the
    #: Python loop.  Aeroelastic models always iterate in compiled code
    #: (beam/aero_step.py)
    compiled_loop = True
    #: unconstrained structural models from this many elements on solve
    #: the Newton matrix by the O(n) recursion of beam/articulated.py (the
    #: crossover measured with bench/bench.py, docs/performance.md)
    articulated_min_elements = 20

    def __init__(self, model, loads: LoadSet = None, rho_inf: float = 0.9,
                 tol: float = 1e-6, max_iter: int = None, eps=None, eps_dot=None,
                 system: BeamSystem = None, speed: float = None, mu=None, gust=None):
        self.model = model
        self.sys = system or BeamSystem(model)
        self._eom = _eom.Eom(self.sys)
        self.aero = self.sys.aero
        if self.aero is None:
            for name, val in (("speed", speed), ("mu", mu), ("gust", gust)):
                if val is not None:
                    raise ModelError(model.source, "aero",
                                     f"'{name}' needs a model with 'aero'")
        else:
            if model.constraints:
                raise ModelError(model.source, "constraints",
                                 "aeroelastic transients of constrained models are not "
                                 "supported")
            if speed is not None:
                self.aero.set_speed(speed)
        # the inputs (loads, body motion, air, gust, flaps): beam/step_inputs.py
        self._init_inputs(loads, gust)
        self._init_mu = None if mu is None else np.array(mu, float)
        self._mu_reset = self._init_mu
        self.rho_inf = float(rho_inf)
        self.am, self.af, self.gamma, self.beta = alpha_parameters(rho_inf)
        self.tol = float(tol)
        self.max_iter = int(self.policy.max_iter_transient if max_iter is None else max_iter)
        # free flight: B's motion solved with the strains (beam/free_step.py)
        self.free = None
        if getattr(model, "free_flight", None) is not None:
            from .free_flight import FreeBody
            if model.constraints:
                raise ModelError(model.source, "free_flight",
                                 "constraints in free flight are not supported")
            self.free = FreeBody(self.sys, model.body, model.free_flight, model.gravity)
            self._flight_reset = None
        if self.free is None or self.free.m_total <= 0.0:
            self.sys.require_mass("transient analysis")
        self._prob = StaticProblem(self.sys, None)
        self.cons = self._prob.cons
        if self.cons.m and self.rho_inf > RHO_INF_CONSTRAINED_MAX:
            warnings.warn(
                f"rho_inf = {self.rho_inf:g} with constraints: index-3 generalized-alpha "
                f"without numerical dissipation can go unstable at large amplitude "
                f"(multipliers grow until Newton fails; Cardona & Geradin 1989); use "
                f"rho_inf <= {RHO_INF_CONSTRAINED_MAX:g}", RuntimeWarning, stacklevel=2)
        self._init_eps = (self.sys.eps0.copy() if eps is None
                          else np.array(eps, float).ravel())
        self._init_epsd = (np.zeros(self.sys.ns) if eps_dot is None
                           else np.array(eps_dot, float).ravel())
        #: factorizations: iteration matrices factored since construction
        #: (modified Newton keeps one over many steps); factor_method: the
        #: last one's, 'cholesky' or 'lu' (None before the first);
        #: acceptance: how the last (sub)step was accepted, 'residual' (below
        #: tol at the iterate) or 'contraction' (a posteriori, beam/newton.py)
        self.stats = dict(iterations=0, residual=0.0, substeps=1, step_time_s=0.0,
                          failures=0, constraint_violation=0.0, factorizations=0,
                          factor_method=None, acceptance=None)
        self._lu = None
        self._lu_h = None
        self.reset()

    # ---------------------------------------------------------------- state
    def reset(self, eps=None, eps_dot=None, mu=None):
        """Back to the initial state (or the given one) at t = 0; ``mu``:
        inflow states of an aero model (default: the initial ones).
        Pending inputs (set_inputs) take effect here."""
        self._apply_inputs()
        self._mu_reset = self._init_mu if mu is None else np.array(mu, float)
        if self.free is not None:
            self._flight_reset = None
        self._set_state(self._init_eps if eps is None else eps,
                        self._init_epsd if eps_dot is None else eps_dot,
                        np.zeros(self.cons.m), t=0.0)

    @property
    def state(self):
        """The integrator state (StepState).  A step replaces it by a new
        one and never writes the arrays of the old, so a saved state stays
        valid; assigning one (e.g. saved earlier) puts the stepper back there
        and forgets the caches (factored matrix, kinematics, balance())."""
        return self._state

    @state.setter
    def state(self, value):
        if not isinstance(value, StepState):
            raise TypeError(f"state must be a StepState, got {type(value).__name__}")
        self._state = value
        self._drop_caches()
        if self.free is not None:
            from . import free_step
            free_step.sync(self)

    t = property(lambda self: self.state.t, doc="simulated time [s]")
    q = property(lambda self: self.state.q, doc="strains (n_s,)")
    v = property(lambda self: self.state.v, doc="strain rates (n_s,) [1/s]")
    qdd = property(lambda self: self.state.qdd, doc="strain accelerations (n_s,) [1/s^2]")
    a = property(lambda self: self.state.a, doc="auxiliary acceleration (n_s,) [1/s^2]")
    lam = property(lambda self: self.state.lam, doc="constraint multipliers (m,)")
    mu = property(lambda self: self.state.mu, doc="inflow states (n_strips, N) [m/s]")

    def outputs(self):
        """Root wrench and IMU readings at the current state
        (:class:`~strainbeam_ros.beam.outputs.Readings`)."""
        if getattr(self, "_outputs", None) is None:
            from .outputs import FlightOutputs
            self._outputs = FlightOutputs(self.sys)
        return self._outputs.transient(self)

    def _balance_key(self):
        return (self.t, id(self.loads), id(self.body_motion), id(self.q))

    def balance(self):
        """The terms of Eq. 68 at the current state as node loads: (st,
        Hd, acc, f, inert) with st the kinematics, Hd = H' [m/s], acc the
        node accelerations relative to the inertial frame (with the body
        motion) [m/s^2], f the applied loads with gravity (and the air
        loads) and inert = M acc (N, 4, 3) in B.  The last step's final
        residual evaluation when it was made at this state (the step
        accepted on its residual, same loads and body motion), else one
        compiled evaluation.  The arrays are valid until the next step."""
        cache = self._balance_cache
        if cache is not None and cache[0] == self._balance_key():
            bufs = cache[1]
        else:
            self._residual(self.q, self.v, self.qdd, self.t)
            bufs = self._last_bufs
            self._balance_cache = (self._balance_key(), bufs)
        st = self._eom.state(self.q, self.v, bufs)
        return st, bufs[7], bufs[10], bufs[11], bufs[12]

    def solve_static(self, **kw):
        """Jump to the static equilibrium under the current loads (and the
        body motion) at the current time, at rest (pending inputs take
        effect first).  Returns the StaticResult."""
        self._apply_inputs()
        if self.free is not None:
            raise ModelError(self.model.source, "free_flight",
                             "a free aircraft has no static equilibrium (it falls): trim it "
                             "instead, or remove the free_flight block")
        self._mu_reset = None       # the steady inflow of the equilibrium
        loads = self.loads
        if self.body_motion is not loads.body_motion:
            loads = dataclasses.replace(loads, body_motion=self.body_motion)
        if self.aero is not None and np.any(self._wind) and "air" not in kw:
            # a steady wind adds to the freestream (step_inputs.py, prescribed motion)
            kw["air"] = dataclasses.replace(self.aero.air, velocity=tuple(
                np.asarray(self.aero.air.velocity) + self._wind))
        res = solve_static(self.model, loads, t=self.t, eps_start=self.q.reshape(-1, 4),
                           system=self.sys, **kw)
        self._set_state(res.eps, np.zeros(self.sys.ns), res.lam)
        return res

    def _set_state(self, eps, eps_dot, lam, t=None):
        """Strain, rate and multipliers at time t [s] (default: now); a
        consistent acceleration (beam/initial_state.py); no integrator
        history (aero: inflow states, steady ones unless given, and their
        consistent rates)."""
        aero = self.aero
        t = self.t if t is None else float(t)
        q = np.array(eps, float).ravel()
        if self.free is not None:
            from . import free_step
            fl = self._flight_reset or free_step.initial_body(self)
            # load-file gusts placed anew from this body state (step_inputs.py)
            self._world_gusts, self._gust_anchor = None, (fl, t)
            free_step.set_state(self, t, q, np.array(eps_dot, float).ravel(),
                                np.array(lam, float), fl)
            self._st = self.sys.kin.evaluate(q.reshape(-1, 4), order=1)
            return
        mu = mud = None
        if aero is not None:
            st = self.sys.kin.evaluate(q.reshape(-1, 4), order=0)
            if self._mu_reset is None:
                vg = self._gust(t, st.H)[0]
                mu = aero.steady_states(st.H[aero.nodes], v_gust=vg, body=self._air(t))
            else:
                mu = np.array(self._mu_reset, float).reshape(aero.n, aero.N)
            mud = np.zeros_like(mu)
        s = self._state = StepState(t, q, np.array(eps_dot, float).ravel(), None, None,
                                   np.array(lam, float), mu=mu, mud=mud)
        s.q = settle_massless(self)
        s.qdd = initial_acceleration(self)
        s.a = s.qdd.copy()
        self._drop_caches()
        self._st = self.sys.kin.evaluate(s.q.reshape(-1, 4), order=1)
        if aero is not None:
            s.mud = self._aero_eval(self._st, s.q, s.v, s.qdd, s.mu, t)[1]
            s.bmu = s.mud.copy()

    def _drop_caches(self):
        """Forget what was computed at an earlier state: the factored
        iteration matrix, the kinematics and the balance() evaluation."""
        self._lu = None
        self._st = None
        self._balance_cache = None

    @property
    def eps(self):
        return self.q.reshape(-1, 4).copy()

    @property
    def eps_dot(self):
        return self.v.reshape(-1, 4).copy()

    @property
    def H(self):
        """(N, 4, 3): node positions H[:, 0] [m] and axes rows H[:, 1:] in B."""
        return self._kin_state().H.copy()

    def _kin_state(self):
        """Kinematics at the current strain (evaluated lazily: a step
        accepted on its correction size has none yet)."""
        if self._st is None:
            self._st = self.sys.kin.evaluate(self.q.reshape(-1, 4), order=1)
        return self._st

    def energy(self):
        """dict kinetic, strain, gravity [J] and total (free flight: the
        rigid motion in the kinetic energy, the world gravity potential;
        docs/theory/free-flight.md Sec. 6)."""
        st = self.sys.kin.evaluate(self.q.reshape(-1, 4), order=1)
        if self.free is not None:
            return self.free.energy(st, st.forward(self.v), self.q, self.state.flight)
        T = self.sys.kinetic_energy(st, self.v)
        U = self.sys.strain_energy(self.q)
        V = self.sys.gravity_potential(st)
        return dict(kinetic=T, strain=U, gravity=V, total=T + U + V)

    # ---------------------------------------------------------- free flight
    def body_state(self, t):
        """The BodyState at time t [s] (None without body motion); free
        flight: that of the current body state (or Newton iterate)."""
        if self.free is not None:
            return self._ff_body
        return super().body_state(t)

    @property
    def flight(self):
        """B's motion (:class:`~strainbeam_ros.beam.free_flight.FlightState`)
        of a free model, None otherwise."""
        if self.free is None:
            return None
        return self.state.flight.flight_state()

    def momentum(self):
        """(linear (3,) [kg m/s], angular (3,) [kg m^2/s] about the world
        origin), world frame, of body and members (free models;
        docs/theory/free-flight.md Sec. 6)."""
        if self.free is None:
            raise ModelError(self.model.source, "free_flight",
                             "momentum() needs a model with a free_flight block")
        st = self.sys.kin.evaluate(self.q.reshape(-1, 4), order=1)
        return self.free.momentum(st, st.forward(self.v), self.state.flight)

    def set_flight(self, flight=None, **kw):
        """Set B's motion now (free models): a FlightState-like object
        (attributes position, quaternion, velocity, angular_velocity) and/or
        keywords of the same names (units and frames of FlightState); the
        others keep their current value.  The strains stay, the
        accelerations become consistent; the next reset() returns to the
        file's initial state."""
        if self.free is None:
            raise ModelError(self.model.source, "free_flight",
                             "set_flight needs a model with a free_flight block")
        from .free_flight import BodyStep
        cur = self.state.flight
        val = dict(position=cur.p, quaternion=cur.zeta, velocity=cur.beta[:3],
                   angular_velocity=cur.beta[3:])
        for k in val:
            if flight is not None and getattr(flight, k, None) is not None:
                val[k] = getattr(flight, k)
        for k, x in kw.items():
            if k not in val:
                raise TypeError(f"set_flight: unknown keyword '{k}' (one of {', '.join(val)})")
            val[k] = x
        n = {"position": 3, "quaternion": 4, "velocity": 3, "angular_velocity": 3}
        arr = {}
        for k, x in val.items():
            a = np.array(x, float).ravel()
            if a.shape != (n[k],) or not np.all(np.isfinite(a)):
                raise ValueError(f"set_flight: {k} must be {n[k]} finite numbers, got {x!r}")
            arr[k] = a
        z = arr["quaternion"] / np.linalg.norm(arr["quaternion"])
        beta = np.concatenate([arr["velocity"], arr["angular_velocity"]])
        self._flight_reset = BodyStep(arr["position"], z, beta, np.zeros(6), np.zeros(6))
        try:
            self._set_state(self.q, self.v, self.lam)
        finally:
            self._flight_reset = None
        return self

    # ------------------------------------------------------------- dynamics
    def residual(self, q, v, qdd, t):
        """Eq. 68 without constraint terms at strains q, rates v [1/s] and
        accelerations qdd [1/s^2] (n_s,) and time t [s] (loads, body motion
        and, aero models, air loads at the current inflow states): (r,
        scale), r (n_s,) the generalized forces conjugate to the strains
        (J^T of node loads [N, N m] in B, plus K (q - eps0) + C qd) and scale
        [N] the largest nodal force component, the denominator of
        :func:`~strainbeam_ros.beam.newton.step_residual`."""
        _, r, scale = self._residual(q, v, qdd, t)
        return r.copy(), scale

    def _residual(self, q, v, qdd, t, mu=None):
        """Eq. 68 residual without constraint terms, in one adjoint pass:
        r = J^T (M (J qdd + J' v) - f_ext) + C v + K (q - eps0), f_ext
        with the air loads at inflow states ``mu`` (default the current
        ones) of an aero model, whose model rates mu' are left in
        ``self._mud_model``.  Returns (st, r, scale) where scale measures
        the force level."""
        eom = self._eom
        q = np.ascontiguousarray(q, float)
        v = np.ascontiguousarray(v, float)
        bufs = eom.buffers()
        st, Hd, acc = eom.rates(q, v, np.ascontiguousarray(qdd, float), bufs)
        terms = eom.load_terms(self.loads, t, self.body_state(t))
        fa = _eom.EMPTY_F
        if self.aero is not None:
            fa, self._mud_model = self._aero_eval(st, q, v, qdd, self.mu if mu is None else mu,
                                                  t, Hd, acc)
            self._last_rates = (Hd, acc)
        r, scale = eom.finish(q, v, terms, bufs, fa)
        self._last_bufs = bufs
        return st, r, scale

    def step(self, dt: float):
        """Advance the simulated time by ``dt`` [s].  Retries failing steps
        in substeps; raises SolverError (state unchanged) if all fail.
        Pending inputs (:meth:`set_inputs`) take effect at its start."""
        dt = float(dt)
        if not dt > 0 or not np.isfinite(dt):
            raise ValueError(f"dt must be a positive finite number, got {dt}")
        self._apply_inputs()
        t0 = _time.perf_counter()
        # a step builds a new StepState and never writes the old one's
        # arrays: keeping the object suffices for the rollback
        saved = self.state
        last = None
        subs = self.policy.substeps
        for n_sub in subs:
            iters = 0
            try:
                h = dt / n_sub
                for _ in range(n_sub):
                    iters += self._step(h)
                self.stats.update(iterations=iters, substeps=n_sub,
                                  step_time_s=_time.perf_counter() - t0)
                if self.cons.m:
                    self.stats["constraint_violation"] = self.cons.violation(self._kin_state())
                return self
            except SolverError as exc:
                last = exc
                # (the setter forgets the caches: the compiled loop's buffers
                # may have been written since, they alternate between two sets)
                self.state = saved
        self.stats["failures"] += 1
        raise SolverError(f"transient step at t = {self.t:.6g} s (dt = {dt:g} s) failed "
                          f"even in {subs[-1]} substeps: {last}", t=self.t,
                          **(last.info if last else {}))

    def _iteration_factors(self, q, h, bp, gp):
        """Factors of a structural step's Newton matrix at q: the O(n)
        articulated ones of beta' M_FF + gamma' C + K (beam/articulated.py,
        no load stiffness or body tangent: docs/theory/time-integration.md
        Sec. 5) for an unconstrained model of ``articulated_min_elements``
        elements or more, else the dense :meth:`_tangent`."""
        plan = self.__dict__.get("_art_plan", False)
        if plan is False:
            big = not self.cons.m and self.sys.ne >= self.articulated_min_elements
            plan = self._art_plan = _articulated.plan(self.sys) if big else None
        if plan is None:
            return self._tangent(q, h, bp, gp)
        st = self.sys.kin.evaluate(q.reshape(-1, 4), order=1)
        return Factors(*_articulated.factor(plan, self.sys, st, bp, gp))

    def _tangent(self, q, h, bp, gp):
        """Factors of the iteration matrix at q: beta' M_FF + gamma' C + K -
        dR_ext/d eps (+ constraint curvature, scaled saddle point)."""
        sys = self.sys
        st = sys.kin.evaluate(q.reshape(-1, 4), order=2)
        _, dR, _ = sys.external_force(st, self.loads, self.t + h, tangent=True)
        S = sys.M_FF(st)                 # a new array: combined in place
        S *= bp
        S += sys.K
        S -= dR
        if sys.has_damping:
            S += gp * sys.C
        body = self.body_state(self.t + h)
        # symmetric unless loads turn with the nodes (follower loads, dead
        # moments: their load stiffness is not symmetric) or the body moves
        _, Md, Ff, Mf = sys.node_loads(self.loads, self.t + h)
        symmetric = body is None and not (Md.any() or Ff.any() or Mf.any())
        if body is not None:
            # centrifugal / Euler stiffness and the gyroscopic matrix; the
            # Coriolis load is taken at the current rate (modified Newton)
            S = S + body_tangent(sys, st, body, st.forward(self.v))
            if body.rotating:
                S = S + gp * gyroscopic(sys, st, body)
        m = self.cons.m
        if m:
            _, A = self.cons.evaluate(st)
            S = S + self.cons.hessian(st, self.lam)
            S = np.block([[S, bp * A.T], [bp * A, np.zeros((m, m))]])
            symmetric = False
        return factor(S, symmetric)

    def _tangent_aero(self, q, v, qdd, mu, h, bp, gp, cmu):
        """Factors of the coupled iteration matrix of an aero model at the
        iterate (module docstring), with the body-motion blocks; the inflow
        states are eliminated strip by strip (linalg.CondensedInflow)."""
        sys = self.sys
        aero = self.aero
        t1 = self.t + h
        st = sys.kin.evaluate(q.reshape(-1, 4), order=2, direction=v.reshape(-1, 4))
        Hd = st.forward(v)
        acc = st.forward(qdd) + st.accel_quadratic(Hdot=Hd)
        _, dR, _ = sys.external_force(st, self.loads, t1, tangent=True)
        vg, vgd = self._gust(t1, st.H)
        # the air blocks along the Newton increment (eps, eps', eps'') =
        # (1, gp, bp): T_A = K_A + gp C_A - bp M_A in one chain
        blk = aero.iteration_blocks(st, mu, Hd[aero.nodes], acc[aero.nodes], bp, gp,
                                    delta=self._flaps(t1), v_gust=vg, vdot_gust=vgd,
                                    body=self._air(t1))
        S = bp * sys.M_FF(st) + gp * sys.C + sys.K - dR - blk["T_A"]
        body = self.body_state(t1)
        if body is not None:
            # as in _tangent, at the iterate's rate; the gyroscopic matrix
            # (times gp) in the same J^T (M x X) J product
            S += body_tangent(sys, st, body, Hd, gp)
        Ab = blk["A_mu_blocks"]
        nss, N = Ab.shape[0], aero.N
        nm = nss * N
        W = blk["W"]
        # D = I / cmu - A_mu, block diagonal
        D = np.zeros((nss, N, nss, N))
        ar = np.arange(nss)
        D[ar, :, ar, :] = -Ab
        D = D.reshape(nm, nm)
        D[np.diag_indices(nm)] += 1.0 / cmu
        return CondensedInflow.factor(S, blk["G_mu"], W, D, aero.N)

    def _predict(self, h, quadratic=False):
        """The step's predictor from ``self.state``: (q, v, qdd, extrapolate)
        with the acceleration extrapolated linearly from the last two steps
        of the same size (``extrapolate``; constant acceleration after a
        change of h), one compiled kernel for every model; ``quadratic``
        (aero models): from the last three when there are (3 qdd_n - 3
        qdd_n-1 + qdd_n-2, passed to the kernel's linear form 2 qdd_n - p
        as p; docs/theory/time-integration.md Sec. 3)."""
        s = self.state
        extrapolate = s.qdd_prev is not None and _same_step(s.h_prev, h)
        ns = self.sys.ns
        q, v, qdd = np.empty(ns), np.empty(ns), np.empty(ns)
        prev = s.qdd_prev if extrapolate else s.qdd
        if quadratic and extrapolate and s.qdd_prev2 is not None:
            prev = 3.0 * s.qdd_prev - s.qdd_prev2 - s.qdd
        _eom.predict_kernel(s.q, s.v, s.a, s.qdd, prev, extrapolate, h, self.am, self.af,
                            self.gamma, self.beta, q, v, qdd)
        return q, v, qdd, extrapolate

    def _step(self, h):
        """One generalized-alpha step of size h [s] from ``self.state``
        (module docstring; the Newton constants: ``self.policy``, see
        beam/newton.py).  Returns the residual evaluations made."""
        if self.free is not None:
            from . import free_step
            return free_step.step(self, h)
        am, af, gamma, beta = self.am, self.af, self.gamma, self.beta
        ns, m = self.sys.ns, self.cons.m
        aero = self.aero
        P = self.policy
        s = self.state
        t1 = s.t + h
        q, v, qdd, extrapolate = self._predict(h, quadratic=aero is not None)
        lam = s.lam.copy()
        bp = (1 - am) / (beta * h * h * (1 - af))
        gp = gamma / (beta * h)
        if self._lu is not None and not _same_step(self._lu_h, h):
            self._lu = None
        if aero is not None:
            # inflow states: the rate extrapolated linearly (with the
            # quadratic acceleration: one correction less per step, Sec. 3
            # of docs/theory/time-integration.md), first-order alpha form
            mud = (2.0 * s.mud - s.mud_prev if extrapolate and s.mud_prev is not None
                   else s.mud.copy())
            b1 = np.empty(mud.size)
            _eom.alpha_rate_kernel(af, am, s.mud.ravel(), s.bmu.ravel(), mud.ravel(), b1)
            mu = s.mu + h * ((1 - gamma) * s.bmu + gamma * b1.reshape(mud.shape))
            # the whole iteration in compiled code (beam/aero_step.py)
            it, rel, st, bufs = aero_step.iterate(self, q, v, qdd, mu, mud, h, bp, gp)
            self._accept(h, rel, st, q, v, qdd, lam, bufs, mu, mud)
            return it
        # a-posteriori acceptance (below) only where the residual is the
        # whole story: unconstrained structural models, which take the
        # compiled loop (the same iteration; this one with compiled_loop
        # off, as the test comparing the two does)
        shortcut = not m
        if shortcut and self.compiled_loop:
            it, rel, st, bufs, q, v, qdd = self._iterate_compiled(q, v, qdd, h, bp, gp)
            self._accept(h, rel, st, q, v, qdd, lam, bufs)
            return it
        fresh = False
        rel_prev = np.inf
        accepted = False
        for it in range(1, self.max_iter + 1):
            st, r, scale = self._residual(q, v, qdd, t1)
            if m:
                Phi, A = self.cons.evaluate(st)
                r = np.concatenate([r + A.T @ lam, bp * Phi])
            if not np.all(np.isfinite(r)):
                raise SolverError("non-finite residual", iterations=it)
            rel = step_residual(r[:ns], scale)
            cviol = float(np.abs(r[ns:]).max() / bp / self.cons.span) if m else 0.0
            if rel < self.tol and cviol < P.constraint_tol_transient:
                accepted = True
                bufs = self._last_bufs
                break
            # modified Newton: keep the factorization while it contracts fast
            rate = rel / rel_prev
            if self._lu is None or P.refresh(rate, fresh):
                self._refactor(self._iteration_factors(q, h, bp, gp), h)
                fresh = True
            rel_prev = rel
            d = solve(self._lu, r)
            np.negative(d, out=d)
            dq = d[:ns]
            q = q + dq
            v = v + gp * dq
            qdd = qdd + bp * dq
            if m:
                lam = lam + bp * d[ns:]
            # Accept without another residual evaluation when the iteration
            # contracts fast: the residual after this correction is then
            # about rate * rel (linear convergence of modified Newton),
            # below the tolerance.  (Or when at the round-off floor.)
            if shortcut and it > 1:
                dmax = np.abs(dq).max()
                qmax = max(np.abs(q).max(), 1e-300)
                if P.accept_a_posteriori(rate, rel, self.tol, dmax, qmax):
                    st = None
                    accepted = True
                    break
        if not accepted:
            self._not_converged(rel)
        if st is None:
            bufs = None
        self._accept(h, rel, st, q, v, qdd, lam, bufs)
        return it

    def _refactor(self, fac, h):
        """Keep the factors ``fac`` of the iteration matrix for steps of h."""
        self._lu, self._lu_h = fac, h
        self.stats["factorizations"] += 1
        self.stats["factor_method"] = fac.method

    def _not_converged(self, rel):
        raise SolverError(f"Newton did not converge in {self.max_iter} iterations "
                          f"(relative residual {rel:.3g})", iterations=self.max_iter,
                          residual=rel)

    def _accept(self, h, rel, st, q, v, qdd, lam, bufs, mu=None, mud=None):
        """The converged iterate becomes the state at t + h, a new StepState
        (st: its kinematics and bufs the residual's buffers there, or None
        when accepted without a residual there; mu, mud: the inflow states
        and rates of an aero model)."""
        s = self.state
        a = np.empty_like(qdd)
        _eom.alpha_rate_kernel(self.af, self.am, s.qdd, s.a, qdd, a)
        bmu = None
        if mud is not None:
            bmu = np.empty(mud.size)
            _eom.alpha_rate_kernel(self.af, self.am, s.mud.ravel(), s.bmu.ravel(),
                                   mud.ravel(), bmu)
            bmu = bmu.reshape(mud.shape)
        self._state = StepState(s.t + h, q, v, qdd, a, lam, s.qdd, h, mu, mud, bmu,
                                qdd_prev2=s.qdd_prev if _same_step(s.h_prev, h) else None,
                                mud_prev=s.mud)
        self._st = st
        self._balance_cache = None if bufs is None else (self._balance_key(), bufs)
        self.stats["residual"] = rel
        self.stats["acceptance"] = "contraction" if st is None else "residual"

    def _iterate_compiled(self, q, v, qdd, h, bp, gp):
        """The Newton loop of _step for an unconstrained structural model
        in compiled code (_eom_kernels.newton_kernel: the same iteration,
        with the refresh and acceptance constants of ``self.policy``); the
        iteration matrix is refactored here in Python when the kernel asks.
        Returns (it, rel, st or None, bufs or None, q, v, qdd)."""
        eom = self._eom
        t1 = self.t + h
        terms = eom.load_terms(self.loads, t1, self.body_state(t1))
        # two buffer sets in turn: the accepted state's kinematics (self._st,
        # the balance() cache) live in one while the next step fills the other
        sets = self.__dict__.get("_bufsets")
        if sets is None:
            sets = self._bufsets = [eom.buffers(), eom.buffers()]
        sets.reverse()
        bufs = sets[0]
        # (q, v, qdd: the predictor's new arrays, updated in place)
        info = np.array([1.0, 0.0, np.inf, 0.0, 0.0, 0.0])
        d = np.empty_like(q)
        resume = False
        pol = self.policy.compiled_args()
        while True:
            has_lu = self._lu is not None
            status = _eom.newton_kernel(*eom.newton_topo, *terms, *eom.mass, q, v, qdd,
                                        *(self._lu if has_lu else NO_FACTORS), has_lu, bp, gp,
                                        self.tol, self.max_iter, *pol, info, resume, *bufs, d)
            if status != _eom.NEED_TANGENT:
                break
            self._refactor(self._iteration_factors(q, h, bp, gp), h)
            resume = True
        it, rel = int(info[0]), float(info[1])
        if status == _eom.NON_FINITE:
            raise SolverError("non-finite residual", iterations=it)
        if status == _eom.NOT_CONVERGED:
            self._not_converged(rel)
        if status == _eom.ACCEPTED:
            return it, rel, eom.state(q, v, bufs), bufs, q, v, qdd
        return it, rel, None, None, q, v, qdd

    def newton_residual(self, h):
        """The Newton residual of a step of ``h`` [s] ending at the current
        state, with the current inputs, in the order of the step's unknowns:
        Eq. 68 with the constraint forces A^T lam (n_s,) [generalized
        forces], the constraint rows beta' Phi (m,) and, aero models, the
        inflow rows mu' - mu'_model of the unsteady strips [m/s^2]; about 0
        (to ``tol``) after a step.  Its Jacobian is the step's iteration
        matrix (exact at rest; beam/coupling.py's added mass).  The
        evaluation is kept for balance() and outputs() at this state."""
        s = self.state
        st, r, _ = self._residual(s.q, s.v, s.qdd, s.t)
        parts = [r]
        if self.cons.m:
            Phi, A = self.cons.evaluate(st)
            bp = (1 - self.am) / (self.beta * h * h * (1 - self.af))
            parts = [r + A.T @ s.lam, bp * Phi]
        if self.aero is not None:
            parts.append((s.mud - self._mud_model)[self.aero.state_strips].ravel())
        self._balance_cache = (self._balance_key(), self._last_bufs)
        return np.concatenate(parts)
