"""Free flight in ``wing_node`` (``flight_mode: free``): the node is the vehicle.

Plain Python (no rclpy).  :class:`FreeFlightCore` is a mixin of
:class:`~strainbeam_ros.node.sim.WingSim`: B's motion is solved with the
strains by the stepper (a ``Transient`` of a model with a ``free_flight``
block, docs/theory/free-flight.md); the core holds the thrust and wind
inputs, hands them over with ``set_inputs(thrust=..., wind=...)``, reads
the flight state back (``stepper.flight``, a
:class:`~strainbeam_ros.beam.free_flight.FlightState`), holds the last good
state below ground or on a diverged state, and trims / resets.

Frames (REP-103, REP-105)
-------------------------
The model's world is ENU or NED (``free_flight.world``); its body frame B
is the model's body frame (FLU in an ENU world: x forward, y left, z up;
FRD in a NED world).  The node's outputs are always REP-105: the world
frame ``odom`` is ENU (x east, y north, z up) and the body frame
``base_link`` (the ``frame_id`` parameter) FLU.  An ENU model passes
through unchanged; a NED model is converted: world vectors
``(n, e, d) -> (e, n, -d)``, body vectors ``(x, y, z)_FRD -> (x, -y,
-z)_FLU`` and the attitude ``q_ENU_FLU = q_ENU_NED * q_NED_FRD * q_FRD_FLU``
(node/flight.py's FRD conversion).  The ``wind`` and free-flight ``gust``
inputs are world vectors in ``odom`` (ENU) and converted back into the
model's world.  Quaternions on this side are (x, y, z, w) as in
geometry_msgs; the stepper's are (w, x, y, z).

Outputs: :class:`FlightOutput` of the last good state (position and
attitude in ``odom``; velocity, angular velocity and the specific force
of B's origin in ``base_link``), published as ``odom`` and ``imu/body``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Optional

import numpy as np

from ..beam.quaternion import euler_from_matrix, quat_multiply, quat_to_matrix
from .inputs import HeldInputs, Rejected
from .params import StartupError
from .stepper import SOLVER_ERRORS, FreeStepper

#: the reason body_imu, body_accel and air_velocity are refused in free flight
NOT_IN_FREE_FLIGHT = ("flight_mode free: the node is the vehicle (B's motion and the air "
                      "velocity come from the solution, not from a flight stack)")
#: REP-105 world frame of the odom pose
ODOM_FRAME = "odom"
#: q_ENU_NED (x, y, z, w): rotation of pi about (1, 1, 0)/sqrt(2)
_Q_ENU_NED = np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0])
#: q_FRD_FLU (x, y, z, w): rotation of pi about x
_Q_FRD_FLU = np.array([1.0, 0.0, 0.0, 0.0])
_FRD = np.array([1.0, -1.0, -1.0])


# ---------------------------------------------------------------- frames
def world_to_odom(v, world: str) -> np.ndarray:
    """A world vector (3,) of the model's world (``ENU`` | ``NED``) in the
    ENU ``odom`` frame."""
    v = np.asarray(v, float).reshape(3)
    return np.array([v[1], v[0], -v[2]]) if world == "NED" else v.copy()


def odom_to_world(v, world: str) -> np.ndarray:
    """The inverse of :func:`world_to_odom` (the swap is its own inverse)."""
    return world_to_odom(v, world)


def body_to_base_link(v, world: str) -> np.ndarray:
    """A B vector (3,) in ``base_link`` (FLU): unchanged for an ENU model,
    FRD -> FLU ``(x, -y, -z)`` for a NED one."""
    v = np.asarray(v, float).reshape(3)
    return v * _FRD if world == "NED" else v.copy()


def attitude_to_odom(q_wxyz, world: str) -> np.ndarray:
    """The stepper's attitude (w, x, y, z; B -> model world) as the
    ``base_link`` -> ``odom`` quaternion (x, y, z, w), normalised, w >= 0."""
    w, x, y, z = np.asarray(q_wxyz, float).reshape(4)
    q = np.array([x, y, z, w])
    q = q / np.linalg.norm(q)
    if world == "NED":
        q = quat_multiply(quat_multiply(_Q_ENU_NED, q), _Q_FRD_FLU)
    return -q if q[3] < 0 else q


def body_axes_to_odom(q_wxyz, world: str) -> np.ndarray:
    """The stepper's attitude as the rotation of B's OWN axes (FLU in an ENU
    model, FRD in a NED one) into ``odom`` (x, y, z, w): for composing with
    the node frames, which are given in B's axes."""
    w, x, y, z = np.asarray(q_wxyz, float).reshape(4)
    q = np.array([x, y, z, w]) / np.linalg.norm([x, y, z, w])
    return quat_multiply(_Q_ENU_NED, q) if world == "NED" else q


def node_altitudes(position, q_wxyz, H, world: str) -> np.ndarray:
    """World altitudes [m] (up) of B's origin and every node: ``(1 + N,)``;
    ``position`` (3,) [m, model world], ``H`` (N, 4, 3) [m, B]."""
    w, x, y, z = np.asarray(q_wxyz, float)
    R = quat_to_matrix([x, y, z, w])                  # model world = R @ B
    pts = np.vstack([np.zeros(3), np.asarray(H, float)[:, 0]]) @ R.T + position
    return -pts[:, 2] if world == "NED" else pts[:, 2]


@dataclass
class FlightOutput:
    """B's motion of the last good state in REP-105 frames: position (3,)
    [m, odom], orientation (4,) (x, y, z, w; base_link -> odom), velocity
    (3,) [m/s, base_link] of B's origin relative to the world, angular
    velocity (3,) [rad/s, base_link], specific force (3,) [m/s^2,
    base_link] at B's origin (inertial acceleration minus gravity: +9.81
    up in level flight), acceleration (3,) [m/s^2, base_link] (inertial)."""

    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    specific_force: np.ndarray
    acceleration: np.ndarray


def flight_output(fs, world: str, g_world) -> FlightOutput:
    """The :class:`FlightOutput` of a FlightState ``fs`` (model frames) in a
    model world ``world`` with gravity ``g_world`` (3,) [m/s^2, world]."""
    w, x, y, z = np.asarray(fs.quaternion, float)
    R = quat_to_matrix([x, y, z, w])
    a = np.asarray(fs.acceleration, float)
    f = a - R.T @ np.asarray(g_world, float)
    return FlightOutput(world_to_odom(fs.position, world), attitude_to_odom(fs.quaternion, world),
                        body_to_base_link(fs.velocity, world),
                        body_to_base_link(fs.angular_velocity, world),
                        body_to_base_link(f, world), body_to_base_link(a, world))


def _finite_state(fs) -> bool:
    return all(np.all(np.isfinite(np.asarray(v, float)))
               for v in (fs.position, fs.quaternion, fs.velocity, fs.angular_velocity,
                         fs.acceleration, fs.angular_acceleration))


# ---------------------------------------------------------------- message checks
def check_thrust(name: str, value, names, max_force: float) -> float:
    """A ``thrust/<name>`` value [N] checked: a thruster of the model's
    body, finite, ``|T| <= max_force``.  Raises :class:`Rejected`."""
    if name not in names:
        raise Rejected("unknown_target", f"no thruster '{name}'")
    T = float(value)
    if not math.isfinite(T):
        raise Rejected("non_finite", f"NaN or Inf on thrust/{name}")
    if abs(T) > max_force:
        raise Rejected("force", f"|thrust| = {abs(T):.4g} N exceeds max_force {max_force:.4g}")
    return T


def check_world_vector(v, frame: str, what: str, max_airspeed: float) -> np.ndarray:
    """A ``wind`` or free-flight ``gust`` vector [m/s] in the ``odom``
    frame (``header.frame_id`` empty or ``odom``): finite, at most
    ``max_airspeed``.  Returns it (3,) in odom (ENU).  Raises
    :class:`Rejected`."""
    if frame.lstrip("/") not in ("", ODOM_FRAME):
        raise Rejected("frame", f"{what} must be in the world frame '{ODOM_FRAME}' "
                                f"(or an empty frame_id), got '{frame}'")
    v = np.array(v, float).reshape(3)
    if not np.all(np.isfinite(v)):
        raise Rejected("non_finite", f"NaN or Inf in {what}")
    vn = float(np.linalg.norm(v))
    if vn > max_airspeed:
        raise Rejected("range", f"|{what}| = {vn:.4g} m/s exceeds max_airspeed "
                                f"{max_airspeed:.4g}")
    return v


def _unbalanced(res) -> str:
    """A note for a least-squares trim that left the balances unsatisfied
    (fewer unknowns than balances, e.g. no ``trim_controls``): '' when the
    relative residual is below 1e-6 (as ``strainbeam trim`` warns)."""
    rel = float(dict(getattr(res, "residual", None) or {}).get("relative", 0.0))
    if rel <= 1e-6:
        return ""
    return (f"; WARNING: not balanced (relative residual {rel:.3g}): give trim_controls, "
            "e.g. [elevator]")


def _trim_function():
    """F2's ``trim(model, speed, ...)`` (beam/trim.py, else aero/trim.py)."""
    try:
        from ..beam.trim import trim
    except ImportError:
        from ..aero.trim import trim
    return trim


# ---------------------------------------------------------------- the mixin
class FreeFlightCore:
    """Free flight of :class:`~strainbeam_ros.node.sim.WingSim` (a mixin; see
    the module docstring).  Uses the core's ``p``, ``model``, ``inputs``,
    ``transient``, ``clock``, ``log`` and its reject/hold machinery."""

    def _init_free_flight(self):
        self.free = self.p["flight_mode"] == "free"
        #: FlightState of the last good state (model frames), None in prescribed mode
        self.flight = None
        #: why the state is held (below ground, diverged), "" when flying
        self.flight_hold = ""
        self.flight_holds = 0
        self.thruster_names = ()
        self.trim_result = None           # the TrimResult applied last (None: none)
        self._start_trim = None           # with start_trimmed: the start state's trim
        self._trim_flaps, self._trim_thrust = {}, {}
        self._trim_version = 0
        self._free_version = None
        if not self.free:
            return
        spec = getattr(self.model, "free_flight", None)
        if spec is None:
            raise StartupError(f"flight_mode free: model_file {self.model_file or '?'} has no "
                               "'free_flight' block (docs/file-formats.md); use flight_mode "
                               "prescribed or a free-flight model such as "
                               "hale_aircraft_free.yaml")
        if not isinstance(self.transient, FreeStepper):
            raise StartupError(f"flight_mode free: the stepper "
                               f"{type(self.transient).__name__} is not a FreeStepper "
                               "(node/stepper.py)")
        self.world = spec.world
        self.g_world = np.asarray(self.model.gravity, float)
        body = getattr(self.model, "body", None)
        self.thruster_names = tuple(t.name for t in body.thrusters) if body is not None else ()
        self.inputs["thrust"] = HeldInputs("thrust")        # like a load: load_timeout
        # wind and gust: flight data, like air_velocity (body_motion_timeout)
        self.inputs["wind"] = HeldInputs("wind", timeout_param="body_motion_timeout")
        self._take_flight()
        # the stepper is at the model file's initial state: its speed is the
        # default trim speed
        self._initial_speed = float(np.linalg.norm(self.flight.velocity))
        self._check_start("the model file's initial state")

    def _check_start(self, what: str):
        """StartupError when the start state is not flyable (below
        ``ground_altitude``, diverged)."""
        problem = self._flight_problem(self.transient)
        if problem:
            hint = (" (raise free_flight.initial.position or lower ground_altitude)"
                    if problem.startswith("below") else "")
            raise StartupError(f"flight_mode free: {what} is {problem}{hint}")

    # ------------------------------------------------------------ state
    def _take_flight(self):
        if self.free:
            self.flight = self.transient.flight

    def _flight_problem(self, tr) -> str:
        """Why the transient's new state is not flyable ("" when it is):
        non-finite or faster than max_airspeed (diverged), or B's origin or
        a node below ``ground_altitude``."""
        try:
            fs = tr.flight
        except SOLVER_ERRORS as exc:
            return f"diverged: no flight state ({exc})"
        if not _finite_state(fs):
            return "diverged: non-finite flight state"
        vn = float(np.linalg.norm(fs.velocity))
        if vn > self.p["max_airspeed"]:
            return (f"diverged: |v| = {vn:.4g} m/s exceeds max_airspeed "
                    f"{self.p['max_airspeed']:.4g}")
        alt = node_altitudes(fs.position, fs.quaternion, tr.H, self.world)
        ground = self.p["ground_altitude"]
        if np.all(np.isfinite(alt)) and float(alt.min()) < ground:
            which = "B's origin" if int(np.argmin(alt)) == 0 else f"node {int(np.argmin(alt)) - 1}"
            return (f"below ground: {which} at altitude {float(alt.min()):.4g} m < "
                    f"ground_altitude {ground:g} m")
        return ""

    def _check_free_state(self, now):
        """The transient's new state after a tick's steps: taken when it is
        flyable, else the last good state is held (:meth:`_hold_flight`)."""
        tr = self.transient
        t, H, eps = tr.t, tr.H, tr.eps
        finite = bool(np.all(np.isfinite(H)) and np.all(np.isfinite(eps)) and math.isfinite(t))
        problem = self._flight_problem(tr) if finite else "diverged: non-finite state"
        if problem:
            if self._readings_due:
                # the held state's readings were never evaluated and the
                # transient has left it: none rather than wrong ones
                self._readings_due = False
                self.readings = None
            self._hold_flight(problem, now)
            return
        self.state = (t, H, eps)
        self._take_flight()
        self._readings_due = True

    def _hold_flight(self, reason: str, now):
        """Hold the last good state (no more steps until ~/reset or ~/trim)
        and report ERROR."""
        self.flight_holds += 1
        self.flight_hold = reason
        self.solver_error = f"{reason} (until ~/reset or ~/trim)"
        self._failed_version = self.inputs_version
        self._failed_at = now
        self.log("error", f"t = {self.t:.4f} s: {self.solver_error}", throttle=True)

    def fill_flight(self, out, readings):
        """``out.flight`` (a TickOutput) and, in free flight, the virtual
        IMUs' orientation in ``odom`` (B's attitude times the IMU node's
        frame)."""
        out.flight = self.flight_output()
        if out.flight is None or readings is None or not len(readings.imus):
            return
        from ..beam.quaternion import quaternions_from_axes
        nodes = [u.node for u in self.model.imus]
        out.imu_orientation = quat_multiply(
            body_axes_to_odom(self.flight.quaternion, self.world),
            quaternions_from_axes(np.asarray(out.H)[nodes, 1:4]))

    def flight_output(self) -> Optional[FlightOutput]:
        """The :class:`FlightOutput` of the last good state (None in
        prescribed mode)."""
        if self.flight is None:
            return None
        return flight_output(self.flight, self.world, self.g_world)

    # ------------------------------------------------------------ inputs
    def _refuse_in_free(self):
        if getattr(self, "free", False):
            raise Rejected("unknown_target", NOT_IN_FREE_FLIGHT)

    def receive_thrust(self, name: str, value, now: float = None) -> Optional[str]:
        """A ``thrust/<name>`` message [N] (along the thruster's direction, at
        its position; B): held until replaced (``load_timeout``, then back to
        the trim's thrust or 0).  Returns None or the reason it was rejected
        (counted)."""
        try:
            if not self.free:
                raise Rejected("unknown_target", "thrust needs flight_mode free")
            T = check_thrust(name, value, self.thruster_names, self.p["max_force"])
        except Rejected as exc:
            return self._reject(exc)
        self.inputs["thrust"].put(name, T, self.clock() if now is None else now)
        return None

    def receive_wind(self, velocity, frame: str = "", now: float = None) -> Optional[str]:
        """A ``wind`` message: steady wind [m/s] in the world frame ``odom``
        (ENU; the air's velocity over the ground).  Zero removes it; held
        until ``body_motion_timeout``.  Returns None or the reason."""
        return self._receive_world("wind", velocity, frame, now)

    def receive_free_gust(self, velocity, frame: str = "", now: float = None) -> Optional[str]:
        """A ``gust`` message in free flight: a gust velocity [m/s] in the
        world frame ``odom``, uniform in space, added to the wind while
        held (``body_motion_timeout``); zero removes it."""
        return self._receive_world("gust", velocity, frame, now)

    def _receive_world(self, key, velocity, frame, now):
        try:
            if not self.free:
                raise Rejected("unknown_target", f"{key} in the world frame needs flight_mode free")
            if self.aero is None:
                raise Rejected("unknown_target", "the model has no 'aero' block")
            v = check_world_vector(velocity, frame, key, self.p["max_airspeed"])
        except Rejected as exc:
            return self._reject(exc)
        held = self.inputs["wind"]
        if not np.any(v):
            held.remove(key)
        else:
            held.put(key, v, self.clock() if now is None else now, same=np.array_equal)
        return None

    def current_thrust(self) -> dict:
        """{thruster: N} the next step uses: held messages over the trim's
        thrust, 0 for the rest."""
        out = {n: float(self._trim_thrust.get(n, 0.0)) for n in self.thruster_names}
        out.update(self.inputs["thrust"].items())
        return out

    def current_wind(self) -> np.ndarray:
        """Wind plus gust (3,) [m/s] in the MODEL's world frame."""
        held = self.inputs["wind"]
        v = np.zeros(3)
        for key in ("wind", "gust"):
            if key in held:
                v = v + held[key]
        return odom_to_world(v, self.world)

    def current_flaps(self) -> dict:
        """{flap: rad}: held flaps/<name> messages over the trim's."""
        return {**self._trim_flaps, **dict(self.inputs["flaps"].items())}

    def _apply_free(self):
        """Thrust and wind into the stepper when they (or the trim) changed."""
        ver = (self.inputs["thrust"].version, self.inputs["wind"].version, self._trim_version)
        if ver == self._free_version:
            return
        self._free_version = ver
        kw = {}
        wind = self.current_wind()
        if self.aero is None:
            pass                          # no air: wind messages are refused
        elif self._stepper_takes("wind"):
            kw["wind"] = wind
        elif np.any(wind):
            self.log("error", "wind and gust: this stepper takes no wind input; ignored",
                     throttle=True)
        if self.thruster_names:
            kw["thrust"] = self.current_thrust()
        if kw:
            self.transient.set_inputs(**kw)

    def _stepper_takes(self, name: str) -> bool:
        """``set_inputs`` of the stepper has the keyword ``name`` (or takes
        any keyword)."""
        import inspect
        try:
            ps = inspect.signature(self.transient.set_inputs).parameters
        except (TypeError, ValueError):
            return True
        return name in ps or any(p.kind is p.VAR_KEYWORD for p in ps.values())

    # ------------------------------------------------------------ trim and reset
    def _trim_speed(self) -> float:
        V = self.p["trim_speed"]
        if V > 0.0:
            return float(V)
        # the speed of the model's initial state (its freestream)
        return self._initial_speed

    def _solve_trim(self):
        trim = _trim_function()
        kw = {"thrusters": self.thruster_names}
        if self.p["trim_controls"]:
            kw["controls"] = tuple(self.p["trim_controls"])
        wind = self.current_wind()
        if np.any(wind):                  # trimmed in the held wind
            kw["wind"] = wind
        return trim(self.model, self._trim_speed(), **kw)

    def _placed(self, flight):
        """The trim's body state placed where the model file starts: its
        ``free_flight.initial`` position and heading (a trim is at position 0,
        heading 0; its attitude is pitch and bank), the trim's velocities."""
        from ..beam.free_flight import quat_from_euler, quat_multiply as qmul_wxyz
        spec = self.model.free_flight
        w, x, y, z = np.asarray(spec.quaternion, float)
        yaw = float(euler_from_matrix(quat_to_matrix([x, y, z, w]))[2])
        q = qmul_wxyz(quat_from_euler(0.0, 0.0, yaw), np.asarray(flight.quaternion, float))
        return SimpleNamespace(position=np.asarray(spec.position, float).copy(),
                               quaternion=q / np.linalg.norm(q),
                               velocity=np.asarray(flight.velocity, float),
                               angular_velocity=np.asarray(flight.angular_velocity, float))

    def _apply_trim(self, res):
        """Put the stepper into the trimmed state ``res`` (a TrimResult or
        TrimState) at t = 0, at the model file's initial position and
        heading, and make its controls and thrust the held baseline."""
        tr = self.transient
        tr.reset(eps=np.asarray(res.eps, float))
        tr.set_flight(self._placed(res.flight))
        self._trim_flaps = {k: float(v) for k, v in dict(res.controls or {}).items()}
        self._trim_thrust = {k: float(v) for k, v in dict(res.thrust or {}).items()}
        self._trim_version += 1
        self.trim_result = res
        self._air_version = None          # flaps again into the stepper
        self._free_version = None
        self.apply_inputs()

    def _clear_trim(self):
        self._trim_flaps, self._trim_thrust = {}, {}
        self._trim_version += 1
        self.trim_result = None
        self._air_version = None
        self._free_version = None

    def _after_jump(self):
        """The core's bookkeeping after the state jumped (trim, reset)."""
        self.flight_hold = ""
        self.solver_error = ""
        self._failed_version = None
        self._epoch_ns = None if not self.p["publish_clock"] else 0
        self._take_good()
        self._window.sim0 = self.t
        self._markers_next = 0
        self._last_tick_at = None
        self.body_outputs.again()

    def trim(self):
        """Trim in level flight at ``trim_speed`` with ``trim_controls`` and
        every thruster (F2's ``trim``) and jump there at t = 0; the trim's
        flaps and thrust become the baseline under held messages.  Returns
        ``(success, message)``; on failure the state is unchanged."""
        if not self.free:
            return False, "trim needs flight_mode free"
        t0 = self.clock()
        try:
            res = self._solve_trim()
        except ImportError as exc:
            return False, f"trim unavailable: {exc}"
        except SOLVER_ERRORS as exc:
            return False, f"trim failed, state unchanged: {exc}"
        saved = self.transient.state
        try:
            self._apply_trim(res)
        except SOLVER_ERRORS as exc:
            self.transient.state = saved
            return False, f"trimmed state not applied, state unchanged: {exc}"
        self._after_jump()
        ctl = ", ".join(f"{k} {math.degrees(v):.3f} deg" for k, v in self._trim_flaps.items())
        thr = ", ".join(f"{k} {v:.4g} N" for k, v in self._trim_thrust.items())
        return True, (f"trimmed at {self._trim_speed():.4g} m/s in {self.clock() - t0:.3f} s: "
                      f"pitch {math.degrees(float(res.pitch)):.3f} deg, alpha "
                      f"{math.degrees(float(res.alpha)):.3f} deg"
                      + (f", {ctl}" if ctl else "") + (f", {thr}" if thr else "")
                      + "; t = 0" + _unbalanced(res))

    def start_trimmed(self):
        """``start_trimmed`` (trim now) or ``start_state`` (a trim state
        file): go there and remember it as the start state (reset comes back
        to it).  Raises StartupError."""
        path = self.p.get("start_state", "")
        if path:
            self._start_from_file(path)
            return
        ok, msg = self.trim()
        if not ok:
            raise StartupError(f"start_trimmed: {msg}")
        self._check_start("the trimmed start state")
        self._start_trim = self.trim_result
        self.log("warning" if "not balanced" in msg else "info", msg)

    def _start_from_file(self, path):
        try:
            from ..aero.trim import load_state
            st = load_state(path)
        except (OSError, ValueError, KeyError, TypeError, ImportError) as exc:
            raise StartupError(f"start_state: {path}: {exc}") from exc
        if st.world != self.world:
            raise StartupError(f"start_state: {path}: world {st.world}, the model's is "
                               f"{self.world}")
        n_e = self.model.n_elements
        if np.shape(st.eps) != (n_e, 4):
            raise StartupError(f"start_state: {path}: eps has shape {np.shape(st.eps)}, the "
                               f"model has {n_e} elements (a state of another model?)")
        unknown = sorted(set(st.thrust) - set(self.thruster_names))
        if unknown:
            raise StartupError(f"start_state: {path}: unknown thruster(s) {', '.join(unknown)}")
        try:
            self._apply_trim(st)
        except SOLVER_ERRORS as exc:
            raise StartupError(f"start_state: {path}: not applied: {exc}") from exc
        self._after_jump()
        self._check_start(f"the state of {path}")
        self._start_trim = st
        self.log("info", f"started from the trim state {path} ({st.speed:g} m/s)")

    def reset_free(self):
        """``~/reset`` in free flight: back to the start state (the
        start trim, else the model file's initial state) at t = 0; held
        messages are kept.  Returns ``(success, message)``."""
        tr = self.transient
        tr.reset()
        if self._start_trim is not None:
            try:
                self._apply_trim(self._start_trim)
            except SOLVER_ERRORS as exc:
                tr.reset()
                self._clear_trim()
                self._after_jump()
                return False, f"reset to the model's initial state (start trim failed: {exc})"
            where = "the trimmed start state"
        else:
            self._clear_trim()
            self.apply_inputs()
            where = "the model's initial state"
        self._after_jump()
        return True, f"reset to {where} at t = 0; {len(self.inputs['thrust'])} thrust(s) kept"
