"""The inputs of the time stepper: one API, one home per input.

Everything from outside that drives a
:class:`~strainbeam_ros.beam.transient.Transient` reaches it through
:meth:`StepperInputs.set_inputs`; the inputs given there are *pending* and
take effect at the start of the next :meth:`~Transient.step` (also of
``solve_static`` and ``reset``), so that the readings of the current state
stay those of the inputs it was computed with, and each input reaches the
step once (no per-tick rewriting).  The homes (read by the step):

==============  =============================================  ===========================
input           home                                           unset (``None``) means
==============  =============================================  ===========================
``loads``       ``Transient.loads`` (LoadSet)                  no loads
``body_motion`` ``Transient.body_motion`` (BodyMotion)         gravity only, B at rest
``air``         ``Transient.aero.air`` (AirData: freestream,   the model file's air (or
                density)                                       the constructor's ``speed``)
``gust``        ``Transient.gust`` (field ``(t, p) ->          the load set's gusts
                (v, v')`` or a uniform (3,) m/s vector)
``flaps``       ``Transient.aero.delta`` (held deflections,    zero held deflection
                (n_flaps,) rad)
``thrust``      ``Transient.free.thrust`` (N per thruster of   no thrust
                the model's ``body``; free-flight models)
``wind``        ``Transient.wind`` ((3,) m/s, world: steady    no wind
                wind; prescribed motion: B's axes)
==============  =============================================  ===========================

In free flight (docs/theory/flight-dynamics.md Sec. 3) the strips see the
wind (rotated into B by the attitude) minus B's own velocity from the body
state, the freestream of the file only setting the initial velocity; a
gust field with ``frame = "world"`` (aero/gust.py
:class:`~strainbeam_ros.aero.gust.WorldOneMinusCosine`) is evaluated at the
strips' world positions (prescribed motion: the air frame, B at t = 0
moving at minus the freestream) and rotated into B; a uniform gust vector
is a world vector in free flight.

A load set with a ``body_motion`` (a load file's prescribed motion) sets
the body motion too: the last one given is the one the step uses (there is
no precedence flag between the two).  The flap deflection the strips see
is the held one plus the load set's schedules
(:meth:`AeroModel.flap_deflection`), the body rotation they see the body
motion's (:meth:`AeroModel.air_motion`): one function each, shared with
the static solver and the linearization.

The air loads evaluated from these inputs (``air_loads``,
``lift_distribution``) live here as well, so that no caller re-implements
the stepper's air evaluation.  The aerodynamic model is the one
``BeamSystem`` holds (built by the model's aero spec): this module never
imports the aerodynamics package (strainbeam_ros/aero/__init__.py).
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from .body_motion import BodyMotion
from .loads import LoadSet

#: "not given" in set_inputs (None is a value: "unset")
KEEP = object()

_NAMES = ("loads", "body_motion", "air", "gust", "flaps", "thrust", "wind")


def _cross_rows(w, p):
    """w x p[k] for every row of p (n, 3): np.cross's component formulas
    (its axis handling costs ten times the arithmetic at this size)."""
    out = np.empty(p.shape)
    w0, w1, w2 = w
    out[:, 0] = w1 * p[:, 2] - w2 * p[:, 1]
    out[:, 1] = w2 * p[:, 0] - w0 * p[:, 2]
    out[:, 2] = w0 * p[:, 1] - w1 * p[:, 0]
    return out


class UniformGust:
    """A gust velocity ``velocity`` (3,) [m/s, B] at every strip, constant
    in time (zero rate): what a measured gust input is between samples.
    Callable as a gust field ``(t, p) -> (v_gust, vdot_gust)`` (n, 3)."""

    def __init__(self, velocity):
        v = np.array(velocity, float).reshape(-1)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f"gust velocity must be 3 finite numbers [m/s], got {velocity!r}")
        self.velocity = v

    def __call__(self, t, p):
        n = len(p)
        return np.broadcast_to(self.velocity, (n, 3)).copy(), np.zeros((n, 3))


def as_gust_field(gust):
    """None, a gust field ``(t, p) -> (v, v')`` or a (3,) vector [m/s]
    (a :class:`UniformGust`)."""
    if gust is None or callable(gust):
        return gust
    return UniformGust(gust)


class StepperInputs:
    """The input half of :class:`~strainbeam_ros.beam.transient.Transient`
    (a mixin: it uses ``self.sys``, ``self.aero``, ``self.t``, ``self.q``,
    ``self.v``, ``self.mu``; :meth:`holding` clears ``self._balance_cache``).
    See the module docstring."""

    def _init_inputs(self, loads, gust):
        self._pending = {}
        self._loads = LoadSet()
        self._body_motion = None
        self._gust_field = None
        self._wind = np.zeros(3)
        #: the air of "air=None" (the file's, scaled to the constructor's speed)
        self._air0 = self.aero.air if self.aero is not None else None
        self._apply({"loads": LoadSet() if loads is None else loads,
                     "gust": as_gust_field(gust)})

    # ------------------------------------------------------------ the API
    def set_inputs(self, *, loads=KEEP, body_motion=KEEP, air=KEEP, gust=KEEP, flaps=KEEP,
                   thrust=KEEP, wind=KEEP):
        """Inputs for the next step (module docstring: homes and what None
        means); arguments not given keep their current value.

        loads: LoadSet (point and distributed loads, gust and flap
        schedules; its ``body_motion``, if any, sets the body motion);
        body_motion: :class:`~strainbeam_ros.beam.body_motion.BodyMotion`
        (B components; read at the simulated time); air:
        :class:`~strainbeam_ros.aero.strips.AirData` (freestream [m/s, B],
        density [kg/m^3]); gust: a field ``(t, p) -> (v_gust, vdot_gust)``
        (p (n, 3) strip positions [m, B]; results (n, 3) [m/s, m/s^2] in B)
        or a uniform gust velocity (3,) [m/s, B], replacing the load set's
        gusts; flaps: held deflections [rad], an (n_flaps,) array in the
        order of ``aero.flap_names`` or a mapping name -> rad (added to
        the load set's schedules).  Air, gust and flaps need a model with
        ``aero``.  thrust: a mapping thruster name -> thrust [N] along the
        thruster's direction (model ``body.thrusters``; names not given get
        0; a free-flight model).  wind: (3,) [m/s] steady wind, world frame
        (prescribed motion: B axes, added to the freestream; a model with
        ``aero``).  Bad values raise ValueError/TypeError here, not at the
        step.  Returns self."""
        given = dict(loads=loads, body_motion=body_motion, air=air, gust=gust, flaps=flaps,
                     thrust=thrust, wind=wind)
        new = {k: v for k, v in given.items() if v is not KEEP}
        self._check_inputs(new)
        self._pending.update(new)
        return self

    def apply_inputs_now(self, **inputs):
        """The inputs of :meth:`set_inputs` (same keywords, units and
        checks) in effect at once, the current state included: for
        evaluations at the current state under perturbed inputs (the
        input columns of aero/flight_modes.py).  Pending inputs stay
        pending.  Returns self."""
        unknown = set(inputs) - set(_NAMES)
        if unknown:
            raise TypeError(f"unknown inputs {sorted(unknown)} (inputs: {', '.join(_NAMES)})")
        self._check_inputs(inputs)
        self._apply(inputs)
        self._balance_cache = None
        return self

    @property
    def pending_inputs(self) -> tuple:
        """Names of the inputs given to :meth:`set_inputs` and not yet
        applied (they take effect at the next step)."""
        return tuple(k for k in _NAMES if k in self._pending)

    @contextmanager
    def holding(self, *, body_motion=KEEP):
        """Inputs in effect at once for a ``with`` block only, for
        evaluations at the current state under other inputs (the added mass
        of beam/coupling.py); the homes get their values back on leaving,
        pending inputs stay pending.  body_motion: as in :meth:`set_inputs`
        (B components, read at the simulated time)."""
        new = {} if body_motion is KEEP else {"body_motion": body_motion}
        self._check_inputs(new)
        saved = self._body_motion
        self._apply(new)
        try:
            yield self
        finally:
            self._body_motion = saved
            # a balance() evaluation under the held motion is not the state's
            self._balance_cache = None

    def _check_inputs(self, new):
        aero = self.aero
        for name in ("air", "gust", "flaps", "wind"):
            if new.get(name) is not None and aero is None:
                raise ValueError(f"input '{name}' needs a model with 'aero'")
        if new.get("loads") is not None and not isinstance(new["loads"], LoadSet):
            raise TypeError(f"loads must be a LoadSet, got {type(new['loads']).__name__}")
        bm = new.get("body_motion")
        if bm is not None and not hasattr(bm, "state"):
            raise TypeError(f"body_motion must be a BodyMotion, got {type(bm).__name__}")
        air = new.get("air")
        if air is not None and not (hasattr(air, "velocity") and hasattr(air, "density")):
            raise TypeError(f"air must be an AirData, got {type(air).__name__}")
        if new.get("gust") is not None:
            new["gust"] = as_gust_field(new["gust"])
        if new.get("flaps") is not None:
            new["flaps"] = aero.flap_vector(new["flaps"])
        if new.get("wind") is not None:
            w = np.array(new["wind"], float).reshape(-1)
            if w.shape != (3,) or not np.all(np.isfinite(w)):
                raise ValueError(f"wind must be 3 finite numbers [m/s], got {new['wind']!r}")
            new["wind"] = w
        free = getattr(self, "free", None)
        if new.get("body_motion") is not None and free is not None:
            raise ValueError("a free-flight model's body motion is solved, not prescribed: "
                             "body_motion is not an input")
        if new.get("thrust") is not None:
            if free is None:
                raise ValueError("input 'thrust' needs a model with 'free_flight'")
            th = new["thrust"]
            if not hasattr(th, "items"):
                raise TypeError(f"thrust must be a mapping thruster name -> N, got "
                                f"{type(th).__name__}")
            vec = np.zeros(len(free.thruster_names))
            for name, val in th.items():
                if name not in free.thruster_names:
                    raise ValueError(f"unknown thruster '{name}' (thrusters: "
                                     f"{', '.join(free.thruster_names) or 'none'})")
                x = float(val)
                if not np.isfinite(x):
                    raise ValueError(f"thrust of '{name}' must be finite, got {val!r}")
                vec[free.thruster_names.index(name)] = x
            new["thrust"] = vec

    def _apply_inputs(self):
        """The pending inputs into their homes (start of a step)."""
        if self._pending:
            pending, self._pending = self._pending, {}
            self._apply(pending)

    def _apply(self, new):
        if "loads" in new:
            self._loads = new["loads"] if new["loads"] is not None else LoadSet()
            if self._loads.body_motion is not None:
                self._body_motion = self._loads.body_motion
        if "body_motion" in new:
            self._body_motion = new["body_motion"]
        if "thrust" in new and getattr(self, "free", None) is not None:
            th = new["thrust"]
            self.free.thrust = np.zeros(len(self.free.thruster_names)) if th is None else th
        aero = self.aero
        if aero is None:
            return
        if "air" in new:
            aero.air = self._air0 if new["air"] is None else new["air"]
        if "gust" in new:
            self._gust_field = new["gust"]
        if "flaps" in new:
            aero.delta = (np.zeros(len(aero.flap_names)) if new["flaps"] is None
                          else new["flaps"])
        if "wind" in new:
            self._wind = np.zeros(3) if new["wind"] is None else new["wind"]

    # ------------------------------------------------------------ the homes
    @property
    def loads(self) -> LoadSet:
        """The load set the step uses (set with :meth:`set_inputs`)."""
        return self._loads

    @property
    def body_motion(self):
        """The prescribed body-frame motion the step uses (BodyMotion or
        None), read at the simulated time."""
        return self._body_motion

    @property
    def gust(self):
        """The gust field the step uses instead of the load set's (or None)."""
        return self._gust_field

    def set_body_motion(self, angular_velocity, angular_acceleration=(0.0, 0.0, 0.0),
                        linear_acceleration=(0.0, 0.0, 0.0), specific_force=False):
        """Hold a constant body motion (B components: rad/s, rad/s^2,
        m/s^2) from now on, the current state included (unlike
        :meth:`set_inputs`, which waits for the next step: a set-up call
        before the first step or an evaluation); ``specific_force``: the
        third vector is an IMU's specific force and the model's gravity is
        not applied (see :class:`~strainbeam_ros.beam.body_motion.BodyMotion`)."""
        self._apply({"body_motion": BodyMotion(angular_velocity, angular_acceleration,
                                               linear_acceleration,
                                               specific_force=specific_force)})
        return self

    def body_state(self, t):
        """The BodyState at time t [s], or None without body motion."""
        bm = self._body_motion
        if bm is None:
            return None
        bs = bm.state(t, self.sys.g)
        return None if bs.is_zero else bs

    def _thrust_schedules(self, t):
        """The load set's thrust schedules at t (n_thrusters,) [N], or None
        without any (free flight: added to the held thrust input)."""
        sched = getattr(self._loads, "thrust", None)
        if not sched:
            return None
        names = self.free.thruster_names
        out = np.zeros(len(names))
        for th in sched:
            out[names.index(th.name)] += th.force * th.signal(t)
        return out

    @property
    def wind(self) -> np.ndarray:
        """The steady wind the step uses (3,) [m/s, world] (a copy)."""
        return self._wind.copy()

    # ------------------------------------------------------------ air loads
    def _free_body(self):
        """(beta, betad, zeta) of the free-flight body state the strips see
        (the Newton iterate's), or None in prescribed motion."""
        if getattr(self, "free", None) is None:
            return None
        b = getattr(self, "_ff_beta", None)
        if b is None:
            s = self.state.flight
            b = (s.beta, s.betad, s.zeta)
        return b

    def _load_gusts_in_world(self):
        """Free flight: the load set's gusts frozen in the air, placed once
        (per load set) from the body state when first needed
        (docs/theory/flight-dynamics.md Sec. 4)."""
        key = id(self._loads)
        cache = getattr(self, "_world_gusts", None)
        if cache is None or cache[0] != key:
            from .free_flight import quat_to_matrix
            anchor = getattr(self, "_gust_anchor", None)     # the last reset's body state
            s, t = anchor if anchor is not None else (self.state.flight, self.state.t)
            R = quat_to_matrix(s.zeta)
            f = self.aero.world_gust_field(self._loads, s.p - self._wind * t, R,
                                           R @ s.beta[:3] - self._wind, t)
            self._world_gusts = cache = (key, f)
        return cache[1]

    def _air(self, t):
        """The air-relative body motion the strips see at t: in prescribed
        motion :meth:`AeroModel.air_motion` of the structural body motion
        (a wind adds to the freestream); in free flight the body state's
        velocities and the wind in B (docs/theory/flight-dynamics.md Sec. 3)."""
        fb = self._free_body()
        if fb is not None:
            beta, betad, zeta = fb
            W = self.free.rotation(zeta).T @ self._wind
            return self.aero.flight_air(beta[:3], beta[3:], betad[:3], betad[3:], W)
        body = self.aero.air_motion(self.body_state(t))
        if np.any(self._wind):
            import dataclasses
            body = dataclasses.replace(body, freestream=self.aero.V_inf + self._wind)
        return body

    def _gust(self, t, H):
        """Gust velocity and rate (n, 3) at the strips [m/s, m/s^2, B]: the
        gust input if given, else the gusts of the current loads (convected
        at the current freestream), else none.  World-frame fields
        (``frame == "world"``) at the strips' world positions (module
        docstring)."""
        field = self._gust_field
        fb = self._free_body()
        if field is None:
            field = (self.aero.gust_field(self._loads) if fb is None
                     else self._load_gusts_in_world())
            if field is None:
                return None, None
        p = H[self.aero.nodes, 0]
        world = getattr(field, "frame", "body") == "world"
        if not world and not (fb is not None and isinstance(field, UniformGust)):
            return field(t, p)
        if fb is None:
            # prescribed: the air frame, B at t = 0 moving at -V_inf
            V = self.aero.V_inf + self._wind
            return field(t, p - V * t, np.broadcast_to(-V, p.shape))
        beta, _, zeta = fb
        R = self.free.rotation(zeta)
        if isinstance(field, UniformGust):
            vg, vgd = field(t, p)
        else:
            s = self.state
            # B's origin at t: the step's start plus R v (t - t_n) (second order)
            p0 = s.flight.p + (t - s.t) * (R @ beta[:3])
            u = (_cross_rows(beta[3:], p) + beta[:3]) @ R.T - self._wind
            vg, vgd = field(t, p0 + p @ R.T - self._wind * t, u)    # air frame
        return vg @ R, vgd @ R

    def _flaps(self, t):
        """Flap deflections [rad] at t: held plus scheduled."""
        return self.aero.flap_deflection(self._loads, t)

    def _strip_eval(self, st, Hd, acc, mu, t):
        """Strip loads (n, 4, 3) and mu' (n, N) at a state from the current
        inputs (``acc`` None: no apparent mass)."""
        aero = self.aero
        vg, vgd = self._gust(t, st.H)
        nd = aero.nodes
        return aero.strip_loads(st.H[nd], Hd[nd], None if acc is None else acc[nd], mu,
                                delta=self._flaps(t), v_gust=vg, vdot_gust=vgd,
                                body=self._air(t))

    def _aero_eval(self, st, q, v, qdd, mu, t, Hd=None, acc=None):
        """Air loads on all nodes (N, 4, 3) and mu' (n, N) at a state
        (``acc``: the node accelerations relative to B; the body-motion
        part is the strips' own business)."""
        if Hd is None:
            st = self.sys.kin.evaluate(q.reshape(-1, 4), order=1, direction=v.reshape(-1, 4))
            Hd = st.forward(v)
            acc = st.forward(qdd) + st.accel_quadratic(Hdot=Hd)
        fs, mud = self._strip_eval(st, Hd, acc, mu, t)
        return self.aero.full_loads(fs, self.sys.N), mud

    def air_loads(self):
        """Air loads on all nodes (N, 4, 3) [N, N m; loads conjugate to H,
        body frame] at the current state, or None without aero."""
        if self.aero is None:
            return None
        return self._aero_eval(None, self.q, self.v, self.qdd, self.mu, self.t)[0]

    def lift_distribution(self):
        """(positions (n, 3) [m], air force per unit span (n, 3) [N/m]) of
        every strip at the current state, body frame: the step's air
        evaluation (its inflow states, flaps, gust, body rotation and the
        strips' elastic velocity) without the apparent-mass term of the
        strips' acceleration (the markers show the circulatory and steady
        loads); None without aero or when not finite (a failed step)."""
        aero = self.aero
        if aero is None:
            return None
        st = self.sys.kin.evaluate(self.q.reshape(-1, 4), order=1,
                                   direction=self.v.reshape(-1, 4))
        Hd = st.forward(self.v)
        fs, _ = self._strip_eval(st, Hd, None, self.mu, self.t)
        pos = st.H[aero.nodes, 0].copy()
        lift = fs[:, 0] / aero.width[:, None]
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(lift))):
            return None
        return pos, lift
