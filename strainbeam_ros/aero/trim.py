"""Trim of the flexible aircraft: steady level, climbing or turning flight
(docs/theory/flight-dynamics.md Secs. 1-2; issue 17).

Unknowns: the strains eps, the angle of attack alpha [rad], the named
controls (flap inputs) [rad] and thruster forces [N].  Given: the airspeed
V [m/s], the climb angle gamma [rad] (flight path above the horizon) and
the bank angle phi [rad] (right wing down > 0; a coordinated turn at the
rate ``Omega = |g| tan(phi) / (V cos(gamma))``, no sideslip).

Equations (Sec. 1): the static aeroelastic equilibrium of the members
clamped at B in B's steady motion (beam/static.py with the steady body
rotation and acceleration of the turn, gravity rotated into B, the air of
the flight condition), and the six force and moment balances of the whole
aircraft about B's origin (the members' root wrenches, the rigid part's
weight and inertia, the thrust).  Solved as a reduced Newton iteration
(Sec. 2): for each trial (alpha, controls, thrust) the structure is
equilibrated exactly (warm started Newton, beam/static.py), so the outer
unknowns see the implicit function ``eps(alpha, controls, thrust)``; the
outer step is Gauss-Newton (least squares) on the six balances with a
finite-difference Jacobian: exact Newton when there are as many unknowns
as independent balances (level flight: alpha, elevator, thrust against
F_x, F_z, M_y; the lateral balances vanish identically by symmetry), the
least-squares trim otherwise (``residual`` reports what is left).

Frames: B the model's body frame; the world frame of the model's
``free_flight`` block (ENU with B = FLU, or NED with B = FRD; ENU without
the block), heading along world x.  ``pitch`` is the nose-up attitude
angle [rad], ``alpha`` the nose-up angle of B's x axis above the velocity.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..beam.body_motion import BodyMotion
from ..beam.free_flight import FlightState, quat_from_euler, quat_to_matrix
from ..beam.loads import LoadSet
from ..beam.newton import POLICY
from ..beam.static import solve_static
from ..beam.system import BeamSystem
from ..errors import SolverError
from .strips import AirData

#: relative finite-difference step of the outer Jacobian (of the scale of each unknown)
FD_STEP = 1e-6
#: outer (balance) tolerance: |residual| / (total weight, weight x span)
TRIM_TOL = 1e-9


@dataclass
class TrimResult:
    """A trimmed flight condition (module docstring for the frames).

    speed [m/s], climb_angle, bank, pitch, alpha, sideslip [rad]; controls {name:
    rad}; thrust {name: N}; eps (n_e, 4) strains; H (N, 4, 3) the deformed
    shape [m, B]; root_wrench {member: {force, moment}} [N, N m, B, about
    the member root]; residual {force (3,) [N], moment (3,) [N m], relative,
    structure} (the balances left and the relative static residual);
    flight: the body's :class:`~strainbeam_ros.beam.free_flight.FlightState`
    (position: the file's ``free_flight.initial.position``, else 0; the
    attitude; velocity relative to the world and angular velocity in B);
    world 'ENU' | 'NED'; converged; iterations (outer)."""

    speed: float
    climb_angle: float
    bank: float
    pitch: float
    alpha: float
    sideslip: float
    controls: dict
    thrust: dict
    eps: np.ndarray
    H: np.ndarray
    root_wrench: dict
    residual: dict
    flight: FlightState
    world: str = "ENU"
    converged: bool = True
    iterations: int = 0
    turn_rate: float = 0.0
    load_factor: float = 1.0
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary (the CLI's ``--json``; SI units, rad)."""
        f = self.flight
        return {
            "speed": self.speed, "climb_angle": self.climb_angle, "bank": self.bank,
            "pitch": self.pitch, "alpha": self.alpha, "sideslip": self.sideslip,
            "controls": dict(self.controls),
            "thrust": dict(self.thrust), "turn_rate": self.turn_rate,
            "load_factor": self.load_factor, "converged": self.converged,
            "iterations": self.iterations, "world": self.world,
            "flight": {"position": f.position.tolist(), "quaternion": f.quaternion.tolist(),
                       "velocity": f.velocity.tolist(),
                       "angular_velocity": f.angular_velocity.tolist()},
            "root_wrench": {m: {"force": np.asarray(w["force"]).tolist(),
                                "moment": np.asarray(w["moment"]).tolist()}
                            for m, w in self.root_wrench.items()},
            "residual": {k: (np.asarray(v).tolist() if np.ndim(v) else float(v))
                         for k, v in self.residual.items()},
            **self.extra,
        }

    def save(self, path):
        """Write the state file (docs/file-formats.md "Trim state file"):
        JSON (so also YAML), ``strainbeam_trim_state: 1`` plus
        :meth:`to_dict` and the strains ``eps`` (n_e x 4).  Returns path."""
        d = {"strainbeam_trim_state": 1, **self.to_dict(), "eps": self.eps.tolist()}
        with open(path, "w") as fh:
            json.dump(d, fh, indent=1)
            fh.write("\n")
        return path

    def apply(self, sim):
        """Start a :class:`~strainbeam_ros.beam.transient.Transient` ``sim``
        from this trim: its strains, held controls and thrust, and (free
        flight) the body state.  Returns sim."""
        return _apply(self, sim)


@dataclass
class TrimState:
    """A state file read back (:func:`load_state`): the fields of
    :class:`TrimResult` needed to start from it (eps (n_e, 4), controls,
    thrust, flight, speed [m/s], pitch, alpha, climb_angle, bank, sideslip
    [rad], world) and ``data`` the whole file; linearizing about it
    (aero/flight_modes.py) needs ``bank`` and ``flight``."""

    eps: np.ndarray
    controls: dict
    thrust: dict
    flight: FlightState
    speed: float
    pitch: float
    alpha: float
    world: str = "ENU"
    data: dict = field(default_factory=dict)
    climb_angle: float = 0.0
    bank: float = 0.0
    sideslip: float = 0.0

    def apply(self, sim):
        """As :meth:`TrimResult.apply`."""
        return _apply(self, sim)


def load_state(path) -> TrimState:
    """Read a trim state file written by :meth:`TrimResult.save`.  ValueError
    naming the file and key when it is not one."""
    with open(path) as fh:
        try:
            d = json.load(fh)
        except ValueError as exc:
            raise ValueError(f"{path}: not a strainbeam trim state file ({exc})") from None
    if not isinstance(d, dict) or d.get("strainbeam_trim_state") != 1:
        raise ValueError(f"{path}: not a strainbeam trim state file (key "
                         f"'strainbeam_trim_state: 1' missing)")
    for k in ("eps", "controls", "thrust", "flight", "speed", "pitch", "alpha"):
        if k not in d:
            raise ValueError(f"{path}: missing key '{k}'")
    fl = d["flight"]
    flight = FlightState(np.asarray(fl["position"], float), np.asarray(fl["quaternion"], float),
                         np.asarray(fl["velocity"], float),
                         np.asarray(fl["angular_velocity"], float))
    # climb_angle, bank, sideslip: every file of TrimResult.save has them;
    # a file without them reads as the level wings-level trim (0 rad)
    return TrimState(np.asarray(d["eps"], float), dict(d["controls"]), dict(d["thrust"]),
                     flight, float(d["speed"]), float(d["pitch"]), float(d["alpha"]),
                     d.get("world", "ENU"), d, climb_angle=float(d.get("climb_angle", 0.0)),
                     bank=float(d.get("bank", 0.0)), sideslip=float(d.get("sideslip", 0.0)))


def _apply(tr, sim):
    eps = np.asarray(tr.eps, float)
    kw = {}
    if tr.controls and sim.aero is not None:
        kw["flaps"] = dict(tr.controls)
    if tr.thrust:
        kw["thrust"] = dict(tr.thrust)
    if kw:
        sim.set_inputs(**kw)
    sim.reset(eps=eps)                  # applies the inputs; the file's body state
    if getattr(sim, "free", None) is not None:
        sim.set_flight(tr.flight)       # then the trimmed one (consistent rates)
    return sim


# ----------------------------------------------------------------------
# the flight condition (Sec. 1)

def _world(model):
    ff = getattr(model, "free_flight", None)
    return "ENU" if ff is None else ff.world


def flight_condition(model, speed, alpha, climb_angle=0.0, bank=0.0, sideslip=0.0):
    """Kinematics of steady flight at airspeed ``speed`` [m/s], angle of
    attack ``alpha``, climb angle, bank and sideslip (air from the right >
    0) [rad] (Sec. 1): returns (R (3, 3)
    B -> world, pitch [rad, nose up], v_B (3,) [m/s], w_B (3,) [rad/s],
    a_B (3,) [m/s^2, inertial acceleration of B's origin], g_B (3,),
    turn rate [rad/s])."""
    g_w = np.asarray(model.gravity, float)
    gn = float(np.linalg.norm(g_w))
    if gn == 0.0:
        raise ValueError("trim needs gravity (model.gravity is zero)")
    up_w = -g_w / gn
    world = _world(model)
    u = 1.0 if world == "ENU" else -1.0      # B's z: up (FLU) or down (FRD)
    V = float(speed)
    cb, sb = np.cos(sideslip), np.sin(sideslip)
    v_B = V * np.array([np.cos(alpha) * cb, -u * sb, -u * np.sin(alpha) * cb])

    def rot(theta):
        return quat_to_matrix(quat_from_euler(bank, -u * theta, 0.0))

    # the nose-up attitude theta at which the path climbs at gamma:
    # (R v_B) . up = V sin(gamma), R = R(phi, theta) (Sec. 1)
    # the path's climb sine is a sin(theta) + b cos(theta) (R linear in
    # both): a, b from theta = pi/2 and 0
    a_ = (rot(np.pi / 2) @ v_B) @ up_w / V
    b_ = (rot(0.0) @ v_B) @ up_w / V
    r = np.hypot(a_, b_)
    s = np.sin(climb_angle) / r
    if abs(s) > 1.0:
        raise ValueError(f"climb angle {climb_angle:g} rad not reachable at alpha {alpha:g}")
    theta = np.arcsin(s) - np.arctan2(b_, a_)
    R = rot(theta)
    Omega = gn * np.tan(bank) / (V * np.cos(climb_angle))
    w_B = R.T @ (-Omega * up_w)               # right bank turns right: clockwise from above
    a_B = np.cross(w_B, v_B)
    g_B = R.T @ g_w
    return R, float(theta), v_B, w_B, a_B, g_B, float(Omega)


# ----------------------------------------------------------------------
# residual of the balances

class _Trim:
    def __init__(self, model, speed, climb_angle, bank, controls, thrusters, wind,
                 lateral=False):
        self.model = model
        self.sys = BeamSystem(model)
        if self.sys.aero is None:
            raise ValueError("trim needs a model with 'aero'")
        self.aero = self.sys.aero
        self.V = float(speed)
        self.gamma = float(climb_angle)
        self.phi = float(bank)
        self.body = getattr(model, "body", None)
        names = list(self.aero.flap_names)
        for c in controls:
            if c not in names:
                raise ValueError(f"unknown control '{c}' (the model's flaps: "
                                 f"{', '.join(names) or 'none'})")
        self.controls = list(controls)
        allth = [t.name for t in (self.body.thrusters if self.body is not None else ())]
        for t in thrusters:
            if t not in allth:
                raise ValueError(f"unknown thruster '{t}' (the model's: "
                                 f"{', '.join(allth) or 'none'})")
        self.thrusters = list(thrusters)
        #: sideslip is an unknown of a turn (the fin's and the wing's yaw-rate
        #: loads need it; Sec. 1) or when asked for
        self.lateral = bool(bank) or bool(lateral)
        self.wind_w = np.zeros(3) if wind is None else np.asarray(wind, float)
        self.rho = self.aero.air.density
        self.eps = self.sys.eps0.copy()
        self.m_total = float(self.sys.Nw[:, 0].sum()) + (self.body.mass if self.body else 0.0)
        H0 = self.sys.kin.evaluate(self.sys.eps0.reshape(-1, 4), order=0).H
        self.span = max(float(np.ptp(H0[:, 0, 1])), float(np.ptp(H0[:, 0, 0])), 1.0)
        self.weight = self.m_total * float(np.linalg.norm(model.gravity))

    def split(self, x):
        """(alpha, sideslip, controls, thrust) of the unknowns x."""
        k = 2 if self.lateral else 1
        nc = len(self.controls)
        return (float(x[0]), float(x[1]) if self.lateral else 0.0,
                dict(zip(self.controls, x[k:k + nc])), dict(zip(self.thrusters, x[k + nc:])))

    def evaluate(self, x, keep=True):
        alpha, beta, ctrl, thr = self.split(x)
        R, theta, v_B, w_B, a_B, g_B, Om = flight_condition(self.model, self.V, alpha,
                                                            self.gamma, self.phi, beta)
        sys = self.sys
        sys.g = g_B.copy()
        sys.f_gravity = sys.Nw[:, :, None] * g_B[None, None, :]
        loads = None
        if np.any(w_B) or np.any(a_B):
            loads = LoadSet(body_motion=BodyMotion(w_B, (0.0, 0.0, 0.0), a_B))
        # v_B is the air-relative velocity (the airspeed's): a steady wind
        # only moves the air (Galilean), B's world velocity is v_B + R^T W
        air = AirData(-v_B, self.rho)
        res = solve_static(self.model, loads, system=sys, eps_start=self.eps, air=air,
                           flaps=ctrl)
        if keep:
            self.eps = res.eps.ravel().copy()
        out = res.outputs
        F = np.zeros(3)
        M = np.zeros(3)
        for i, name in enumerate(out.root_members):
            mem = self.model.members[self.model.member_index[name]]
            p0 = np.asarray(mem.root_position, float)
            F += out.root_force[i]
            M += out.root_moment[i] + np.cross(p0, out.root_force[i])
        b = self.body
        if b is not None and (b.mass or np.any(b.inertia)):
            c = np.asarray(b.cg, float)
            a_c = a_B + np.cross(w_B, np.cross(w_B, c))
            Fb = b.mass * (g_B - a_c)
            F += Fb
            M += np.cross(c, Fb) - np.cross(w_B, np.asarray(b.inertia) @ w_B)
        if b is not None:
            for th in b.thrusters:
                T = thr.get(th.name, 0.0)
                fT = T * np.asarray(th.direction, float)
                F += fT
                M += np.cross(np.asarray(th.position, float), fT)
        r = np.concatenate([F / self.weight, M / (self.weight * self.span)])
        return r, dict(res=res, R=R, theta=theta, v_B=v_B, w_B=w_B, a_B=a_B, g_B=g_B,
                       Omega=Om, F=F, M=M, alpha=alpha, beta=beta, ctrl=ctrl, thr=thr)


def trim(model, speed, climb_angle=0.0, bank=0.0, controls=(), thrusters=None,
         wind=None, sideslip=None, alpha0=0.02, tol=TRIM_TOL, max_iter=30,
         start=None) -> TrimResult:
    """Trim ``model`` (module docstring): airspeed ``speed`` [m/s],
    ``climb_angle``, ``bank`` [rad]; ``controls`` flap names to solve for
    (others held at 0); ``thrusters`` thruster names to solve for (default
    all of ``model.body``'s); ``wind`` (3,) [m/s, world] steady wind (the
    airspeed, climb angle and turn are relative to the air; the flight
    state's velocity is relative to the world, airspeed plus wind);
    ``sideslip``: solve for it (default: in a turn, bank != 0; else zero).
    Raises ValueError for unknown names, SolverError when the structure
    does not converge or no outer step reduces the balances; a
    least-squares trim that stops short of zero balances is returned with
    its ``residual``.  ``start``: a TrimResult of the same model and
    unknowns (e.g. the previous speed of a sweep) whose strains, alpha,
    sideslip, controls and thrust start the iteration (default: the
    undeformed shape at ``alpha0``)."""
    body = getattr(model, "body", None)
    if thrusters is None:
        thrusters = [t.name for t in body.thrusters] if body is not None else []
    P = _Trim(model, speed, climb_angle, bank, tuple(controls), tuple(thrusters), wind,
              bool(sideslip))
    na = (2 if P.lateral else 1) + len(P.controls)     # angles [rad]
    n = na + len(P.thrusters)
    x = np.zeros(n)
    x[0] = alpha0
    if start is not None:
        # continuation: the previous trim's unknowns and shape
        P.eps = np.asarray(start.eps, float).ravel().copy()
        x[0] = start.alpha
        if P.lateral:
            x[1] = start.sideslip
        k0 = 2 if P.lateral else 1
        for i, c in enumerate(P.controls):
            x[k0 + i] = start.controls.get(c, 0.0)
        for i, t in enumerate(P.thrusters):
            x[na + i] = start.thrust.get(t, 0.0)
    scale = np.ones(n)
    scale[na:] = max(P.weight, 1.0)
    r, info = P.evaluate(x)
    it = 0
    converged = bool(np.linalg.norm(r) < tol)
    while not converged and it < max_iter:
        it += 1
        J = np.empty((6, n))
        for k in range(n):
            h = FD_STEP * scale[k]
            xp = x.copy()
            xp[k] += h
            xm = x.copy()
            xm[k] -= h
            J[:, k] = (P.evaluate(xp, keep=False)[0] - P.evaluate(xm, keep=False)[0]) / (2 * h)
        dx = -np.linalg.lstsq(J, r, rcond=None)[0]
        # damped: no step of alpha or a control beyond trim_max_angle_step
        big = np.max(np.abs(dx[:na])) if n else 0.0
        if big > POLICY.trim_max_angle_step:
            dx *= POLICY.trim_max_angle_step / big
        r_old = np.linalg.norm(r)
        lam = 1.0
        while True:
            xn = x + lam * dx
            try:
                rn, infon = P.evaluate(xn)
                ok = np.linalg.norm(rn) < r_old
            except SolverError:          # the structure gave way at this trial: shorter
                ok = False
            if ok:
                break
            lam *= POLICY.trim_backtrack
            if lam < POLICY.trim_min_fraction:
                raise SolverError(f"trim: no step reduces the balances (relative residual "
                                  f"{r_old:.3g} after {it} iterations)", iterations=it,
                                  residual=float(r_old))
        x, r, info = xn, rn, infon
        # a least-squares trim stops when the step no longer changes anything
        moved = float(np.max(np.abs(lam * dx) / scale))
        converged = bool(np.linalg.norm(r) < tol or moved < POLICY.trim_step_floor)
    res = info["res"]
    u = 1.0 if _world(model) == "ENU" else -1.0
    quat = quat_from_euler(bank, -u * info["theta"], 0.0)
    v_world = info["v_B"] + info["R"].T @ P.wind_w
    ff = getattr(model, "free_flight", None)
    pos = np.zeros(3) if ff is None else np.array(ff.position, float)   # the file's start
    flight = FlightState(pos, quat, v_world, info["w_B"], info["a_B"], np.zeros(3))
    gn = float(np.linalg.norm(model.gravity))
    return TrimResult(
        speed=float(speed), climb_angle=float(climb_angle), bank=float(bank),
        pitch=info["theta"], alpha=info["alpha"], sideslip=info["beta"],
        controls={k: float(v) for k, v in info["ctrl"].items()},
        thrust={k: float(v) for k, v in info["thr"].items()},
        eps=res.eps.copy(), H=res.H.copy(), root_wrench=res.outputs.root_wrench(),
        residual={"force": info["F"], "moment": info["M"],
                  "relative": float(np.linalg.norm(r)), "structure": float(res.residual)},
        flight=flight, world=_world(model), converged=converged, iterations=it,
        turn_rate=info["Omega"], load_factor=1.0 / np.cos(bank) if gn else 1.0)
