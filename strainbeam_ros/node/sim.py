"""The simulation core of ``wing_node``: plain Python, no rclpy, no rerun.

:class:`WingSim` is everything the node does except converting messages:
it owns the :class:`~strainbeam_ros.beam.transient.Transient`, the held
inputs (point and distributed loads, each held until replaced, removed by a
zero wrench or dropped after ``load_timeout``), the retry policy after a
solver failure, pause / reset / static solution, gauge noise, output stamps,
the counters and the diagnostics.  Its clock is injected, so tests drive it
tick by tick with a fake clock, deterministically and without DDS.

Clocks
------
``clock()`` (seconds, monotonic; default :func:`time.monotonic`) times
everything the core decides on: skipped and overrunning ticks, the step
time, the retry interval and input timeouts.  ``stamp_clock()`` (integer
nanoseconds; the node passes its ROS clock) is what output stamps must
never be ahead of.

Held inputs
-----------
:class:`HeldInputs` is one named table of inputs with the time each was
last renewed; the core keeps one per kind (``loads`` keyed by station,
``distributed_loads`` keyed by member) in :attr:`WingSim.inputs`, and any
change bumps :attr:`WingSim.inputs_version`, which the retry policy keys
on.  Body motion (``body_imu``, ``body_accel``; timeout
``body_motion_timeout``) and ``nodal_loads`` (timeout ``load_timeout``) are
further tables of the same kind.

Flight stack
------------
While a ``body_imu`` sample is held the stepper's body motion is the
sample-and-hold ``BodyMotion.hold(w, alpha, f)`` (specific force: the
model's gravity is not applied); alpha is the held ``body_accel`` if any,
else the filtered derivative of the IMU's angular velocity
(:class:`~strainbeam_ros.node.flight.RateDifferentiator`).  When it times
out: no body motion, the model's gravity, and a warning.  Every good state
also gives the root wrench of each root member and the model's virtual
IMU readings (:meth:`Transient.outputs`), published with each tick; they
cost about a solver step, so they are evaluated lazily, on the first tick
whose :attr:`WingSim.wants` says something consumes them.
"""

from __future__ import annotations

import logging
import math
import time
import traceback
from dataclasses import dataclass, replace
from typing import Callable, Dict, List, Optional

import numpy as np

from ..beam.loads import DistributedLoad, LoadSet, PointLoad
from ..errors import ModelError, SolverError, StrainbeamError
from . import flight
from .params import RETRY_INTERVAL_S, StartupError, validate

#: what the core treats as a failed solver call (anything else is a bug)
SOLVER_ERRORS = (StrainbeamError, ArithmeticError, ValueError, np.linalg.LinAlgError)


# ---------------------------------------------------------------- inputs
@dataclass(frozen=True)
class Wrench:
    """A checked wrench: force [N or N/m] and moment [N m or N m/m], shape
    (3,); ``follower``: components in the node's (or member's) local frame,
    else body-frame components (a dead load)."""

    force: np.ndarray
    moment: np.ndarray
    follower: bool

    def is_zero(self) -> bool:
        return not np.any(self.force) and not np.any(self.moment)

    def same_as(self, other) -> bool:
        return (other is not None and other.follower == self.follower
                and np.array_equal(other.force, self.force)
                and np.array_equal(other.moment, self.moment))


@dataclass
class Held:
    """One held input: its value and the clock time it was last renewed [s]."""

    value: object
    received: float


class HeldInputs:
    """Inputs by key (a station, a member, ...) held until replaced,
    removed, or not renewed within a timeout.

    ``timeout``: seconds after which an input not renewed is dropped; None
    uses the core's ``load_timeout`` parameter, 0 holds forever.
    ``version`` counts the changes (a renewal with the same value is not one).
    """

    def __init__(self, name: str, timeout: Optional[float] = None,
                 timeout_param: Optional[str] = None):
        self.name = name
        self.timeout = timeout
        #: the parameter that holds the timeout (read on every tick), if any
        self.timeout_param = timeout_param
        self.version = 0
        self._held: Dict[str, Held] = {}

    def put(self, key, value, now: float, same: Callable = None) -> bool:
        """Hold ``value`` under ``key`` (renewed at ``now``).  ``same(old,
        new)`` says whether the value is unchanged (default ``==``).  Returns
        True when that changed the inputs."""
        old = self._held.get(key)
        unchanged = old is not None and (same(old.value, value) if same
                                         else old.value == value)
        self._held[key] = Held(value, now)
        if not unchanged:
            self.version += 1
        return not unchanged

    def remove(self, key) -> bool:
        """Drop ``key``; True if it was held."""
        if self._held.pop(key, None) is None:
            return False
        self.version += 1
        return True

    def expire(self, now: float, timeout: float) -> List[str]:
        """Drop every input not renewed for more than ``timeout`` seconds
        (``timeout <= 0``: none); returns their keys."""
        if timeout is None or timeout <= 0.0:
            return []
        gone = [k for k, h in self._held.items() if now - h.received > timeout]
        for k in gone:
            del self._held[k]
        if gone:
            self.version += 1
        return gone

    def clear(self):
        if self._held:
            self._held.clear()
            self.version += 1

    def __contains__(self, key):
        return key in self._held

    def __len__(self):
        return len(self._held)

    def __getitem__(self, key):
        return self._held[key].value

    def get(self, key, default=None):
        h = self._held.get(key)
        return default if h is None else h.value

    def received(self, key) -> float:
        return self._held[key].received

    def keys(self):
        return list(self._held)

    def items(self):
        """``[(key, value), ...]`` in the order the keys were first held."""
        return [(k, h.value) for k, h in self._held.items()]


class Rejected(ValueError):
    """An input refused before it reaches the solver.  ``kind``: one of
    :data:`REJECT_KINDS`; ``str(exc)``: the reason for the log."""

    def __init__(self, kind: str, reason: str):
        super().__init__(reason)
        self.kind = kind


#: rejection reasons counted separately (WingSim.rejected_by_kind): a frame
#: rule, NaN/Inf, force or moment magnitude, an unknown station/member or a
#: model without that input, a range (absurd magnitudes, a non-unit
#: quaternion, no flow), a nodal_loads layout, and ``undecodable`` (a
#: message the middleware could not hand over, counted by the adapter)
REJECT_KINDS = ("frame", "non_finite", "force", "moment", "unknown_target", "range", "layout",
                "undecodable")


def wrench_is_follower(frame: str, body_frame: str, own_frame: str) -> bool:
    """The load frame rule of docs/node.md for a ``header.frame_id``: empty
    or ``body_frame``: a dead load (False); ``own_frame`` (e.g.
    ``base_link/tip``): a follower load (True); a leading '/' is ignored;
    anything else raises :class:`Rejected`."""
    frame = frame.lstrip("/")
    if frame in ("", body_frame):
        return False
    if frame == own_frame:
        return True
    raise Rejected("frame", f"frame '{frame}' is neither '{body_frame}' (dead, body frame), "
                            f"empty, nor '{own_frame}' (follower)")


def check_wrench(force, moment, frame: str, *, body_frame: str, own_frame: str,
                 max_force: float, max_moment: float, per_length: bool = False) -> Wrench:
    """A received wrench as a :class:`Wrench`, or :class:`Rejected`: the
    frame rule (:func:`wrench_is_follower`), then finite components, then
    ``|force| <= max_force`` [N; N/m with ``per_length``] and ``|moment| <=
    max_moment`` [N m; N m/m]."""
    follower = wrench_is_follower(frame, body_frame, own_frame)
    f = np.array(force, float).reshape(3)
    m = np.array(moment, float).reshape(3)
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(m))):
        raise Rejected("non_finite", "NaN or Inf in the wrench")
    unit = "/m" if per_length else ""
    fn, mn = float(np.linalg.norm(f)), float(np.linalg.norm(m))
    if fn > max_force:
        raise Rejected("force", f"|force| = {fn:.4g} N{unit} exceeds max_force {max_force:.4g}")
    if mn > max_moment:
        raise Rejected("moment", f"|moment| = {mn:.4g} N m{unit} exceeds max_moment "
                                 f"{max_moment:.4g}")
    return Wrench(f, m, follower)


# ---------------------------------------------------------------- outputs
@dataclass
class TickOutput:
    """What one tick publishes.

    t: simulated time [s]; H: (N, 4, 3) node positions and local axes in
    the body frame (last good state); eps: (n_e, 4) strains; gauges: (n_g,)
    readings with bias and noise [strain]; stamp_ns: the stamp [ns] on the
    stamp clock (simulated time from 0 with ``publish_clock``);
    markers_due: markers are to be published on this tick; point_loads:
    ``[(node, force, follower)]`` and distributed_loads: ``[(member, force,
    follower)]`` of the held loads (for load arrows); advanced: simulated
    seconds this tick advanced (0 paused or held); tick: its number from 0.
    Flight outputs of the last good state (body frame ``frame_id``):
    root_members (names), root_force / root_moment (n_roots, 3) [N, N m]
    (the wing on the body at each root, moment about the root point);
    imus (names), imu_specific_force [m/s^2] / imu_angular_velocity [rad/s]
    (n_imus, 3) in each IMU's local frame, imu_orientation (n_imus, 4) x, y,
    z, w (IMU frame in the world of the held body attitude) or None when no
    attitude is held.  lift: on marker ticks of a model with ``aero``, the
    strips' positions (n, 3) [m] and air force per unit span (n, 3) [N/m],
    body frame; else None."""

    t: float
    H: np.ndarray
    eps: np.ndarray
    gauges: np.ndarray
    stamp_ns: int
    markers_due: bool
    point_loads: list
    distributed_loads: list
    advanced: float
    tick: int
    root_members: list = ()
    root_force: np.ndarray = None
    root_moment: np.ndarray = None
    imus: list = ()
    imu_specific_force: np.ndarray = None
    imu_angular_velocity: np.ndarray = None
    imu_orientation: Optional[np.ndarray] = None
    lift: Optional[tuple] = None


@dataclass
class Report:
    """One diagnostics report: level ``OK`` | ``WARN`` | ``ERROR``, a message
    and the values (the keys of docs/node.md, in that order)."""

    level: str
    message: str
    values: dict


class TimeHistogram:
    """Durations [s] counted in bins of ``width`` seconds (the last bin
    takes everything longer), for the run-long median and p99 of the tick
    and step times at a cost of one increment per tick (a node runs for
    days: no list of every tick).  Quantiles are bin upper edges (within
    ``width``); mean and max are exact."""

    def __init__(self, width: float = 1e-5, bins: int = 50_000):
        self.width = float(width)
        self.counts = np.zeros(int(bins), np.int64)
        self.n = 0
        self.total = 0.0
        self.max = 0.0

    def add(self, seconds: float):
        i = int(seconds / self.width)
        self.counts[i if i < self.counts.size else -1] += 1
        self.n += 1
        self.total += seconds
        if seconds > self.max:
            self.max = seconds

    def quantile(self, q: float) -> float:
        """The q-quantile [s] (0 with nothing counted): the upper edge of
        the bin holding it, at most the largest duration."""
        if self.n == 0:
            return 0.0
        k = int(np.searchsorted(np.cumsum(self.counts), q * self.n, side="left"))
        if k >= self.counts.size - 1:       # the last bin holds everything longer
            return self.max
        return min((k + 1) * self.width, self.max)

    @property
    def mean(self) -> float:
        return self.total / self.n if self.n else 0.0


@dataclass
class _Window:
    t0: float
    sim0: float
    ticks: int = 0
    step_sum: float = 0.0
    step_max: float = 0.0
    overruns: int = 0
    skipped: int = 0


def _python_log(level, text, throttle=False):
    getattr(logging.getLogger("strainbeam_ros.wing_node"), level)(text)


def override_damping(model, alpha: float):
    """The model with every section's stiffness-proportional damping alpha
    [s] set to ``alpha`` (the ``damping`` parameter)."""
    model.members = [replace(m, sections=tuple(replace(s, damping=float(alpha))
                                               for s in m.sections))
                     for m in model.members]
    model.sections = [s for m in model.members for s in m.sections]
    return model


def extra_gauges(model, entries) -> list:
    """Gauges from the ``gauges`` parameter (``'name member s y z'``, s on a
    node); StartupError for a bad member or arc length."""
    from ..beam.model import Gauge
    out = []
    for i, g in enumerate(entries or []):
        name, member, s, y, z = g.split()
        try:
            node = model.node_at(member, float(s), f"gauges[{i}]")
        except ModelError as exc:
            raise StartupError(f"parameter 'gauges' entry '{g}': {exc.reason}") from exc
        out.append(Gauge(name, member, float(s), float(y), float(z), node))
    return out


def make_transient(model, params: dict):
    """The stepper for a model from the node parameters: one ``Transient``
    for every model (with ``aero`` it also steps the inflow states)."""
    from ..beam.transient import Transient
    return Transient(model, loads=LoadSet(), rho_inf=params["rho_inf"],
                     tol=params["newton_tol"], max_iter=params["newton_max_iter"])


# ---------------------------------------------------------------- the core
class WingSim:
    """The simulation driven tick by tick.  See the module docstring.

    model: a Model; params: a complete, valid parameter dict (the node's
    parameters, ``node.params.defaults()`` plus changes; the core keeps
    this dict and reads run-time parameters from it on every tick);
    model_file: a label for diagnostics; gauges: the gauges read (default
    the model's); transient: the stepper (default a new ``Transient``;
    tests pass a fake with ``t, H, eps, loads, stats, step(h), reset(),
    solve_static()``); clock, stamp_clock, log: see the module docstring
    (``log(level, text, throttle=False)``, level a logging method name).
    ``start_static`` is not applied here (see :meth:`from_params`).
    """

    def __init__(self, model, params: dict, *, model_file: str = "", gauges=None,
                 transient=None, clock: Callable[[], float] = time.monotonic,
                 stamp_clock: Callable[[], int] = time.time_ns, log: Callable = None):
        self.model = model
        self.p = params
        self.model_file = model_file
        self.clock = clock
        self.stamp_clock = stamp_clock
        self.log = log or _python_log
        self.gauges = list(model.gauges) if gauges is None else list(gauges)
        self.gauge_names = [g.name for g in self.gauges]
        if transient is None:
            transient = make_transient(model, params)
        self.transient = transient
        if self.gauges:
            from ..beam.outputs import gauge_matrix
            # readings = G @ eps (linear): the matrix is built once
            self._G = gauge_matrix(model, self.gauges)
        else:
            self._G = None
        self.rng = np.random.default_rng(params["gauge_seed"] or None)
        self.inputs = {"loads": HeldInputs("loads"),
                       "distributed_loads": HeldInputs("distributed_loads"),
                       "nodal_loads": HeldInputs("nodal_loads"),
                       "body_motion": HeldInputs("body_motion",
                                                 timeout_param="body_motion_timeout")}
        self._rate_filter = flight.RateDifferentiator()
        self._body_version = None
        self.body_motion_timeouts = 0
        self.readings = None          # beam.outputs.Readings of the last good state
        #: ``wants(kind) -> bool``: whether anything consumes an optional
        #: output this tick; kinds ``"flight"`` (root wrench and IMU
        #: readings, one kinematics and load evaluation per good state, about
        #: as costly as a solver step) and ``"lift"`` (the strips' air loads for
        #: the markers).  Default: everything is wanted.  ``wing_node`` passes
        #: one that asks its publishers for subscribers (docs/node.md "Timing").
        self.wants: Callable[[str], bool] = lambda kind: True
        # the flight outputs of the last good state are not evaluated yet
        # (lazily, on the first tick that wants them)
        self._readings_due = False
        # air loads (a model with 'aero'): air data and gust (timeout
        # body_motion_timeout, like the body motion: flight data), flaps (held
        # like loads, load_timeout)
        self.inputs["air"] = HeldInputs("air", timeout_param="body_motion_timeout")
        self.inputs["flaps"] = HeldInputs("flaps")
        self.aero = getattr(transient, "aero", None)
        if self.aero is not None:
            self._aero_model = (self.aero.V_inf.copy(), self.aero.delta.copy(),
                                float(self.aero.rho))
        self._air_version = None
        self._applied_version = self._loads_version
        # failure and retry state
        self.solver_error = ""
        self.solver_failures = 0
        self._failed_version = None
        self._failed_at = -math.inf
        # run state and counters
        self.paused = False
        self.finished = False
        self.ticks = 0
        self.overruns = 0
        self.skipped = 0
        self.rejected_by_kind = {k: 0 for k in REJECT_KINDS}
        self.step_total = 0.0
        self.steps_timed = 0
        #: the whole tick (inputs, substeps, outputs, publishing) and the
        #: solver's substeps of ticks that stepped, over the run [s]
        self.tick_times = TimeHistogram()
        self.step_times = TimeHistogram()
        self.last_iterations = 0
        self.last_residual = 0.0
        self.last_violation = 0.0
        self.last_substeps = 0
        self.started = self.clock()
        self._last_tick_at = None
        self._epoch_ns = None
        self._markers_next = 0
        self._reported_rejected = 0
        self._take_good()
        self._window = _Window(self.started, self.t)

    # ------------------------------------------------------------ creation
    @classmethod
    def from_params(cls, params: dict, **kw) -> "WingSim":
        """The core for a parameter set, as ``wing_node`` starts it: the
        parameters validated, the model file read (empty: the shipped
        default wing), ``damping`` and the extra ``gauges`` applied, and
        with ``start_static`` the static equilibrium under gravity.  Raises
        :class:`StartupError` with one line for anything wrong.  ``kw``: as
        for the constructor (clock, stamp_clock, log, transient)."""
        errs = validate(params)
        if errs:
            raise StartupError("invalid parameter " + errs[0]
                               + (f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""))
        model_file = params["model_file"]
        if not model_file:
            from ..resources import default_model
            try:
                model_file = str(default_model())
            except FileNotFoundError as exc:
                raise StartupError(f"model_file: {exc}") from exc
        try:
            from ..formats.model_file import load_model
            model = load_model(model_file)
        except ModelError as exc:
            raise StartupError(f"model_file: {exc}") from exc
        except OSError as exc:
            raise StartupError(f"model_file: {model_file}: {exc.strerror or exc}") from exc
        if params["damping"] >= 0.0:
            model = override_damping(model, params["damping"])
        gauges = list(model.gauges) + extra_gauges(model, params["gauges"])
        try:
            sim = cls(model, params, model_file=model_file, gauges=gauges, **kw)
        except (ModelError, SolverError) as exc:
            raise StartupError(f"model_file: {model_file}: {exc}") from exc
        if params["start_static"]:
            try:
                sim.transient.solve_static()
            except SOLVER_ERRORS as exc:
                raise StartupError(f"start_static: no static equilibrium of "
                                   f"{model_file} under gravity: {exc}") from exc
            sim._take_good()
            sim._window.sim0 = sim.t
        return sim

    # ------------------------------------------------------------ state
    def _take_good(self):
        tr = self.transient
        self.state = (tr.t, tr.H, tr.eps)
        self._readings_due = True

    @property
    def has_flight_outputs(self) -> bool:
        """The stepper gives root wrench and IMU readings (test fakes do not)."""
        return getattr(self.transient, "outputs", None) is not None

    def current_readings(self):
        """The root wrench and IMU readings of the last good state
        (``beam.outputs.Readings``), evaluated now if they are not yet and
        ``wants("flight")``; None when not evaluated (nothing consumes them,
        or the stepper has no outputs)."""
        if self._readings_due and self.wants("flight"):
            self._readings_due = False
            self._take_readings()
        return None if self._readings_due else self.readings

    def _take_readings(self):
        """Root wrench and IMU readings of the transient's (good) state;
        steppers without ``outputs`` (test fakes) give none.  A failure
        keeps the previous readings (they go with the last good state).
        Evaluated lazily (:meth:`current_readings`): the transient holds the
        last good state until the next step, and ticks that publish no
        flight output skip the evaluation."""
        fn = getattr(self.transient, "outputs", None)
        if fn is None:
            return
        try:
            r = fn()
        except SOLVER_ERRORS as exc:
            self.log("debug", f"flight outputs not evaluated: {exc}")
            return
        if (np.all(np.isfinite(r.root_force)) and np.all(np.isfinite(r.root_moment))
                and np.all(np.isfinite(r.imu_specific_force))
                and np.all(np.isfinite(r.imu_angular_velocity))):
            self.readings = r

    @property
    def t(self) -> float:
        """Simulated time of the last good state [s]."""
        return self.state[0]

    @property
    def H(self) -> np.ndarray:
        """(N, 4, 3) positions and local axes of the last good state."""
        return self.state[1]

    @property
    def eps(self) -> np.ndarray:
        """(n_e, 4) strains of the last good state."""
        return self.state[2]

    @property
    def inputs_version(self) -> int:
        """Changes of any held input so far (the retry policy keys on it)."""
        return sum(h.version for h in self.inputs.values())

    @property
    def _loads_version(self) -> int:
        """Changes of the held loads (not of the body motion, which goes to
        the stepper by itself)."""
        return sum(h.version for k, h in self.inputs.items()
                   if k not in ("body_motion", "air", "flaps"))

    @property
    def point_loads(self) -> HeldInputs:
        return self.inputs["loads"]

    @property
    def distributed_loads(self) -> HeldInputs:
        return self.inputs["distributed_loads"]

    @property
    def nodal_loads(self) -> HeldInputs:
        return self.inputs["nodal_loads"]

    @property
    def body_motion(self) -> HeldInputs:
        """``imu``: the held :class:`~strainbeam_ros.node.flight.BodySample`;
        ``accel``: a held body_accel angular acceleration (3,) [rad/s^2]."""
        return self.inputs["body_motion"]

    @property
    def rejected(self) -> int:
        """Rejected messages so far (all kinds)."""
        return sum(self.rejected_by_kind.values())

    # ------------------------------------------------------------ inputs
    def _reject(self, exc: Rejected) -> str:
        self.rejected_by_kind[exc.kind] = self.rejected_by_kind.get(exc.kind, 0) + 1
        return str(exc)

    def reject(self, kind: str, reason: str) -> str:
        """Count a message the adapter could not even convert (e.g. one the
        middleware failed to deserialize) as rejected; returns the reason."""
        return self._reject(Rejected(kind, reason))

    def _receive_wrench(self, table: str, key: str, force, moment, frame: str,
                        per_length: bool, now) -> Optional[str]:
        try:
            w = check_wrench(force, moment, frame, body_frame=self.p["frame_id"],
                             own_frame=f"{self.p['frame_id']}/{key}",
                             max_force=self.p["max_force"], max_moment=self.p["max_moment"],
                             per_length=per_length)
        except Rejected as exc:
            return self._reject(exc)
        held = self.inputs[table]
        if w.is_zero():
            held.remove(key)
        else:
            held.put(key, w, self.clock() if now is None else now, same=Wrench.same_as)
        return None

    def receive_point_load(self, station: str, force, moment, frame: str = "",
                           now: float = None) -> Optional[str]:
        """A wrench message on ``loads/<station>`` (force [N], moment [N m],
        its ``header.frame_id``): held until the next one (a zero wrench
        removes it).  Returns None, or the reason it was rejected (counted)."""
        if station not in self.model.stations:
            return self._reject(Rejected("unknown_target", f"no station '{station}'"))
        return self._receive_wrench("loads", station, force, moment, frame, False, now)

    def receive_distributed_load(self, member: str, force, moment, frame: str = "",
                                 now: float = None) -> Optional[str]:
        """A wrench message on ``distributed_loads/<member>`` (per unit
        length [N/m, N m/m], uniform over the member).  As
        :meth:`receive_point_load`."""
        if member not in {m.name for m in self.model.members}:
            return self._reject(Rejected("unknown_target", f"no member '{member}'"))
        return self._receive_wrench("distributed_loads", member, force, moment, frame, True,
                                    now)

    # ------------------------------------------------------------ flight inputs
    def _flight_time(self, stamp, now):
        if stamp:                     # the sender's time: differences free of DDS jitter
            return float(stamp)
        return self.clock() if now is None else now

    def receive_body_imu(self, angular_velocity, specific_force, frame: str = "",
                         orientation=None, stamp: float = 0.0,
                         now: float = None) -> Optional[str]:
        """A ``body_imu`` message: angular velocity [rad/s] and specific
        force [m/s^2] (IMU convention: +9.81 up at rest) in the ``body_axes``
        parameter's axes, ``header.frame_id`` (empty, ``frame_id``, or with
        FRD also ``<frame_id>_frd``), the attitude (x, y, z, w) or None
        (orientation_covariance[0] == -1), its header stamp [s] (0: none,
        the receive clock is used).  Held until replaced or
        ``body_motion_timeout``.  Returns None or the reason it was rejected
        (counted)."""
        axes = self.p["body_axes"]
        try:
            self._check_body_frame(frame)
            w = np.array(angular_velocity, float).reshape(3)
            f = np.array(specific_force, float).reshape(3)
            q = None if orientation is None else np.array(orientation, float).reshape(4)
            if q is not None and np.all(np.isfinite(q)) and not np.any(q):
                q = None                # all zeros: drivers without an attitude send that
            if not (np.all(np.isfinite(w)) and np.all(np.isfinite(f))
                    and (q is None or np.all(np.isfinite(q)))):
                raise Rejected("non_finite", "NaN or Inf in body_imu")
            wn, fn = float(np.linalg.norm(w)), float(np.linalg.norm(f))
            if wn > self.p["max_angular_velocity"]:
                raise Rejected("range", f"|angular velocity| = {wn:.4g} rad/s exceeds "
                                        "max_angular_velocity "
                                        f"{self.p['max_angular_velocity']:.4g}")
            if fn > self.p["max_specific_force"]:
                raise Rejected("range", f"|specific force| = {fn:.4g} m/s^2 exceeds "
                                        "max_specific_force "
                                        f"{self.p['max_specific_force']:.4g}")
            if q is not None and abs(float(np.linalg.norm(q)) - 1.0) > 0.1:
                raise Rejected("range", f"orientation |q| = {np.linalg.norm(q):.4g} is not "
                                        "a unit quaternion")
        except Rejected as exc:
            return self._reject(exc)
        now = self.clock() if now is None else now
        t = self._flight_time(stamp, now)
        w, f = flight.to_flu(w, axes), flight.to_flu(f, axes)
        q = None if q is None else flight.attitude_to_flu(q, axes)
        timeout = self.p["body_motion_timeout"]
        alpha = self._rate_filter.update(w, t, self.p["body_accel_tau"],
                                         timeout if timeout > 0 else math.inf)
        an, amax = float(np.linalg.norm(alpha)), self.p["max_angular_acceleration"]
        if an > amax:                   # a derivative is noisier than any input
            alpha = alpha * (amax / an)
        self.body_motion.put("imu", flight.BodySample(w, f, q, t, alpha), now,
                             same=lambda a, b: False)
        return None

    def receive_body_accel(self, angular_acceleration, frame: str = "",
                           now: float = None) -> Optional[str]:
        """A ``body_accel`` message's angular part [rad/s^2] (``body_axes``
        axes, frame rule as body_imu): used instead of the differentiated
        IMU rate while held (``body_motion_timeout``).  Returns None or the
        reason it was rejected (counted)."""
        try:
            self._check_body_frame(frame)
            a = np.array(angular_acceleration, float).reshape(3)
            if not np.all(np.isfinite(a)):
                raise Rejected("non_finite", "NaN or Inf in body_accel")
            an = float(np.linalg.norm(a))
            if an > self.p["max_angular_acceleration"]:
                raise Rejected("range", f"|angular acceleration| = {an:.4g} rad/s^2 exceeds "
                                        "max_angular_acceleration "
                                        f"{self.p['max_angular_acceleration']:.4g}")
        except Rejected as exc:
            return self._reject(exc)
        self.body_motion.put("accel", flight.to_flu(a, self.p["body_axes"]),
                             self.clock() if now is None else now, same=np.array_equal)
        return None

    def _check_body_frame(self, frame: str):
        frame = frame.lstrip("/")
        ok = ("", self.p["frame_id"])
        if self.p["body_axes"] == "FRD":
            ok += (self.p["frame_id"] + "_frd",)
        if frame not in ok:
            raise Rejected("frame", f"frame '{frame}' is not the body frame "
                                    f"{' or '.join(repr(x) for x in ok[1:])} (or empty)")

    def receive_nodal_loads(self, data, sizes, offset: int = 0,
                            now: float = None) -> Optional[str]:
        """A ``nodal_loads`` Float64MultiArray: ``data``, its layout dim
        ``sizes`` and ``data_offset``; node x 6 (fx fy fz [N], mx my mz
        [N m] per node, body frame, dead).  All zero removes it; held until
        replaced or ``load_timeout``.  Each node's force and moment are
        checked against max_force and max_moment.  Returns None or the
        reason it was rejected (counted)."""
        try:
            data = np.asarray(data, float)
            why = flight.nodal_layout_problem(sizes, data.size, int(offset),
                                              self.model.n_nodes)
            if why:
                raise Rejected("layout", why)
            a = data[int(offset):].reshape(self.model.n_nodes, 6)
            if not np.all(np.isfinite(a)):
                raise Rejected("non_finite", "NaN or Inf in nodal_loads")
            fn = np.linalg.norm(a[:, :3], axis=1)
            mn = np.linalg.norm(a[:, 3:], axis=1)
            if fn.max() > self.p["max_force"]:
                raise Rejected("force", f"node {int(fn.argmax())}: |force| = {fn.max():.4g} N "
                                        f"exceeds max_force {self.p['max_force']:.4g}")
            if mn.max() > self.p["max_moment"]:
                raise Rejected("moment", f"node {int(mn.argmax())}: |moment| = "
                                         f"{mn.max():.4g} N m exceeds max_moment "
                                         f"{self.p['max_moment']:.4g}")
        except Rejected as exc:
            return self._reject(exc)
        if not np.any(a):
            self.nodal_loads.remove("nodes")
        else:
            self.nodal_loads.put("nodes", a.copy(), self.clock() if now is None else now,
                                 same=np.array_equal)
        return None

    # ------------------------------------------------------------ air inputs
    def _no_aero(self):
        if self.aero is None:
            raise Rejected("unknown_target", "the model has no 'aero' block")

    def _air_vector(self, v, frame, what):
        self._no_aero()
        self._check_body_frame(frame)
        v = np.array(v, float).reshape(3)
        if not np.all(np.isfinite(v)):
            raise Rejected("non_finite", f"NaN or Inf in {what}")
        vn = float(np.linalg.norm(v))
        if vn > self.p["max_airspeed"]:
            raise Rejected("range", f"|{what}| = {vn:.4g} m/s exceeds max_airspeed "
                                    f"{self.p['max_airspeed']:.4g}")
        return flight.to_flu(v, self.p["body_axes"])

    def receive_air_velocity(self, velocity, frame: str = "",
                             now: float = None) -> Optional[str]:
        """An ``air_velocity`` message's linear part: the body's velocity
        relative to the air [m/s] (``body_axes`` axes, frame rule as
        body_imu; e.g. (25, 0, 0) in level flight), so the freestream of the
        air loads is its negative.  Held until ``body_motion_timeout``, then
        back to the model's freestream.  Returns None or the reason it was
        rejected (counted)."""
        try:
            v = self._air_vector(velocity, frame, "air velocity")
            vn = float(np.linalg.norm(v))
            if vn < self.p["min_airspeed"]:
                raise Rejected("range", f"airspeed {vn:.4g} m/s is below min_airspeed "
                                        f"{self.p['min_airspeed']:.4g} (strip theory needs "
                                        "flow)")
        except Rejected as exc:
            return self._reject(exc)
        self.inputs["air"].put("freestream", -v, self.clock() if now is None else now,
                               same=np.array_equal)
        return None

    def receive_gust(self, velocity, frame: str = "", now: float = None) -> Optional[str]:
        """A ``gust`` message: gust velocity [m/s] (air velocity added to the
        freestream, uniform over the wing; ``body_axes`` axes).  Zero
        removes it; held until ``body_motion_timeout``."""
        try:
            v = self._air_vector(velocity, frame, "gust")
            V0 = self.inputs["air"].get("freestream")
            V0 = self._aero_model[0] if V0 is None else V0
            vn = float(np.linalg.norm(np.asarray(V0, float) + v))
            if np.any(v) and vn < self.p["min_airspeed"]:
                raise Rejected("range", f"the gust leaves an airspeed of {vn:.4g} m/s, below "
                                        f"min_airspeed {self.p['min_airspeed']:.4g}")
        except Rejected as exc:
            return self._reject(exc)
        if not np.any(v):
            self.inputs["air"].remove("gust")
        else:
            self.inputs["air"].put("gust", v, self.clock() if now is None else now,
                                   same=np.array_equal)
        return None

    def receive_flap(self, name: str, delta: float, now: float = None) -> Optional[str]:
        """A ``flaps/<name>`` message: deflection [rad] (positive: the model
        file's cl_delta sign), held until replaced (``load_timeout``).
        Returns None or the reason it was rejected (counted)."""
        try:
            self._no_aero()
            if name not in self.aero.flap_names:
                raise Rejected("unknown_target", f"no flap '{name}'")
            d = float(delta)
            if not math.isfinite(d):
                raise Rejected("non_finite", f"NaN or Inf on flaps/{name}")
            if abs(d) > self.p["max_flap_deflection"]:
                raise Rejected("range", f"|deflection| = {abs(d):.4g} rad exceeds "
                                        "max_flap_deflection "
                                        f"{self.p['max_flap_deflection']:.4g}")
        except Rejected as exc:
            return self._reject(exc)
        self.inputs["flaps"].put(name, d, self.clock() if now is None else now)
        return None

    def _apply_air(self):
        """Held air data, gust and flaps into the stepper's AeroModel (only
        when they changed), and the air_density parameter (every tick)."""
        ae = self.aero
        V0, d0, rho0 = self._aero_model
        rho = self.p["air_density"]
        ae.rho = rho0 if rho < 0 else float(rho)
        ver = (self.inputs["air"].version, self.inputs["flaps"].version)
        if ver == self._air_version:
            return
        self._air_version = ver
        air = self.inputs["air"]
        ae.V_inf = np.array(air.get("freestream", V0), float)
        delta = d0.copy()
        for name, d in self.inputs["flaps"].items():
            delta[ae.flap_names.index(name)] = d
        ae.delta = delta
        g = air.get("gust")
        if g is None:
            self.transient.gust = None
        else:
            g = np.array(g, float)

            def uniform(t, p, g=g):
                # the same gust velocity at every strip, constant in time
                return np.broadcast_to(g, p.shape).copy(), np.zeros(p.shape)
            self.transient.gust = uniform

    def lift_distribution(self, H):
        """(positions (n, 3) [m], air force per unit span (n, 3) [N/m]) of
        every strip at the current state, body frame: the stepper's air
        loads with its inflow states and the strips' elastic velocity (the
        apparent-mass term of their acceleration left out), or None
        without aero."""
        ae, tr = self.aero, self.transient
        if ae is None:
            return None
        try:
            st = tr.sys.kin.evaluate(tr.q.reshape(-1, 4), order=1,
                                     direction=tr.v.reshape(-1, 4))
            Hd = st.forward(tr.v)
            nd = ae.nodes
            vg = None
            if tr.gust is not None:
                vg = tr.gust(tr.t, st.H[nd, 0])[0]
            # the body's rotation as the strips see it (as in the stepper)
            body = ae.air_motion(tr.body_state(tr.t))
            f = ae.strip_loads(st.H[nd], Hd[nd], None, tr.mu, v_gust=vg, body=body)[0]
        except SOLVER_ERRORS:
            return None
        pos, lift = H[nd, 0].copy(), f[:, 0] / ae.width[:, None]
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(lift))):
            return None                 # never publish NaN (e.g. a failed step)
        return pos, lift

    def current_body_motion(self):
        """The held body motion as a sample-and-hold ``BodyMotion`` (or None:
        the model's gravity, no motion)."""
        s = self.body_motion.get("imu")
        if s is None:
            return None
        from ..beam.body_motion import BodyMotion
        alpha = self.body_motion.get("accel")
        return BodyMotion.hold(s.w, s.alpha if alpha is None else alpha, s.f)

    def _nodal_point_loads(self):
        a = self.nodal_loads.get("nodes")
        if a is None:
            return []
        rows = np.flatnonzero(np.any(a != 0.0, axis=1))
        return [PointLoad(node=int(n), force=a[n, :3].copy(), moment=a[n, 3:].copy(),
                          follower=False, name=f"nodal_loads[{n}]") for n in rows]

    def current_loadset(self) -> LoadSet:
        """The held loads as a LoadSet (copies); ``nodal_loads`` rows are
        dead point loads at their nodes."""
        st = self.model.stations
        point = [PointLoad(node=st[k].node, force=w.force.copy(), moment=w.moment.copy(),
                           follower=w.follower, name=k) for k, w in self.point_loads.items()]
        point += self._nodal_point_loads()
        dist = [DistributedLoad(member=k, force=w.force.copy(), moment=w.moment.copy(),
                                follower=w.follower)
                for k, w in self.distributed_loads.items()]
        return LoadSet(point=point, distributed=dist)

    def apply_inputs(self, now: float = None):
        """Drop inputs past their timeout and hand changed loads to the
        solver (every tick does this first)."""
        now = self.clock() if now is None else now
        for held in self.inputs.values():
            if held.timeout_param is not None:
                timeout = self.p[held.timeout_param]
            else:
                timeout = self.p["load_timeout"] if held.timeout is None else held.timeout
            gone = held.expire(now, timeout)
            if held is self.inputs["air"]:
                for key in gone:
                    self.log("warning", f"{'air_velocity' if key == 'freestream' else key}: "
                                        f"no message for {timeout:g} s: back to the model's "
                                        f"{'freestream' if key == 'freestream' else 'still air'}",
                                        throttle=True)
                continue
            if held is self.body_motion:
                if "imu" in gone:
                    self.body_motion_timeouts += 1
                    self._rate_filter.reset()
                    self.log("warning", f"body_imu: no message for {timeout:g} s: back to "
                                        "the model's gravity and no body motion",
                                        throttle=True)
                if "accel" in gone:
                    self.log("info", f"body_accel: no message for {timeout:g} s: angular "
                                     "acceleration from the body_imu rate", throttle=True)
                continue
            for key in gone:
                self.log("info", f"{held.name}/{key}: no message for {timeout:g} s, "
                                 "load removed", throttle=True)
        version = self._loads_version
        if version != self._applied_version:
            self.transient.loads = self.current_loadset()
            self._applied_version = version
        if self.aero is not None:
            self._apply_air()
        bv = self.body_motion.version
        if bv != self._body_version:
            # sample and hold: the stepper reads this BodyMotion at any time
            self.transient.body_motion = self.current_body_motion()
            self._body_version = bv

    # ------------------------------------------------------------ clock policy
    def timer_period(self) -> float:
        """Seconds between ticks on the timer's clock: 1/rate_hz, divided by
        realtime_factor in /clock lockstep or when it is below 1."""
        rate = self.p["rate_hz"]
        if self.p["publish_clock"] or self.p["realtime_factor"] < 1.0:
            rate *= self.p["realtime_factor"]
        return 1.0 / rate

    def retimed(self):
        """The timer was remade: the next tick counts no skipped ticks."""
        self._last_tick_at = None

    def _stamp_ns(self, t: float) -> int:
        """Simulated time ``t`` on the stamp clock: epoch + t, with the
        epoch moved back whenever that would be ahead of the clock (a late
        first tick; skipped ticks never move it forward), so stamps never
        run ahead of the clock and never go back.  With ``publish_clock``:
        t from 0 (the /clock the node itself publishes)."""
        t_ns = int(round(t * 1e9))
        if self.p["publish_clock"]:
            self._epoch_ns = 0
        else:
            cand = int(self.stamp_clock()) - t_ns
            if self._epoch_ns is None or cand < self._epoch_ns:
                self._epoch_ns = cand
        return self._epoch_ns + t_ns

    # ------------------------------------------------------------ tick
    def tick(self, now: float = None, publish: Callable[[TickOutput], None] = None) \
            -> TickOutput:
        """One tick: count skipped periods, apply the inputs, advance
        1/rate_hz of simulated time in ceil(period/dt) equal substeps
        (unless paused or holding a failure), then make the outputs and
        hand them to ``publish`` (inside the tick, so publishing counts
        towards an overrun).  ``now``: the core's clock at the tick's start
        (default: read it).  Returns the outputs."""
        now = self.clock() if now is None else now
        timed = not self.p["use_sim_time"]     # an external clock sets its own pace
        period_wall = self.timer_period()
        if self._last_tick_at is not None and timed:
            missed = int((now - self._last_tick_at) / period_wall + 0.5) - 1
            if missed > 0:
                self.skipped += missed
                self._window.skipped += missed
        self._last_tick_at = now
        self.apply_inputs(now)
        step_time = 0.0
        advanced = 0.0
        # after a failure: retry only with changed inputs, and at most once
        # per RETRY_INTERVAL_S (a failing retry costs up to 31 substeps; a
        # load stream changing every tick must not turn the node into one
        # long retry)
        blocked = bool(self.solver_error) and (
            self._failed_version == self.inputs_version
            or now - self._failed_at < RETRY_INTERVAL_S)
        stepped = not self.paused and not blocked
        if stepped:
            step_time, advanced = self._advance(now)
        out = self.outputs()
        out.advanced = advanced
        if publish is not None:
            publish(out)
        self.ticks += 1
        w = self._window
        w.ticks += 1
        w.step_sum += step_time
        w.step_max = max(w.step_max, step_time)
        if stepped:
            self.step_times.add(step_time)
        took = self.clock() - now
        self.tick_times.add(took)
        if timed and took > period_wall:
            self.overruns += 1
            w.overruns += 1
        stop = self.p["stop_after"]
        if stop > 0.0 and self.t >= stop - 1e-9 and not self.finished:
            self.log("info", f"stop_after {stop:g} s of simulated time reached")
            self.finished = True
        return out

    def _advance(self, now):
        period = 1.0 / self.p["rate_hz"]
        n = max(1, math.ceil(period / self.p["dt"] - 1e-9))
        h = period / n
        tr = self.transient
        t0 = self.clock()
        t_before = self.t
        try:
            for _ in range(n):
                tr.step(h)
        except SolverError as exc:
            self._on_failure(str(exc), now)
        except SOLVER_ERRORS as exc:
            self._on_failure(f"{type(exc).__name__}: {exc}", now)
            self.log("debug", traceback.format_exc())
        else:
            if self.solver_error:
                self.log("info", f"solver recovered at t = {tr.t:.4f} s")
                self.solver_error = ""
                self._failed_version = None
        step_time = self.clock() - t0
        self.step_total += step_time
        self.steps_timed += 1
        st = getattr(tr, "stats", {}) or {}
        self.last_iterations = st.get("iterations", 0)
        self.last_residual = st.get("residual", 0.0)
        self.last_violation = st.get("constraint_violation", 0.0)
        self.last_substeps = n * max(1, int(st.get("substeps", 1) or 1))
        self._check_state(now)
        return step_time, self.t - t_before

    def _check_state(self, now):
        tr = self.transient
        t, H, eps = tr.t, tr.H, tr.eps
        if np.all(np.isfinite(H)) and np.all(np.isfinite(eps)) and math.isfinite(t):
            self.state = (t, H, eps)
            self._readings_due = True
        else:
            if self._readings_due:
                # the held state's readings were never evaluated and the
                # transient is about to leave it: none rather than wrong ones
                self._readings_due = False
                self.readings = None
            self._on_failure("solver returned a non-finite state; it was reset to the "
                             "initial state", now)
            tr.reset()
            self._epoch_ns = None

    def _on_failure(self, text, now):
        self.solver_failures += 1
        self.solver_error = text
        self._failed_version = self.inputs_version
        self._failed_at = now
        self.log("error", f"solver failure at t = {self.transient.t:.4f} s, holding the last "
                          f"good state until the loads change: {text}", throttle=True)

    def gauge_values(self, eps) -> np.ndarray:
        """Gauge readings [strain] of strains ``eps`` (n_e, 4): the linear
        gauge map, plus ``gauge_bias``, plus white noise of standard
        deviation ``gauge_noise`` (drawn from the ``gauge_seed`` stream)."""
        if self._G is None:
            return np.zeros(0)
        g = self._G @ np.ravel(eps)
        bias, noise = self.p["gauge_bias"], self.p["gauge_noise"]
        if bias:
            g = g + bias
        if noise > 0.0:
            g = g + noise * self.rng.standard_normal(g.shape)
        return g

    def outputs(self) -> TickOutput:
        """The outputs of the last good state now (stamp, gauges with a
        fresh noise draw, whether markers are due on this tick)."""
        t, H, eps = self.state
        mrate = self.p["markers_rate_hz"]
        # scheduled on ticks, not simulated time: markers keep coming while
        # paused or held after a solver failure, like the other outputs
        every = max(1, int(round(self.p["rate_hz"] / mrate))) if mrate > 0.0 else 0
        due = every > 0 and self.ticks >= self._markers_next
        if due:
            self._markers_next = self.ticks + every
        st = self.model.stations
        pl = [(st[k].node, w.force, w.follower) for k, w in self.point_loads.items()]
        pl += [(p.node, p.force, False) for p in self._nodal_point_loads()]
        out = TickOutput(
            t=t, H=H, eps=eps, gauges=self.gauge_values(eps), stamp_ns=self._stamp_ns(t),
            markers_due=due, point_loads=pl,
            distributed_loads=[(k, w.force, w.follower)
                               for k, w in self.distributed_loads.items()],
            advanced=0.0, tick=self.ticks)
        if due and self.aero is not None and self.wants("lift"):
            out.lift = self.lift_distribution(H)
        r = self.current_readings()
        if r is not None:
            out.root_members, out.root_force, out.root_moment = (
                r.root_members, r.root_force, r.root_moment)
            out.imus, out.imu_specific_force, out.imu_angular_velocity = (
                r.imus, r.imu_specific_force, r.imu_angular_velocity)
            s = self.body_motion.get("imu")
            if s is not None and s.q is not None and len(r.imus):
                from ..viz.geometry import quaternions_from_axes
                nodes = [u.node for u in self.model.imus]
                # world <- body (held attitude) <- IMU node frame (columns w_x, w_y, w_z)
                out.imu_orientation = flight.quat_multiply(
                    s.q, quaternions_from_axes(H[nodes, 1:4]))
        return out

    # ------------------------------------------------------------ commands
    def pause(self, paused: bool) -> str:
        """Freeze (True) or resume (False) simulated time; outputs keep
        coming.  Returns ``paused`` or ``running``."""
        self.paused = bool(paused)
        return "paused" if self.paused else "running"

    def reset(self):
        """Back to the initial state at t = 0 (with ``start_static``: the
        static equilibrium under gravity, no loads); the held loads are
        kept.  Returns ``(success, message)``."""
        tr = self.transient
        tr.reset()
        if self.p["start_static"]:
            saved = tr.loads
            tr.loads = LoadSet()
            try:
                tr.solve_static()
            except SOLVER_ERRORS as exc:
                tr.reset()
                return False, f"reset to the undeformed state: {exc}"
            finally:
                tr.loads = saved
        self.solver_error = ""
        self._failed_version = None
        self._epoch_ns = None if not self.p["publish_clock"] else 0
        self._take_good()
        self._window.sim0 = self.t
        self._markers_next = 0
        n = len(self.point_loads) + len(self.distributed_loads)
        return True, f"reset to the initial state at t = 0; {n} load(s) kept"

    def solve_static(self):
        """Jump to the static equilibrium under the held loads, at rest.
        Returns ``(success, message)``; the message gives the static
        solution's own Newton iteration count.  On failure the state is
        unchanged."""
        self.apply_inputs()
        t0 = self.clock()
        try:
            res = self.transient.solve_static()
        except SOLVER_ERRORS as exc:
            return False, f"static solution failed, state unchanged: {exc}"
        failures = self.solver_failures
        self._check_state(self.clock())
        if self.solver_failures != failures:     # a non-finite "solution"
            return False, f"static solution failed: {self.solver_error}"
        self.solver_error = ""
        self._failed_version = None
        self._last_tick_at = None
        iters = getattr(res, "iterations", None)
        return True, (f"static equilibrium in {self.clock() - t0:.3f} s"
                      + (f", {iters} iterations" if iters is not None else ""))

    # ------------------------------------------------------------ parameters
    def set_params(self, changes: dict) -> bool:
        """Apply accepted run-time changes (already validated); returns True
        when the timer must be remade (rate_hz, realtime_factor or
        use_sim_time changed)."""
        retime = False
        for name, value in changes.items():
            old = self.p.get(name)
            self.p[name] = value
            if name in ("rate_hz", "realtime_factor", "use_sim_time") and old != value:
                retime = True
        return retime

    # ------------------------------------------------------------ diagnostics
    def diagnostics(self, now: float = None, rerun_dropped: int = 0) -> dict:
        """The diagnostics values over the current window (since the last
        :meth:`report`), keys as in docs/node.md; does not start a new
        window."""
        w = self._window
        now = self.clock() if now is None else now
        wall = max(now - w.t0, 1e-9)
        t = self.t
        sim_adv = t - w.sim0
        step_mean = w.step_sum / w.ticks if w.ticks else 0.0
        period = 1.0 / self.p["rate_hz"]
        return {
            "sim_time": t,
            "tick_rate_hz": w.ticks / wall,
            "real_time_factor": sim_adv / wall if sim_adv >= 0 else 0.0,
            "compute_real_time_factor": (period / step_mean) if step_mean > 0 else 0.0,
            "step_time_mean_ms": 1e3 * step_mean,
            "step_time_max_ms": 1e3 * w.step_max,
            "newton_iterations": self.last_iterations,
            "residual": self.last_residual,
            "constraint_violation": self.last_violation,
            "substeps_per_tick": self.last_substeps,
            "tick_overruns": self.overruns,
            "ticks_skipped": self.skipped,
            "rejected_messages": self.rejected,
            "solver_failures": self.solver_failures,
            "paused": self.paused,
            "active_point_loads": len(self.point_loads),
            "active_distributed_loads": len(self.distributed_loads),
            "solver_error": self.solver_error,
            "rerun_dropped": rerun_dropped,
            "model_file": self.model_file,
            "body_motion_held": "imu" in self.body_motion,
            "body_motion_timeouts": self.body_motion_timeouts,
            "active_nodal_loads": len(self._nodal_point_loads()),
            "air_velocity_held": "freestream" in self.inputs["air"],
            "active_flaps": len(self.inputs["flaps"]),
        }

    def report(self, now: float = None, rerun_dropped: int = 0) -> Report:
        """The diagnostics of the window since the last report, with its
        level (ERROR: a solver failure is held; WARN: overruns, skipped
        ticks or rejected messages in the window; else OK), and a new
        window started."""
        now = self.clock() if now is None else now
        vals = self.diagnostics(now, rerun_dropped)
        w = self._window
        new_rejects = self.rejected - self._reported_rejected
        self._reported_rejected = self.rejected
        if self.solver_error:
            level = "ERROR"
            msg = "solver failure, holding the last good state: " + self.solver_error[:200]
        elif w.overruns or w.skipped:
            level = "WARN"
            msg = (f"{w.overruns} tick overrun(s), {w.skipped} skipped tick(s) in the last "
                   "second")
        elif new_rejects:
            level = "WARN"
            msg = f"{new_rejects} message(s) rejected in the last second"
        else:
            level = "OK"
            msg = "paused" if self.paused else "running"
        self._window = _Window(now, self.t)
        return Report(level, msg, vals)

    def summary(self, now: float = None) -> str:
        """One line for the end of a run."""
        now = self.clock() if now is None else now
        tt, st = self.tick_times, self.step_times
        return (f"{self.ticks} ticks, simulated {self.t:.3f} s in {now - self.started:.3f} s "
                f"of wall time, tick overruns {self.overruns}, ticks skipped {self.skipped}, "
                f"rejected messages {self.rejected}, solver failures {self.solver_failures}, "
                f"step time mean {1e3 * self.step_total / max(self.steps_timed, 1):.2f} ms "
                f"per tick; tick time median {1e3 * tt.quantile(0.5):.3f} p99 "
                f"{1e3 * tt.quantile(0.99):.3f} max {1e3 * tt.max:.3f} ms, step time median "
                f"{1e3 * st.quantile(0.5):.3f} p99 {1e3 * st.quantile(0.99):.3f} max "
                f"{1e3 * st.max:.3f} ms")
