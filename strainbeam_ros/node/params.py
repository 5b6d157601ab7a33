"""Parameters of ``wing_node``: one table of names, defaults, descriptions,
ranges and checks.

Plain Python (no rclpy import), so the checks can be tested and reused
without a ROS graph.  Each :class:`Param` row is the single source of a
parameter: ``validate`` checks against it, ``wing_node`` makes its ROS
``ParameterDescriptor`` (description, read-only flag, range) from it and
``wing_node --help`` prints it.  ``validate`` returns every problem of a
complete parameter set; the node refuses to start (or refuses a change at
run time) with those reasons.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Callable, Optional

from .common import topic_token  # noqa: F401  (re-exported: older callers import it here)

NODE_NAME = "wing_node"
#: most solver steps one tick may take (rate_hz * dt >= 1 / MAX_SUBSTEPS)
MAX_SUBSTEPS = 100
#: seconds (of the core's clock) between solver retries while a failure is held
RETRY_INTERVAL_S = 1.0
#: rerun_mode values (the same tuple as viz.rerun_mirror.MODES; kept here so
#: that checking a parameter never imports the mirror module; a test pins
#: that the two agree)
RERUN_MODES = ("off", "spawn", "connect", "save", "serve")
#: executor values: rclpy's SingleThreadedExecutor, or its experimental
#: EventsExecutor (C++; spun from the main thread, as wing_node's run() does)
EXECUTORS = ("single", "events")
#: body_axes values: REP-103 FLU (x forward, y left, z up) or FRD (x
#: forward, y right, z down: PX4, ArduPilot)
BODY_AXES = ("FLU", "FRD")
#: lockstep_topic values: '' (off: the timer drives the ticks) or the
#: body-motion input whose every sample drives one tick (docs/node.md
#: "Lockstep with a flight stack")
LOCKSTEP_TOPICS = ("", "body_imu", "body_imu+body_accel")
#: flight_mode values: B's motion prescribed (body_imu / body_accel, or at
#: rest) or solved with the strains (the model's free_flight block)
FLIGHT_MODES = ("prescribed", "free")


class StartupError(Exception):
    """A bad parameter, model or sink at start-up: one line, exit code 2."""


def _finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class Param:
    """One parameter of ``wing_node``.

    default: its value when not given, and so its ROS type (``None``: a
    string array without a default); runtime: may be changed while the
    node runs (else read-only); lo, hi: the accepted closed range
    ``[lo, hi]`` (``lo_open``: ``(lo, hi]``), ``None`` for no range; check:
    a further check ``value -> reason or None``; dynamic_typing: the ROS
    parameter accepts any type (``rerun_mode``: ``-p rerun_mode:=off``
    arrives as the YAML boolean false)."""

    name: str
    default: object
    description: str
    runtime: bool
    lo: Optional[float] = None
    hi: Optional[float] = None
    lo_open: bool = False
    check: Optional[Callable[[object], Optional[str]]] = None
    dynamic_typing: bool = False

    def problem(self, value) -> Optional[str]:
        """Why ``value`` is not acceptable, or None."""
        if isinstance(self.default, float) and not _finite(value):
            # doubles are declared with dynamic typing (integers accepted):
            # a string or a boolean must not slip through
            return f"must be a finite number, got {value!r}"
        if self.lo is not None or self.hi is not None:
            if not _finite(value):
                return "must be a finite number"
            lo = -math.inf if self.lo is None else self.lo
            hi = math.inf if self.hi is None else self.hi
            if (value <= lo if self.lo_open else value < lo) or value > hi:
                return (f"must be in {'(' if self.lo_open else '['}{lo:g}, {hi:g}], "
                        f"got {value:g}")
        if self.check is not None:
            return self.check(value)
        return None

    @property
    def ros_range(self):
        """``(lo, hi)`` when the range can be a ROS descriptor range (closed
        and finite, on a double or integer parameter), else None."""
        if (self.lo is None or self.hi is None or self.lo_open
                or not (math.isfinite(self.lo) and math.isfinite(self.hi))
                or isinstance(self.default, bool)
                or not isinstance(self.default, (int, float))):
            return None
        return (self.lo, self.hi)


def _frame(v):
    if not v or v != v.strip() or v.startswith("/") or " " in v:
        return f"must be a non-empty frame name without spaces or a leading '/', got '{v}'"
    return None


def _rerun_mode(v):
    if not isinstance(v, str) or v not in RERUN_MODES:
        return f"must be one of {', '.join(RERUN_MODES)}, got '{v}'"
    return None


def _rerun_url(v):
    if v != v.strip() or " " in v:
        return f"must not contain spaces, got '{v}'"
    return None


def _body_axes(v):
    if v not in BODY_AXES:
        return f"must be one of {', '.join(BODY_AXES)}, got '{v}'"
    return None


def _executor(v):
    if v not in EXECUTORS:
        return f"must be one of {', '.join(EXECUTORS)}, got '{v}'"
    return None


def _lockstep_topic(v):
    if v not in LOCKSTEP_TOPICS:
        return (f"must be one of '', {', '.join(t for t in LOCKSTEP_TOPICS if t)} "
                f"('' = off), got '{v}'")
    return None


def _flight_mode(v):
    if v not in FLIGHT_MODES:
        return f"must be one of {', '.join(FLIGHT_MODES)}, got '{v}'"
    return None


def _names(v):
    for i, n in enumerate(v or []):
        if not isinstance(n, str) or not n.strip() or n != n.strip():
            return f"entry {i} {n!r} must be a non-empty name without surrounding spaces"
    return None


def _finite_number(v):
    return None if _finite(v) else "must be a finite number"


def _point(v):
    if (not isinstance(v, (list, tuple)) or len(v) != 3
            or not all(_finite(x) for x in v)):
        return f"must be three finite numbers [x, y, z] (m), got {v!r}"
    return None


def _gauges(v):
    for i, g in enumerate(v or []):
        parts = g.split()
        if len(parts) != 5:
            return f"entry {i} '{g}' must be 'name member s y z'"
        try:
            vals = [float(x) for x in parts[2:]]
        except ValueError:
            return f"entry {i} '{g}': s, y and z must be numbers"
        if not all(math.isfinite(x) for x in vals):
            return f"entry {i} '{g}': s, y and z must be finite"
    return None


INF = math.inf

#: The parameter table (order: as listed by --help and docs/node.md).
TABLE = [
    Param("model_file", "",
          "Model YAML (strainbeam format). Empty: the shipped default wing "
          "config/hale_wing.yaml from the package's share folder; a relative path not in "
          "the working directory is looked up in the package's config folder "
          "(model_file:=hale_aircraft.yaml).", False),
    Param("rate_hz", 100.0,
          "Tick rate [Hz]: outputs are published and 1/rate_hz of simulated time "
          "is advanced per tick. 1 .. 2000.", True, lo=1.0, hi=2000.0),
    Param("dt", 0.0025,
          "Largest solver step [s]; a tick is split into ceil((1/rate_hz)/dt) equal "
          "substeps. 1e-5 .. 0.1.", True, lo=1e-5, hi=0.1),
    Param("rho_inf", 0.9,
          "Generalized-alpha spectral radius at infinite frequency, 0 .. 1 "
          "(1 = no numerical dissipation).", False, lo=0.0, hi=1.0),
    Param("frame_id", "base_link",
          "Body frame of the model: frame of poses, markers and dead loads. "
          "Follower loads use '<frame_id>/<station>' or '<frame_id>/<member>'.", False,
          check=_frame),
    Param("load_timeout", 0.0,
          "Seconds (wall clock) after which a load that was not renewed is dropped; "
          "0 holds every load until replaced.", True, lo=0.0, hi=INF),
    Param("publish_clock", False,
          "Publish /clock from simulated time and run in lockstep at "
          "realtime_factor (incompatible with use_sim_time).", False),
    Param("realtime_factor", 1.0,
          "Simulated seconds per wall second. Above 1 only with publish_clock "
          "(the simulated clock never runs ahead of wall time otherwise). 1e-3 .. 1000.",
          True, lo=1e-3, hi=1000.0),
    Param("rerun_mode", "off",
          "Mirror into rerun: off | spawn | connect | save | serve (needs rerun-sdk).", False,
          check=_rerun_mode, dynamic_typing=True),
    Param("rerun_url", "",
          "connect: gRPC URL of the viewer (default rerun+http://127.0.0.1:9876/proxy); "
          "serve: address to bind, host:port (default 127.0.0.1:9876).", False,
          check=_rerun_url),
    Param("rerun_path", "",
          "save: .rrd file to write (default ./strainbeam_<date>-<time>.rrd).", False),
    Param("damping", -1.0,
          "Override of the stiffness-proportional damping alpha [s] of every "
          "section; negative keeps the model's values.", False, check=_finite_number),
    Param("max_force", 1.0e6,
          "Largest accepted force magnitude [N; N/m for distributed loads]; "
          "larger messages are rejected and counted.", True, lo=0.0, hi=INF, lo_open=True),
    Param("max_moment", 1.0e6,
          "Largest accepted moment magnitude [N m; N m/m for distributed loads].", True,
          lo=0.0, hi=INF, lo_open=True),
    Param("gauge_noise", 0.0,
          "Standard deviation of white noise added to every gauge reading [strain].", True,
          lo=0.0, hi=INF),
    Param("gauge_bias", 0.0, "Constant bias added to every gauge reading [strain].", True,
          check=_finite_number),
    Param("gauge_seed", 0, "Seed of the gauge noise; 0 draws a fresh seed.", False,
          check=lambda v: None if v >= 0 else "must be >= 0"),
    Param("gauges", None,
          "Extra virtual gauges besides the model's, each 'name member s y z' "
          "(s arc length on a node [m], y and z the surface point [m]).", False,
          check=_gauges),
    Param("markers_rate_hz", 20.0,
          "Rate of the RViz markers [Hz], at most rate_hz; 0 disables them.", True,
          lo=0.0, hi=2000.0),
    Param("start_static", False,
          "Start (and reset) at the static equilibrium under gravity instead of the "
          "undeformed state at rest.", False),
    Param("stop_after", 0.0,
          "Exit cleanly once simulated time reaches this many seconds; 0 runs forever.",
          True, lo=0.0, hi=INF),
    Param("newton_tol", 1.0e-6, "Relative residual tolerance of the transient solver's Newton "
          "iterations (see Transient).", False, lo=0.0, hi=1.0, lo_open=True),
    Param("newton_max_iter", 12, "Newton iterations per step before the solver retries "
          "with substeps.", False, lo=1, hi=1000),
    # flight-stack coupling (docs/node.md, "Flight stack")
    Param("body_motion_timeout", 0.5,
          "Seconds (wall clock) after which body motion from body_imu / body_accel that "
          "was not renewed is dropped: back to the model's gravity and no motion, with a "
          "warning; 0 holds the last message forever.", True, lo=0.0, hi=INF),
    Param("body_axes", "FLU",
          "Body axes of body_imu and body_accel: FLU (REP-103: x forward, y left, z up) or "
          "FRD (x forward, y right, z down, as PX4 and ArduPilot use); FRD vectors are "
          "converted with (x, -y, -z), an FRD orientation (NED world) to FLU in an ENU "
          "world.", False, check=_body_axes),
    Param("body_accel_tau", 0.02,
          "Time constant [s] of the first-order low-pass on the finite difference of the "
          "body_imu angular velocity that gives the angular acceleration when no "
          "body_accel is held; 0: the raw difference.", True, lo=0.0, hi=10.0),
    Param("max_angular_velocity", 50.0,
          "Largest accepted |angular velocity| on body_imu [rad/s]; larger messages are "
          "rejected and counted.", True, lo=0.0, hi=INF, lo_open=True),
    Param("max_angular_acceleration", 1.0e3,
          "Largest accepted |angular acceleration| on body_accel [rad/s^2].", True,
          lo=0.0, hi=INF, lo_open=True),
    # aeroelastic models (docs/node.md, "Air loads")
    Param("air_density", -1.0,
          "Air density [kg/m^3] of a model with 'aero'; negative keeps the model's.", True,
          check=_finite_number),
    Param("max_airspeed", 200.0,
          "Largest accepted |velocity| on air_velocity and gust [m/s].", True,
          lo=0.0, hi=INF, lo_open=True),
    Param("min_airspeed", 1.0,
          "Smallest accepted airspeed [m/s]: air_velocity below it, or a gust that would "
          "leave less than it with the freestream, is rejected (strip theory needs flow).",
          True, lo=0.0, hi=INF),
    Param("max_flap_deflection", 0.6,
          "Largest accepted |deflection| on flaps/<name> [rad].", True,
          lo=0.0, hi=INF, lo_open=True),
    Param("max_specific_force", 500.0,
          "Largest accepted |specific force| on body_imu [m/s^2] (about 50 g).", True,
          lo=0.0, hi=INF, lo_open=True),
    # lockstep and lag (docs/node.md, "Lockstep with a flight stack", "Diagnostics")
    Param("lockstep_topic", "",
          "Lockstep with a flight stack: '' (off: the timer drives the ticks) or body_imu "
          "(every body_imu sample is the body state of the next tick: the node advances "
          "exactly 1/rate_hz per sample, publishes that tick's outputs stamped with the "
          "sample's stamp plus 1/rate_hz and waits for the next; the subscription is "
          "reliable and keeps every sample; no timer, no wall-clock or /clock dependence); "
          "body_imu+body_accel: each tick also takes the body_accel of the same stamp "
          "(the angular acceleration, instead of the differentiated rate).",
          False, check=_lockstep_topic),
    Param("lockstep_timeout", 1.0,
          "Lockstep: seconds (wall clock) without a sample after which diagnostics report "
          "the flight stack as silent (WARN; the node keeps serving and never blocks); "
          "0 disables the report.", True, lo=0.0, hi=INF),
    Param("lag_error_s", 1.0,
          "Diagnostics go ERROR when the outputs' time is more than this many seconds "
          "behind the clock that drives the node (wall clock, or /clock under "
          "use_sim_time); WARN above one tick.", True, lo=0.0, hi=INF, lo_open=True),
    # real-time headroom (docs/node.md, "Timing")
    Param("executor", "single",
          "Executor that spins the node: single (rclpy's SingleThreadedExecutor) or events "
          "(rclpy's experimental EventsExecutor: about 0.1 ms of CPU per wake-up against "
          "0.7 ms here, for rate_hz of several hundred Hz and more).", False, check=_executor),
    Param("realtime_priority", 0,
          "0: the default scheduler. 1-99: the process's spinning thread (and the "
          "executor's) runs SCHED_FIFO at this priority, so that other processes on its "
          "core no longer delay its ticks (needs CAP_SYS_NICE or an rtprio limit; refused "
          "with a warning otherwise).", False, lo=0, hi=99),
    # the aircraft in one node: body wrench, mass properties, added mass
    # (docs/node.md "Aircraft: body wrench and inertia")
    Param("wrench_reference", [0.0, 0.0, 0.0],
          "Point [m, body frame] about which body_wrench (the whole model's wrench on the "
          "body) and the whole model's added_mass are given; default B's origin.", True,
          check=_point, dynamic_typing=True),
    Param("mass_properties_period", 1.0,
          "Seconds (rate_hz ticks) between inertia and inertia/<member> messages (mass, "
          "centre of mass, inertia at the current shape), computed only while subscribed; "
          "0: once, on the first tick with a subscriber and after reset / solve_static.",
          True, lo=0.0, hi=INF),
    Param("added_mass_period", 0.0,
          "Seconds (rate_hz ticks) between added_mass and added_mass/<member> messages "
          "(one-exchange added mass, a tentative step and 12 solves: that tick overruns), "
          "computed only while subscribed; 0: once, on the first tick with a subscriber "
          "and after reset / solve_static.", True, lo=0.0, hi=INF),
]
# free flight (issue 17; docs/node.md "Free flight"): the node is the vehicle
TABLE += [
    Param("flight_mode", "prescribed",
          "prescribed: B's motion is given (at rest, or body_imu / body_accel from a flight "
          "stack); free: B flies, solved with the strains (needs a model with a "
          "'free_flight' block): inputs thrust/<name>, wind, gust, flaps/<name>; outputs "
          "odom and imu/body.", False, check=_flight_mode),
    Param("start_trimmed", False,
          "free: start (and reset) in trimmed level flight at trim_speed (the model's "
          "trim with trim_controls and every thruster) instead of the model file's "
          "free_flight initial state.", False),
    Param("start_state", "",
          "free: start (and reset) from this trim state file (written by strainbeam trim "
          "--out, TrimResult.save) instead of the model file's initial state; its flaps and "
          "thrust become the baseline.", False),
    Param("trim_speed", 0.0,
          "free: airspeed of the trim [m/s] (start_trimmed and ~/trim); 0: the speed of the "
          "model's initial state (its freestream).", True, lo=0.0, hi=INF),
    Param("trim_controls", None,
          "free: flaps the trim may move (e.g. [elevator]); empty: the trim's default.",
          False, check=_names),
    Param("ground_altitude", 0.0,
          "free: world altitude [m] (up, in the odom frame) below which B's origin or any "
          "node is on the ground: the node holds the last good state and reports ERROR "
          "until ~/reset or ~/trim.", True, check=_finite_number),
]
BY_NAME = {p.name: p for p in TABLE}
#: (name, default, description, runtime) rows, as before the table existed
PARAMS = [(p.name, p.default, p.description, p.runtime) for p in TABLE]
PARAM_NAMES = [p.name for p in TABLE]
RUNTIME = {p.name for p in TABLE if p.runtime}
VALIDATORS = {p.name: p.problem for p in TABLE}
#: parameters whose value is a double (or a double array): an integer is
#: accepted for them (``-p rate_hz:=100``, ``dt: 1`` in a params file) and
#: coerced by :func:`coerce`; the node declares them with dynamic typing
#: (ROS refuses an integer for a parameter declared as a double) and the
#: table's checks refuse anything that is not a number
DOUBLES = {p.name for p in TABLE
           if isinstance(p.default, float)
           or (isinstance(p.default, list) and p.default
               and all(isinstance(x, float) for x in p.default))}


def coerce(name: str, value):
    """``value`` of parameter ``name`` with integers turned into doubles
    where the parameter is a double (or a double array); anything else
    unchanged (booleans are not numbers: the checks refuse them)."""
    if name not in DOUBLES:
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, (list, tuple)):
        return [float(x) if isinstance(x, int) and not isinstance(x, bool) else x
                for x in value]
    return value


def did_you_mean(name: str, known) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``known`` (difflib), or
    ``''``."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def params_file_mentions(name: str, argv) -> list:
    """The ``--params-file`` files of the ROS arguments ``argv`` (a node's
    command line) whose ``ros__parameters`` give ``name``, in order (to
    say where an unknown parameter came from).  Unreadable files are
    skipped (rcl has read them already)."""
    files, args = [], list(argv or [])
    for i, a in enumerate(args[:-1]):
        if a == "--params-file":
            files.append(args[i + 1])
    out = []
    for f in files:
        try:
            import yaml
            with open(f) as fh:
                data = yaml.safe_load(fh)
        except Exception:
            continue
        if not isinstance(data, dict):
            continue
        for node in data.values():
            if (isinstance(node, dict) and isinstance(node.get("ros__parameters"), dict)
                    and name in node["ros__parameters"]):
                out.append(f)
                break
    return out


def unknown_parameters(given, known, argv=None) -> list:
    """One line per name of ``given`` (the parameter overrides a node got:
    command line, params files, launch) that is not in ``known`` (its
    declared parameters) nor a ``qos_overrides.`` entry: where it came from
    (the params file(s) naming it, else the command line) and the closest
    known name.  Empty when every name is known."""
    out = []
    for name in given:
        if name in known or name.startswith("qos_overrides."):
            continue
        files = params_file_mentions(name, argv)
        where = f"in params file {', '.join(files)}" if files else "given to the node"
        out.append(f"unknown parameter '{name}' {where}{did_you_mean(name, known)}")
    return out


def defaults() -> dict:
    """Every parameter at its default (string arrays without one, e.g.
    ``gauges``: ``[]``), plus
    ``use_sim_time: False``: a complete, valid parameter set."""
    out = {p.name: (list(p.default) if isinstance(p.default, list) else p.default)
           for p in TABLE}
    for p in TABLE:                    # string arrays without a default
        if p.default is None:
            out[p.name] = []
    out["use_sim_time"] = False
    return out


def validate(values: dict) -> list:
    """Problems of a complete parameter set as ``["name: reason", ...]``
    (single values and combinations).  ``values`` also holds
    ``use_sim_time``."""
    errors = []
    for p in TABLE:
        if p.name in values:
            reason = p.problem(coerce(p.name, values[p.name]))
            if reason:
                errors.append(f"{p.name}: {reason}")
    if values.get("publish_clock") and values.get("use_sim_time"):
        errors.append("publish_clock: cannot publish /clock while use_sim_time is true "
                      "(the node would wait for its own clock)")
    if values.get("rerun_mode") == "serve" and values.get("rerun_url"):
        # rerun_mirror imports rerun only when a mirror is made: this import
        # is cheap and loads no rerun (test/test_layout.py pins it)
        from ..viz.rerun_mirror import parse_serve_address
        try:
            parse_serve_address(values["rerun_url"])
        except ValueError as exc:
            errors.append(f"rerun_url: {exc}")
    rate, dt = values.get("rate_hz"), values.get("dt")
    if _finite(rate) and _finite(dt) and rate > 0 and dt > 0 and 1.0 / (rate * dt) > MAX_SUBSTEPS:
        errors.append(f"dt: {dt:g} s makes {math.ceil(1.0 / (rate * dt))} solver steps per "
                      f"tick at rate_hz {rate:g}; at most {MAX_SUBSTEPS} (raise dt or rate_hz)")
    if values.get("lockstep_topic") and values.get("publish_clock"):
        errors.append("lockstep_topic: lockstep follows the flight stack's samples; it "
                      "cannot also publish /clock (publish_clock: false)")
    if values.get("start_trimmed") and values.get("flight_mode") != "free":
        errors.append("start_trimmed: needs flight_mode free (a trim is a state of the "
                      "free aircraft)")
    if values.get("start_state") and (values.get("flight_mode") != "free"
                                      or values.get("start_trimmed")):
        errors.append("start_state: needs flight_mode free and start_trimmed false (one "
                      "start state)")
    if values.get("lockstep_topic") and values.get("flight_mode") == "free":
        errors.append("lockstep_topic: in flight_mode free the node is the vehicle (no "
                      "body_imu to follow); lockstep_topic must be ''")
    if values.get("start_static") and values.get("flight_mode") == "free":
        errors.append("start_static: a free aircraft has no static equilibrium under gravity; "
                      "use start_trimmed")
    rtf = values.get("realtime_factor", 1.0)
    if _finite(rtf) and rtf > 1.0 and not values.get("publish_clock"):
        errors.append(f"realtime_factor: {rtf:g} > 1 needs publish_clock: true "
                      "(without lockstep the simulated clock never runs ahead of wall time)")
    return errors


def check_change(current: dict, changes: dict):
    """Why a run-time change ``{name: value}`` of the parameters in
    ``current`` is refused (read-only parameter, or what :func:`validate`
    says of the result), or None.  Names outside the table other than
    ``use_sim_time`` are not ours and are ignored."""
    values = dict(current)
    for name, value in changes.items():
        if name == "use_sim_time":
            values[name] = bool(value)
            continue
        if name not in BY_NAME:
            continue
        if not BY_NAME[name].runtime:
            return f"{name} is read-only at run time; restart the node"
        values[name] = value
    errs = validate(values)
    return "; ".join(errs) if errs else None
