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
never be ahead of, and what the lag is measured against.  In lockstep
(:mod:`.lockstep`) neither decides anything: the samples drive the ticks
and give the stamps.

Held inputs
-----------
One :class:`~strainbeam_ros.node.inputs.HeldInputs` table per kind in
:attr:`WingSim.inputs`; any change bumps :attr:`WingSim.inputs_version`,
which the retry policy keys on.  Loads, ``nodal_loads`` and flaps time out
after ``load_timeout``; body motion (``body_imu``, ``body_accel``) and air
data after ``body_motion_timeout``.  Every message is checked first by the
pure functions of :mod:`~strainbeam_ros.node.inputs`.

Module layout: :mod:`.inputs` (input types and checks),
:mod:`.diagnostics` (histograms, report window, values and levels),
:mod:`.startup` (model and stepper from the parameters), :mod:`.stepper`
(the :class:`~strainbeam_ros.node.stepper.Stepper` protocol),
:mod:`.drive` (how held inputs reach the stepper), :mod:`.outputs`
(:class:`~strainbeam_ros.node.outputs.TickOutput`); this module is
:class:`WingSim` itself (tick, inputs, commands, outputs).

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
from typing import Callable, Optional

import numpy as np

from ..beam.loads import LoadSet
from ..errors import ModelError, SolverError
from . import flight
from .aircraft import ON_DEMAND, BodyOutputs
from .drive import StepperDrive
from .free_flight import FreeFlightCore
from .diagnostics import (Report, TimeHistogram, Window, diagnostics_values, report_level,
                          summary_line)
from .lockstep import LockstepCore
from .inputs import (REJECT_KINDS, HeldInputs, Rejected, Wrench, check_air_vector,
                     check_airspeed, check_body_accel, check_body_imu, check_flap,
                     check_nodal_loads, check_wrench)
from .outputs import TickOutput
from .params import RETRY_INTERVAL_S, StartupError
from .startup import make_transient, model_from_params
from .stepper import SOLVER_ERRORS, FlightStepper, Stepper


def _python_log(level, text, throttle=False):
    getattr(logging.getLogger("strainbeam_ros.wing_node"), level)(text)


# ---------------------------------------------------------------- the core
class WingSim(StepperDrive, LockstepCore, FreeFlightCore):
    """The simulation driven tick by tick.  See the module docstring.

    model: a Model; params: a complete, valid parameter dict (the node's
    parameters, ``node.params.defaults()`` plus changes; the core keeps
    this dict and reads run-time parameters from it on every tick);
    model_file: a label for diagnostics; gauges: the gauges read (default
    the model's); transient: the stepper, a
    :class:`~strainbeam_ros.node.stepper.Stepper` (default a new
    ``Transient``; tests pass fakes); clock, stamp_clock, log: see the
    module docstring (``log(level, text, throttle=False)``, level a logging
    method name).
    ``start_static`` is not applied here (see :meth:`from_params`).
    """

    def __init__(self, model, params: dict, *, model_file: str = "", gauges=None,
                 transient: Optional[Stepper] = None,
                 clock: Callable[[], float] = time.monotonic,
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
        self.transient: Stepper = transient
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
        #: readings, about a third of a solver step), ``"body_wrench"``
        #: (their sum) and ``"lift"`` (the strips' air loads for the
        #: markers); ``"inertia"`` and ``"added_mass"`` (node.aircraft, on
        #: demand).  Default: everything but the on-demand kinds.
        #: ``wing_node`` passes one that asks its publishers for subscribers
        #: (docs/node.md "Timing").
        self.wants: Callable[[str], bool] = lambda kind: kind not in ON_DEMAND
        #: body wrench, mass properties, added mass (node.aircraft)
        self.body_outputs = BodyOutputs(model)
        # the flight outputs of the last good state are not evaluated yet
        # (lazily, on the first tick that wants them)
        self._readings_due = False
        # air loads (a model with 'aero'): air data and gust (timeout
        # body_motion_timeout, like the body motion: flight data), flaps (held
        # like loads, load_timeout)
        self.inputs["air"] = HeldInputs("air", timeout_param="body_motion_timeout")
        self.inputs["flaps"] = HeldInputs("flaps")
        self.aero = transient.aero
        if self.aero is not None:
            self._air0 = self.aero.air        # the model file's air data
        self._air_version = None
        self._applied_version = self._loads_version
        # flight_mode free (node/free_flight.py): thrust and wind inputs, B's state
        self._init_free_flight()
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
        self._init_lockstep()
        self._last_tick_at = None
        self._epoch_ns = None
        self._markers_next = 0
        self._reported_rejected = 0
        self._take_good()
        self._window = Window(self.started, self.t)

    # ------------------------------------------------------------ creation
    @classmethod
    def from_params(cls, params: dict, **kw) -> "WingSim":
        """The core for a parameter set, as ``wing_node`` starts it: the
        parameters validated, the model file read (empty: the shipped
        default wing), ``damping`` and the extra ``gauges`` applied, and
        with ``start_static`` the static equilibrium under gravity.  Raises
        :class:`StartupError` with one line for anything wrong.  ``kw``: as
        for the constructor (clock, stamp_clock, log, transient)."""
        model, model_file, gauges = model_from_params(params)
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
        if sim.free and (params["start_trimmed"] or params["start_state"]):
            sim.start_trimmed()
        return sim

    # ------------------------------------------------------------ state
    def _take_good(self):
        tr = self.transient
        self.state = (tr.t, tr.H, tr.eps)
        self._readings_due = True
        self._take_flight()

    @property
    def has_flight_outputs(self) -> bool:
        """The stepper gives root wrench and IMU readings (a
        :class:`~strainbeam_ros.node.stepper.FlightStepper`; test fakes are not)."""
        tr = self.transient     # a Protocol's isinstance is slow: once per stepper
        if getattr(self, "_flight_checked", (None,))[0] is not tr:
            self._flight_checked = (tr, isinstance(tr, FlightStepper))
        return self._flight_checked[1]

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
        steppers that are no FlightStepper (test fakes) give none.  A failure
        keeps the previous readings (they go with the last good state).
        Evaluated lazily (:meth:`current_readings`): the transient holds the
        last good state until the next step, and ticks that publish no
        flight output skip the evaluation."""
        tr = self.transient
        if not self.has_flight_outputs:
            return
        try:
            r = tr.outputs()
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
                   if k not in ("body_motion", "air", "flaps", "thrust", "wind"))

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
                         now: float = None, stamp_ns: int = None) -> Optional[str]:
        """A ``body_imu`` message: angular velocity [rad/s] and specific
        force [m/s^2] (IMU convention: +9.81 up at rest) in the ``body_axes``
        parameter's axes, ``header.frame_id`` (empty, ``frame_id``, or with
        FRD also ``<frame_id>_frd``), the attitude (x, y, z, w) or None
        (orientation_covariance[0] == -1), its header stamp [s] (0: none,
        the receive clock is used).  Held until replaced or
        ``body_motion_timeout``.  ``stamp_ns``: the same stamp in integer
        nanoseconds (exact; echoed as the tick's input stamp), None: from
        ``stamp``.  Returns None or the reason it was rejected
        (counted; checks: :func:`~strainbeam_ros.node.inputs.check_body_imu`)."""
        axes = self.p["body_axes"]
        try:
            self._refuse_in_free()
            w, f, q = check_body_imu(angular_velocity, specific_force, orientation, frame,
                                     self.p)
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
        self.body_stamp_ns = (int(stamp_ns) if stamp_ns is not None
                              else int(round(stamp * 1e9)) if stamp else None)
        return None

    def receive_body_accel(self, angular_acceleration, frame: str = "",
                           now: float = None) -> Optional[str]:
        """A ``body_accel`` message's angular part [rad/s^2] (``body_axes``
        axes, frame rule as body_imu): used instead of the differentiated
        IMU rate while held (``body_motion_timeout``).  Returns None or the
        reason it was rejected (counted)."""
        try:
            self._refuse_in_free()
            a = check_body_accel(angular_acceleration, frame, self.p)
        except Rejected as exc:
            return self._reject(exc)
        self.body_motion.put("accel", flight.to_flu(a, self.p["body_axes"]),
                             self.clock() if now is None else now, same=np.array_equal)
        return None

    def receive_nodal_loads(self, data, sizes, offset: int = 0,
                            now: float = None) -> Optional[str]:
        """A ``nodal_loads`` Float64MultiArray: ``data``, its layout dim
        ``sizes`` and ``data_offset``; node x 6 (fx fy fz [N], mx my mz
        [N m] per node, body frame, dead).  All zero removes it; held until
        replaced or ``load_timeout``.  Each node's force and moment are
        checked against max_force and max_moment.  Returns None or the
        reason it was rejected (counted)."""
        try:
            a = check_nodal_loads(data, sizes, offset, self.model.n_nodes,
                                  self.p["max_force"], self.p["max_moment"])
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

    def receive_air_velocity(self, velocity, frame: str = "",
                             now: float = None) -> Optional[str]:
        """An ``air_velocity`` message's linear part: the body's velocity
        relative to the air [m/s] (``body_axes`` axes, frame rule as
        body_imu; e.g. (25, 0, 0) in level flight), so the freestream of the
        air loads is its negative.  Held until ``body_motion_timeout``, then
        back to the model's freestream.  Returns None or the reason it was
        rejected (counted)."""
        try:
            self._no_aero()
            self._refuse_in_free()
            v = check_air_vector(velocity, frame, "air velocity", self.p)
            check_airspeed(v, self.p["min_airspeed"])
        except Rejected as exc:
            return self._reject(exc)
        self.inputs["air"].put("freestream", -v, self.clock() if now is None else now,
                               same=np.array_equal)
        return None

    def receive_gust(self, velocity, frame: str = "", now: float = None) -> Optional[str]:
        """A ``gust`` message: gust velocity [m/s] (air velocity added to the
        freestream, uniform over the wing; ``body_axes`` axes).  Zero
        removes it; held until ``body_motion_timeout``.  In free flight: a
        world-frame gust (:meth:`receive_free_gust`)."""
        if self.free:
            return self.receive_free_gust(velocity, frame, now)
        try:
            self._no_aero()
            v = check_air_vector(velocity, frame, "gust", self.p)
            V0 = self.inputs["air"].get("freestream")
            V0 = self._air0.velocity if V0 is None else V0
            if np.any(v):
                check_airspeed(np.asarray(V0, float) + v, self.p["min_airspeed"], gust=True)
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
            d = check_flap(name, delta, self.aero.flap_names, self.p["max_flap_deflection"])
        except Rejected as exc:
            return self._reject(exc)
        self.inputs["flaps"].put(name, d, self.clock() if now is None else now)
        return None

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
        run ahead of the clock and never go back; after ticks held (paused,
        a solver failure) the first tick that advances starts the epoch
        afresh, so a deliberate hold is not lag.  With ``publish_clock``:
        t from 0 (the /clock the node itself publishes).  In lockstep: the
        sample's stamp plus one tick.  Records the lag (clock - stamp)."""
        if self.lockstep and self._ls_out_ns is not None:
            self._lag_ns = 0          # driven by the samples (docs/node.md)
            return self._ls_out_ns
        t_ns = int(round(t * 1e9))
        if self.p["publish_clock"]:
            self._epoch_ns = 0
            self._lag_ns = 0
        else:
            cand = int(self.stamp_clock()) - t_ns
            if self._epoch_ns is None or cand < self._epoch_ns:
                self._epoch_ns = cand
            self._lag_ns = cand - self._epoch_ns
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
        # an external clock, or the samples in lockstep, set their own pace
        timed = not self.p["use_sim_time"] and not self.lockstep
        period_wall = self.timer_period()
        if self._last_tick_at is not None and timed:
            missed = int((now - self._last_tick_at) / period_wall + 0.5) - 1
            if missed > 0:
                self.skipped += missed
                self._window.skipped += missed
        self._last_tick_at = now
        self.apply_inputs(now)
        self.tick_input_ns = self.body_stamp_ns if "imu" in self.body_motion else None
        step_time = 0.0
        advanced = 0.0
        # after a failure: retry only with changed inputs, and at most once
        # per RETRY_INTERVAL_S (a failing retry costs up to 31 substeps; a
        # load stream changing every tick must not turn the node into one
        # long retry); in lockstep every sample is a retry (deterministic)
        blocked = bool(self.flight_hold) or (bool(self.solver_error) and not self.lockstep and (
            self._failed_version == self.inputs_version
            or now - self._failed_at < RETRY_INTERVAL_S))
        stepped = not self.paused and not blocked
        if stepped:
            step_time, advanced = self._advance(now)
        if advanced <= 0.0:
            self._held_stamps = True
        elif self._held_stamps:           # resumed: the stamps follow the clock again
            self._held_stamps = False
            if not self.lockstep:
                self._epoch_ns = None
        out = self.outputs()
        out.advanced = advanced
        self.note_lag(out)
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
        n, h = self.substeps()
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
        st = tr.stats or {}
        self.last_iterations = st.get("iterations", 0)
        self.last_residual = st.get("residual", 0.0)
        self.last_violation = st.get("constraint_violation", 0.0)
        self.last_substeps = n * max(1, int(st.get("substeps", 1) or 1))
        self._check_state(now)
        return step_time, self.t - t_before

    def _check_state(self, now):
        tr = self.transient
        if self.free:          # below ground or diverged: hold (node/free_flight.py)
            return self._check_free_state(now)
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
            advanced=0.0, tick=self.ticks, input_stamp_ns=self.tick_input_ns)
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
                from ..beam.quaternion import quat_multiply, quaternions_from_axes
                nodes = [u.node for u in self.model.imus]
                # world <- body (held attitude) <- IMU node frame (columns w_x, w_y, w_z)
                out.imu_orientation = quat_multiply(
                    s.q, quaternions_from_axes(H[nodes, 1:4]))
        self.body_outputs.fill(self, out, r)
        self.fill_flight(out, r)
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
        kept.  Returns ``(success, message)``.  In free flight: the start
        state (node/free_flight.py ``reset_free``)."""
        if self.free:
            return self.reset_free()
        tr = self.transient
        tr.reset()
        if self.p["start_static"]:
            saved = tr.loads
            tr.set_inputs(loads=LoadSet())
            try:
                tr.solve_static()
            except SOLVER_ERRORS as exc:
                tr.reset()
                return False, f"reset to the undeformed state: {exc}"
            finally:
                tr.set_inputs(loads=saved)      # from the next step on
        self.solver_error = ""
        self._failed_version = None
        self._epoch_ns = None if not self.p["publish_clock"] else 0
        self._take_good()
        self._window.sim0 = self.t
        self._markers_next = 0
        self.body_outputs.again()
        n = len(self.point_loads) + len(self.distributed_loads)
        return True, f"reset to the initial state at t = 0; {n} load(s) kept"

    def solve_static(self):
        """Jump to the static equilibrium under the held loads, at rest.
        Returns ``(success, message)``; the message gives the static
        solution's own Newton iteration count.  On failure the state is
        unchanged."""
        if self.free:
            return False, "flight_mode free: no static equilibrium of a free aircraft; use ~/trim"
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
        self.body_outputs.again()
        return True, (f"static equilibrium in {self.clock() - t0:.3f} s, "
                      f"{res.iterations} iterations")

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
        return diagnostics_values(self, self.clock() if now is None else now, rerun_dropped)

    def report(self, now: float = None, rerun_dropped: int = 0) -> Report:
        """The diagnostics of the window since the last report, with its
        level (ERROR: a solver failure is held; WARN: overruns, skipped
        ticks or rejected messages in the window; else OK), and a new
        window started."""
        now = self.clock() if now is None else now
        vals = self.diagnostics(now, rerun_dropped)
        new_rejects = self.rejected - self._reported_rejected
        self._reported_rejected = self.rejected
        level, msg = report_level(
            self._window, self.solver_error, new_rejects, self.paused, lag=self.lag_s,
            period=1.0 / self.p["rate_hz"], lag_error=self.p["lag_error_s"],
            clock="/clock" if self.p["use_sim_time"] else "wall",
            silence=self.lockstep_silence(now), silence_timeout=self.p["lockstep_timeout"])
        self._window = Window(now, self.t)
        return Report(level, msg, vals)

    def summary(self, now: float = None) -> str:
        """One line for the end of a run."""
        return summary_line(self, self.clock() if now is None else now)
