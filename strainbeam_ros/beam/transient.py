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
when the relative residual is below ``tol``, or (unconstrained models)
when the measured contraction rate of the last two residuals is below 0.1
and predicts the residual after the current correction below tol/2: the
usual a-posteriori test of a linearly converging iteration, which saves
the confirming evaluation.  Constraints are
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
blocks of a moving body frame.  The body frame's rotation (w, alpha of the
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
import scipy.linalg as sla

from ..errors import ModelError, SolverError
from . import _eom_kernels as _eom
from .body_motion import body_tangent, gyroscopic
from .loads import LoadSet
from .static import StaticProblem, solve_static
from .step_inputs import StepperInputs
from .kinematics import KinState
from .system import BeamSystem


#: largest rho_inf without a warning for constrained models: at rho_inf = 1
#: the index-3 scheme was seen to blow up on a joined beam released from a
#: 12%-of-span deflection (0.99: after 2 s; 0.95 and 0.9: stable)
RHO_INF_CONSTRAINED_MAX = 0.95


def _same_step(h1, h2) -> bool:
    """Step sizes equal up to round-off (a caller stepping to a target time
    produces steps that differ in the last bits)."""
    return h1 is not None and abs(h1 - h2) <= 1e-9 * abs(h2)


def _factor(S, symmetric=False):
    """Factors (F-ordered matrix, pivots, kind) of an iteration matrix for
    _eom_kernels.lu_solve_kernel (S may be overwritten).  ``symmetric`` (S
    symmetric up to round-off by construction): Cholesky when positive
    definite (a third less work than LU, which dominates the refactor from
    about 50 elements on; its upper triangle is read), else LU."""
    if symmetric:
        try:
            # S.T is the Fortran-ordered view of S (no copy); equal to S
            c, _ = sla.cho_factor(S.T, lower=False, check_finite=False)
            if np.all(np.isfinite(np.diagonal(c))):
                return c, _NO_LU[1], 1
        except np.linalg.LinAlgError:   # not positive definite
            pass
    if S.flags.c_contiguous:
        # S.T is Fortran-ordered: factored in place, no copy (S is not
        # needed afterwards)
        lu, piv = sla.lu_factor(S.T, overwrite_a=True, check_finite=False)
        return lu, piv, 2
    lu, piv = sla.lu_factor(S, check_finite=False)
    return np.asfortranarray(lu), piv, 0


def _solve(fac, b):
    """x = A^-1 b for the factors of an iteration matrix: a _factor tuple
    or a _CondensedInflow."""
    if isinstance(fac, _CondensedInflow):
        return fac.solve(b)
    x = np.empty_like(b)
    _eom.lu_solve_kernel(*fac, b, x)
    return x


class _CondensedInflow:
    """The coupled iteration matrix of an aeroelastic model,

        T = [[S, -G], [-W, D]],   S (n_s, n_s) structure, D (n_mu, n_mu) inflow,

    solved by eliminating the inflow states: D is block diagonal, one
    N x N block per strip with inflow states (each strip's Peters states
    depend only on its own motion), so

        (S - G D^-1 W) x1 = b1 + G D^-1 b2,   x2 = D^-1 (b2 + W x1)

    leaves one n_s x n_s factorization (the 64 strains of the flying wing
    instead of its 328 unknowns) and small block solves.  Built by
    :meth:`factor`, which falls back to the whole matrix (a _factor tuple)
    when D is not block diagonal."""

    def __init__(self, Dinv, G, DinvW, fac):
        self.Dinv, self.G, self.DinvW, self.fac = Dinv, G, DinvW, fac
        self.ns = G.shape[0]

    @classmethod
    def factor(cls, S, G, W, D, N):
        ns, nm = S.shape[0], D.shape[0]
        n = nm // N if N else 0
        if n * N != nm or n == 0:
            if nm == 0:
                return _factor(S)
            return _factor(np.block([[S, -G], [-W, D]]))
        blocks = D.reshape(n, N, n, N)
        diag = blocks[np.arange(n), :, np.arange(n), :].copy()     # (n, N, N)
        rest = blocks.copy()
        rest[np.arange(n), :, np.arange(n), :] = 0.0
        if np.any(rest):
            return _factor(np.block([[S, -G], [-W, D]]))
        Dinv = np.linalg.inv(diag)
        DinvW = np.einsum("sij,sjk->sik", Dinv, W.reshape(n, N, ns)).reshape(nm, ns)
        Sc = S - G @ DinvW
        return cls(Dinv, G, DinvW, _factor(Sc))

    def solve(self, b):
        ns = self.ns
        n, N, _ = self.Dinv.shape
        y = np.einsum("sij,sj->si", self.Dinv, b[ns:].reshape(n, N)).ravel()
        x = np.empty_like(b)
        x1 = x[:ns]
        _eom.lu_solve_kernel(*self.fac, b[:ns] + self.G @ y, x1)
        x[ns:] = y + self.DinvW @ x1
        return x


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



_NO_LU = (np.zeros((1, 1), order="F"), np.zeros(1, np.int32), 0)
_EMPTY_F = np.zeros((0, 4, 3))


class _Eom:
    """The compiled residual of one system (beam/_eom_kernels.py): the
    kernels' constant arguments, fresh state buffers, the load terms at a
    time, and a KinState wrapping the buffers of an evaluation."""

    def __init__(self, sys):
        kin = sys.kin
        self.sys, self.kin = sys, kin
        self.rates_topo = (kin.order, kin.parent64, kin.joint_of, kin.joint_start,
                           kin.joint_elem, kin.T_static, kin.H_clamp, kin.s_joint)
        self.loads_topo = (kin.order, kin.parent64, kin.joint_node, kin.joint_start,
                           kin.joint_elem)
        self.newton_topo = (kin.order, kin.parent64, kin.joint_of, kin.joint_node,
                            kin.joint_start, kin.joint_elem, kin.T_static, kin.H_clamp,
                            kin.s_joint)
        self.mass = (*sys._M4_csr, sys.Kb, sys.Cb, bool(sys.has_damping), sys.eps0)
        self._zero33 = np.zeros((3, 3))
        self._zero3 = np.zeros(3)

    def buffers(self):
        """E, dE, dEv, d2Ev (joints), T, G, H, Hd, acc, tmp, acct, f,
        inert, Y (nodes), r (n_s,): new arrays every time, so that a
        KinState may keep them."""
        K, N = self.kin.joint_node.shape[0], self.sys.N
        e = np.empty
        return (e((K, 4, 4)), e((K, 4, 4, 4)), e((K, 4, 4)), e((K, 4, 4)),
                e((N, 4, 4)), e((N, 4, 4)), e((N, 4, 3)), e((N, 4, 3)), e((N, 4, 3)),
                e((N, 4, 3)), e((N, 4, 3)), e((N, 4, 3)), e((N, 4, 3)), e((N, 4, 3)),
                e(self.sys.ns))

    def load_terms(self, loads, t, body):
        """(f_gravity, Fd, Md, Ff, Mf, body_on, P, Omega, a0) at time t [s]
        for the kernels (body: a BodyState or None)."""
        Fd, Md, Ff, Mf = self.sys.node_loads(loads, t)
        if body is None:
            return (self.sys.f_gravity, Fd, Md, Ff, Mf, False, self._zero33, self._zero33,
                    self._zero3)
        return (self.sys.f_gravity, Fd, Md, Ff, Mf, True, np.ascontiguousarray(body.P),
                np.ascontiguousarray(body.Omega), np.asarray(body.a, float))

    def state(self, q, v, bufs):
        """KinState (order 1 along v) on the buffers of an evaluation at q."""
        E, dE, dEv, d2Ev, T, G, H = bufs[:7]
        st = KinState(self.kin, q.reshape(-1, 4), H, G)
        st.T, st.E, st.dE = T, E, dE
        st.direction, st.dEv, st.d2Ev = v.reshape(-1, 4), dEv, d2Ev
        return st

    def rates(self, q, v, qdd, bufs):
        """Kinematics and node rates at (q, v, qdd) into bufs; returns
        (st, Hd, acc relative to B)."""
        _eom.rates_kernel(*self.rates_topo, q, v, qdd, *bufs[:10])
        return self.state(q, v, bufs), bufs[7], bufs[8]

    def finish(self, q, v, terms, bufs, f_extra=_EMPTY_F):
        """The residual's second stage (after rates): returns (r, scale);
        bufs then hold acct (with the body motion), f (applied loads incl.
        f_extra) and inert = M acct."""
        E, dE, dEv, d2Ev, T, G, H, Hd, acc, tmp, acct, f, inert, Y, r = bufs
        scale = _eom.loads_kernel(*self.loads_topo, T, dE, H, Hd, acc, *terms[:5], f_extra,
                                  *terms[5:], *self.mass, q, v, acct, f, inert, Y, r)
        return r, scale


class Transient(StepperInputs):
    """Time stepper for one model.  See docs/api.md.

    model: a Model; loads: LoadSet (signals evaluated at the simulated
    time); rho_inf: spectral radius at infinity in [0, 1] (1 = no numerical
    dissipation); tol: relative residual tolerance of the Newton
    iterations; max_iter: iterations per step before the step is retried
    in substeps.  Initial state: ``eps`` (n_e, 4, default eps0) at rest.

    Models with ``aero`` (module docstring): ``speed`` [m/s] scales the
    freestream; ``mu`` initial inflow states (n_strips, N) [m/s] (default:
    the steady ones of the initial strain, lambda = 0); ``gust`` a gust
    field or uniform gust velocity (default: the load set's gusts).
    ``self.aero`` is the AeroModel (None without aero).  Later inputs:
    :meth:`set_inputs` (beam/step_inputs.py).
    """

    _STATE = ("t", "q", "v", "qdd", "a", "lam", "_st", "_qdd_prev", "_h_prev")
    #: unconstrained structural models iterate in compiled code
    #: (_eom_kernels.newton_kernel); off only to test it against the loop
    #: of _step
    _COMPILED_LOOP = True
    _AERO_STATE = ("mu", "mud", "bmu")

    def __init__(self, model, loads: LoadSet = None, rho_inf: float = 0.9,
                 tol: float = 1e-6, max_iter: int = 12, eps=None, eps_dot=None,
                 system: BeamSystem = None, speed: float = None, mu=None, gust=None):
        self.model = model
        self.sys = system or BeamSystem(model)
        self._eom = _Eom(self.sys)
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
            self._STATE = self._STATE + self._AERO_STATE
        # the inputs (loads, body motion, air, gust, flaps): beam/step_inputs.py
        self._init_inputs(loads, gust)
        self._init_mu = None if mu is None else np.array(mu, float)
        self._mu_reset = self._init_mu
        self.rho_inf = float(rho_inf)
        self.am, self.af, self.gamma, self.beta = alpha_parameters(rho_inf)
        self.tol = float(tol)
        self.max_iter = int(max_iter)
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
        #: (modified Newton keeps one over many steps)
        self.stats = dict(iterations=0, residual=0.0, substeps=1, step_time_s=0.0,
                          failures=0, constraint_violation=0.0, factorizations=0)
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
        self.t = 0.0
        self._set_state(self._init_eps if eps is None else eps,
                        self._init_epsd if eps_dot is None else eps_dot,
                        np.zeros(self.cons.m))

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
        self._mu_reset = None       # the steady inflow of the equilibrium
        loads = self.loads
        if self.body_motion is not loads.body_motion:
            loads = dataclasses.replace(loads, body_motion=self.body_motion)
        res = solve_static(self.model, loads, t=self.t, eps_start=self.q.reshape(-1, 4),
                           system=self.sys, **kw)
        self._set_state(res.eps, np.zeros(self.sys.ns), res.lam)
        return res

    def _set_state(self, eps, eps_dot, lam):
        """Strain, rate and multipliers; a consistent acceleration; no
        integrator history (aero: inflow states, steady ones unless given,
        and their consistent rates)."""
        aero = self.aero
        if aero is not None:
            q = np.array(eps, float).ravel()
            st = self.sys.kin.evaluate(q.reshape(-1, 4), order=0)
            if self._mu_reset is None:
                vg = self._gust(self.t, st.H)[0]
                self.mu = aero.steady_states(st.H[aero.nodes], v_gust=vg,
                                             body=self._air(self.t))
            else:
                self.mu = np.array(self._mu_reset, float).reshape(aero.n, aero.N)
            self.mud = np.zeros_like(self.mu)
        self.q = np.array(eps, float).ravel()
        self.v = np.array(eps_dot, float).ravel()
        self.lam = np.array(lam, float)
        self._settle_massless()
        self.qdd = self._initial_acceleration()
        self.a = self.qdd.copy()
        self._lu = None
        self._qdd_prev = self._h_prev = None
        self._balance_cache = None
        self._st = self.sys.kin.evaluate(self.q.reshape(-1, 4), order=1)
        if aero is not None:
            self.mud = self._aero_eval(self._st, self.q, self.v, self.qdd, self.mu, self.t)[1]
            self.bmu = self.mud.copy()

    def _mass_null_space(self, q):
        st = self.sys.kin.evaluate(q.reshape(-1, 4), order=1)
        return self.sys.mass_null_space(self.sys.M_FF(st))

    def _settle_massless(self, max_iter: int = 20):
        """Put the strains that move no mass (massless elements between
        lumped masses) at their quasi-static equilibrium under the current
        state and loads: they have no dynamics of their own, so an initial
        state that leaves them out of balance would make the first step jump.
        Their equations ``Z^T r = 0`` hold no inertia (M J Z = 0), so this
        is a small static solve on the null space ``Z`` of M_FF.  Models
        with constraints are left as given (the multipliers couple in)."""
        if self.cons.m:
            return
        Z = self._mass_null_space(self.q)
        if not Z.shape[1]:
            return
        q = self.q
        for _ in range(max_iter):
            st, r, scale = self._residual(q, self.v, np.zeros_like(q), self.t)
            rz = Z.T @ r
            if np.abs(rz).max() <= 0.01 * self.tol * scale:
                break
            st2 = self.sys.kin.evaluate(q.reshape(-1, 4), order=2)
            _, dR, _ = self.sys.external_force(st2, self.loads, self.t, tangent=True)
            Kz = Z.T @ (self.sys.K - dR) @ Z
            q = q - Z @ np.linalg.solve(Kz, rz)
        if np.all(np.isfinite(q)):
            self.q = q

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
        """dict kinetic, strain, gravity [J] and total."""
        st = self.sys.kin.evaluate(self.q.reshape(-1, 4), order=1)
        T = self.sys.kinetic_energy(st, self.v)
        U = self.sys.strain_energy(self.q)
        V = self.sys.gravity_potential(st)
        return dict(kinetic=T, strain=U, gravity=V, total=T + U + V)

    # ------------------------------------------------------------- dynamics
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
        fa = _EMPTY_F
        if self.aero is not None:
            fa, self._mud_model = self._aero_eval(st, q, v, qdd, self.mu if mu is None else mu,
                                                  t, Hd, acc)
            self._last_rates = (Hd, acc)
        r, scale = eom.finish(q, v, terms, bufs, fa)
        self._last_bufs = bufs
        return st, r, scale

    def _initial_acceleration(self):
        """Accelerations that satisfy Eq. 68 at the current state.  Where
        M_FF is singular (strains that move no mass) the equations are
        solved on the massive subspace: the minimum-norm (least-squares)
        solution, whose massless part is zero; those rows never need M_FF^-1
        (their balance is static, see _settle_massless)."""
        sys = self.sys
        st, r, _ = self._residual(self.q, self.v, np.zeros_like(self.q), self.t)
        if self.aero is not None:
            # (M_FF + M_A) qdd = -r(qdd = 0): the residual is affine in qdd,
            # apparent mass included
            aero = self.aero
            st2 = sys.kin.evaluate(self.q.reshape(-1, 4), order=2)
            Hd, _ = self._last_rates
            jac = aero.node_jacobians(st2.H[aero.nodes], Hd[aero.nodes], None, self.mu,
                                      wrt=("Hdd",), body=self._air(self.t))
            Jn = st2.J[aero.nodes].reshape(aero.n, 12, -1)
            return sla.solve(sys.M_FF(st2) - aero.chain(Jn, jac["Hdd"][0]), -r)
        M = sys.M_FF(st)
        Z = sys.mass_null_space(M)
        singular = Z.shape[1] > 0
        m = self.cons.m
        if m:
            # accelerations compatible with the constraints: A qdd = -A' qd (0 at rest)
            _, A = self.cons.evaluate(st)
            T = np.block([[M, A.T], [A, np.zeros((m, m))]])
            rhs = np.concatenate([-r - A.T @ self.lam, np.zeros(m)])
            if singular:
                # scaled so that the cut-off does not depend on units
                d = np.concatenate([np.sqrt(np.maximum(np.abs(np.diag(M)), 1e-300)),
                                    np.ones(m)])
                y = sla.lstsq(T / np.outer(d, d), rhs / d, cond=1e-12)[0]
                return (y / d)[:sys.ns]
            return sla.solve(T, rhs)[:sys.ns]
        if singular:
            Y = sla.null_space(Z.T)            # the strains that move mass
            return Y @ sla.solve(Y.T @ M @ Y, -(Y.T @ r), assume_a="sym")
        return sla.solve(M, -r, assume_a="sym")

    def step(self, dt: float):
        """Advance the simulated time by ``dt`` [s].  Retries failing steps
        in substeps; raises SolverError (state unchanged) if all fail.
        Pending inputs (:meth:`set_inputs`) take effect at its start."""
        dt = float(dt)
        if not dt > 0 or not np.isfinite(dt):
            raise ValueError(f"dt must be a positive finite number, got {dt}")
        self._apply_inputs()
        t0 = _time.perf_counter()
        # _step rebinds (never mutates) the state arrays: references suffice
        saved = {k: getattr(self, k) for k in self._STATE}
        last = None
        for n_sub in (1, 2, 4, 8, 16):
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
                for k, val in saved.items():
                    setattr(self, k, val)
                # the compiled loop's buffers may have been written since
                # (they alternate between two sets): evaluate afresh
                self._st = None
                self._balance_cache = None
                self._lu = None
        self.stats["failures"] += 1
        raise SolverError(f"transient step at t = {self.t:.6g} s (dt = {dt:g} s) failed "
                          f"even in 16 substeps: {last}", t=self.t, **(last.info if last else {}))

    def _tangent(self, q, h, bp, gp):
        """LU of the iteration matrix at q: beta' M_FF + gamma' C + K -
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
        return _factor(S, symmetric)

    def _tangent_aero(self, q, v, qdd, mu, h, bp, gp, cmu):
        """Factors of the coupled iteration matrix of an aero model at the
        iterate (module docstring), with the body-motion blocks; the inflow
        states are eliminated strip by strip (_CondensedInflow)."""
        sys = self.sys
        aero = self.aero
        t1 = self.t + h
        st = sys.kin.evaluate(q.reshape(-1, 4), order=2, direction=v.reshape(-1, 4))
        Hd = st.forward(v)
        acc = st.forward(qdd) + st.accel_quadratic(Hdot=Hd)
        _, dR, _ = sys.external_force(st, self.loads, t1, tangent=True)
        vg, vgd = self._gust(t1, st.H)
        blk = aero.linear_blocks(st, mu, Hd[aero.nodes], acc[aero.nodes], inputs=False,
                                 delta=self._flaps(t1), v_gust=vg, vdot_gust=vgd,
                                 body=self._air(t1))
        S = bp * (sys.M_FF(st) + blk["M_A"]) + gp * (sys.C - blk["C_A"]) + sys.K - dR - blk["K_A"]
        body = self.body_state(t1)
        if body is not None:
            # as in _tangent, at the iterate's rate
            S = S + body_tangent(sys, st, body, Hd)
            if body.rotating:
                S = S + gp * gyroscopic(sys, st, body)
        nm = blk["A_mu"].shape[0]
        W = blk["W_eps"] + gp * blk["W_epsd"]
        D = np.eye(nm) / cmu - blk["A_mu"]
        return _CondensedInflow.factor(S, blk["G_mu"], W, D, aero.N)

    def _step(self, h):
        am, af, gamma, beta = self.am, self.af, self.gamma, self.beta
        ns, m = self.sys.ns, self.cons.m
        aero = self.aero
        t1 = self.t + h
        # predictor: acceleration extrapolated linearly from the last two
        # steps of the same size (constant acceleration after a change)
        extrapolate = self._qdd_prev is not None and _same_step(self._h_prev, h)
        q, v, qdd = np.empty(ns), np.empty(ns), np.empty(ns)
        _eom.predict_kernel(self.q, self.v, self.a, self.qdd,
                            self._qdd_prev if extrapolate else self.qdd, extrapolate, h,
                            am, af, gamma, beta, q, v, qdd)
        lam = self.lam.copy()
        bp = (1 - am) / (beta * h * h * (1 - af))
        gp = gamma / (beta * h)
        if aero is not None:
            # inflow states: constant-rate predictor, first-order alpha form
            ss = aero.state_strips
            mud = self.mud.copy()
            b1 = np.empty(mud.size)
            _eom.alpha_rate_kernel(af, am, self.mud.ravel(), self.bmu.ravel(), mud.ravel(), b1)
            mu = self.mu + h * ((1 - gamma) * self.bmu + gamma * b1.reshape(mud.shape))
            cmu = h * gamma * (1 - af) / (1 - am)
            # inflow residual floor: a wing at rest at zero incidence
            vb = aero.speed / aero.b.min()
            smu_floor = 1e-12 * vb * aero.speed
        else:
            mu = None
        if self._lu is not None and not _same_step(self._lu_h, h):
            self._lu = None
        # a-posteriori acceptance (below) only where the residual is the
        # whole story: unconstrained structural models, which take the
        # compiled loop (the same iteration; this one with _COMPILED_LOOP
        # off, as the test comparing the two does)
        shortcut = not m and aero is None
        if shortcut and self._COMPILED_LOOP:
            it, rel, st, bufs, q, v, qdd = self._iterate_compiled(q, v, qdd, h, bp, gp)
            self._accept(h, it, rel, st, q, v, qdd, lam, bufs)
            return it
        fresh = False
        rel_prev = np.inf
        accepted = False
        for it in range(1, self.max_iter + 1):
            st, r, scale = self._residual(q, v, qdd, t1, mu)
            if m:
                Phi, A = self.cons.evaluate(st)
                r = np.concatenate([r + A.T @ lam, bp * Phi])
            if aero is not None:
                rmu = (mud - self._mud_model)[ss].ravel()
                smu = max(float(np.abs(self._mud_model[ss]).max(initial=0.0)),
                          float(np.abs(mud[ss]).max(initial=0.0)),
                          vb * float(np.abs(mu[ss]).max(initial=0.0)), smu_floor)
                r = np.concatenate([r, rmu])
            if not np.all(np.isfinite(r)):
                raise SolverError("non-finite residual", iterations=it)
            rel = float(np.abs(r[:ns]).max() / scale)
            if aero is not None and rmu.size:
                rel = max(rel, float(np.abs(rmu).max() / smu))
            cviol = float(np.abs(r[ns:]).max() / bp / self.cons.span) if m else 0.0
            if rel < self.tol and cviol < 1e-10:
                accepted = True
                bufs = self._last_bufs
                break
            # modified Newton: keep the factorization while it contracts fast
            rate = rel / rel_prev
            if self._lu is None or (rate > 0.25 and not fresh):
                self._lu = (self._tangent(q, h, bp, gp) if aero is None else
                            self._tangent_aero(q, v, qdd, mu, h, bp, gp, cmu))
                self._lu_h = h
                self.stats["factorizations"] += 1
                fresh = True
            rel_prev = rel
            d = _solve(self._lu, r)
            np.negative(d, out=d)
            dq = d[:ns]
            q = q + dq
            v = v + gp * dq
            qdd = qdd + bp * dq
            if m:
                lam = lam + bp * d[ns:]
            if aero is not None and ss.size:
                dmu = d[ns:].reshape(len(ss), -1)
                mu = mu.copy()
                mud = mud.copy()
                mu[ss] += dmu
                mud[ss] += dmu / cmu
            # Accept without another residual evaluation when the iteration
            # contracts fast: the residual after this correction is then
            # about rate * rel (linear convergence of modified Newton),
            # below the tolerance.  (Or when at the round-off floor.)
            if shortcut and it > 1:
                dmax = np.abs(dq).max()
                qmax = max(np.abs(q).max(), 1e-300)
                if (rate < 0.1 and rate * rel < 0.5 * self.tol) or dmax <= 1e-14 * qmax:
                    st = None
                    accepted = True
                    break
        if not accepted:
            self._not_converged(rel)
        if st is None:
            bufs = None
        if aero is not None:
            bmu = np.empty(mud.size)
            _eom.alpha_rate_kernel(self.af, self.am, self.mud.ravel(), self.bmu.ravel(),
                                   mud.ravel(), bmu)
            self.bmu = bmu.reshape(mud.shape)
            self.mu, self.mud = mu, mud
        self._accept(h, it, rel, st, q, v, qdd, lam, bufs)
        return it

    def _not_converged(self, rel):
        raise SolverError(f"Newton did not converge in {self.max_iter} iterations "
                          f"(relative residual {rel:.3g})", iterations=self.max_iter,
                          residual=rel)

    def _accept(self, h, it, rel, st, q, v, qdd, lam, bufs):
        """The converged iterate becomes the state at t + h (st: its
        kinematics and bufs the residual's buffers there, or None when
        accepted without a residual there)."""
        a = np.empty_like(qdd)
        _eom.alpha_rate_kernel(self.af, self.am, self.qdd, self.a, qdd, a)
        self.a = a
        self._qdd_prev, self._h_prev = self.qdd, h
        self.t, self.q, self.v, self.qdd, self.lam = self.t + h, q, v, qdd, lam
        self._st = st
        self._balance_cache = None if bufs is None else (self._balance_key(), bufs)
        self.stats["residual"] = rel

    def _iterate_compiled(self, q, v, qdd, h, bp, gp):
        """The Newton loop of _step for an unconstrained structural model
        in compiled code (_eom_kernels.newton_kernel: the same iteration,
        tangent refresh and acceptance rules); the iteration matrix is
        refactored here in Python when the kernel asks.  Returns (it, rel,
        st or None, q, v, qdd)."""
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
        while True:
            has_lu = self._lu is not None
            status = _eom.newton_kernel(*eom.newton_topo, *terms, *eom.mass, q, v, qdd,
                                        *(self._lu if has_lu else _NO_LU), has_lu, bp, gp,
                                        self.tol, self.max_iter, info, resume, *bufs, d)
            if status != _eom.NEED_TANGENT:
                break
            self._lu = self._tangent(q, h, bp, gp)
            self._lu_h = h
            self.stats["factorizations"] += 1
            resume = True
        it, rel = int(info[0]), float(info[1])
        if status == _eom.NON_FINITE:
            raise SolverError("non-finite residual", iterations=it)
        if status == _eom.NOT_CONVERGED:
            self._not_converged(rel)
        if status == _eom.ACCEPTED:
            return it, rel, eom.state(q, v, bufs), bufs, q, v, qdd
        return it, rel, None, None, q, v, qdd
