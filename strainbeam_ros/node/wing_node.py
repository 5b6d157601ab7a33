"""ROS 2 node ``wing_node``: the strain-based beam solver at a fixed rate.

The ROS adapter only: :class:`strainbeam_ros.node.sim.WingSim` holds the
simulation (held loads, retry policy, pause/reset/static, gauges, stamps,
counters, diagnostics values); this node declares the parameters, turns
wrench messages into calls of the core, runs the timer and publishes what
each tick returns.  See ``docs/node.md`` for topics, parameters, services,
frames and QoS.

Timing
------
A timer fires every ``1 / rate_hz`` seconds of wall time (steady clock;
the node's ROS clock when ``use_sim_time`` is true; ``1 / (rate_hz *
realtime_factor)`` in ``publish_clock`` lockstep).  Each tick advances the
simulation by exactly ``1 / rate_hz`` in ``ceil(period / dt)`` equal
substeps of at most ``dt``.  A tick whose work takes longer than its wall
period is counted (``tick_overruns``); ticks the timer then skips are
counted (``ticks_skipped``) and never replayed, so simulated time falls
behind wall time rather than running ahead of it (diagnostics report the
lag).  With ``lockstep_topic: body_imu`` there is no tick timer: each
sample runs one tick in its callback (docs/node.md "Lockstep with a
flight stack"; tentative steps on ``tentative/body_imu``).
"""

from __future__ import annotations

import gc
import os
import sys
import time

# One BLAS thread unless the user says otherwise (set before numpy loads):
# the solver's matrices are small (a few hundred rows), and OpenBLAS's
# second thread only spins against the executor and DDS threads. Measured
# here: a joined-beam step 13 ms with one thread against 23-35 ms with two;
# no difference on the default wing.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import (AccelStamped, InertiaStamped, PoseArray,  # noqa: E402
                               TwistStamped, Vector3Stamped, WrenchStamped)
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,  # noqa: E402
                                ParameterDescriptor, SetParametersResult)
from rclpy.clock import Clock, ClockType  # noqa: E402
from rclpy.exceptions import (InvalidParameterTypeException,  # noqa: E402
                              InvalidParameterValueException, ParameterUninitializedException)
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,  # noqa: E402
                       ReliabilityPolicy, qos_profile_sensor_data)
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from sensor_msgs.msg import Imu, TimeReference  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray, String  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from . import messages as ros_msgs  # noqa: E402
from ..beam._kernel_cache import preload as preload_kernels  # noqa: E402
from ..beam._kernel_cache import report_once as report_kernels  # noqa: E402
from ..viz.frame import MirrorFrame  # noqa: E402
from ..viz.geometry import (default_load_scale, lift_scale, load_arrows,  # noqa: E402
                            model_extent)
from .common import first_line, set_realtime, topic_token  # noqa: E402
from .params import (DOUBLES, NODE_NAME, RUNTIME, TABLE, StartupError,  # noqa: E402
                     check_change, coerce, unknown_parameters)
from .aircraft import ON_DEMAND  # noqa: E402
from .free_flight_node import FreeFlightTopics  # noqa: E402
from .sim import WingSim  # noqa: E402
from .wire import SubscriberCounts, Wires, stamp_parts  # noqa: E402

# QoS (documented in docs/node.md)
QOS_LOADS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
QOS_STREAM = qos_profile_sensor_data          # best effort, keep last 5
QOS_MARKERS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
QOS_CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE)
QOS_DIAG = QoSProfile(depth=10)
#: seconds of ticks between refreshes of a topic's subscription count
SUBSCRIBER_REFRESH_S = 0.1
#: latched: the last message is kept for late subscribers (mass properties,
#: added mass, gauge names: published seldom or once)
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# lockstep (docs/node.md "Lockstep with a flight stack"): every sample is
# taken (reliable, keep all: the middleware queues what arrives during a
# tick), every tick's flight outputs are delivered (reliable; a best-effort
# subscriber matches too)
QOS_LOCKSTEP_IN = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
QOS_LOCKSTEP_OUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)
LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN,
          "ERROR": DiagnosticStatus.ERROR}
TYPE_NAMES = {"float": "a double (e.g. 100.0, not 100)", "int": "an integer",
              "str": "a string", "bool": "a boolean"}


def descriptor(prm) -> ParameterDescriptor:
    """The ROS descriptor of a :class:`~strainbeam_ros.node.params.Param` row."""
    # doubles accept an integer (``-p rate_hz:=100``): declared with dynamic
    # typing, coerced to float (params.coerce) and type-checked by the table
    d = ParameterDescriptor(description=prm.description, read_only=not prm.runtime,
                            dynamic_typing=prm.dynamic_typing or prm.name in DOUBLES)
    rng = prm.ros_range
    if rng and isinstance(prm.default, float):
        d.floating_point_range = [FloatingPointRange(from_value=float(rng[0]),
                                                     to_value=float(rng[1]), step=0.0)]
    elif rng and isinstance(prm.default, int):
        d.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]), step=1)]
    return d


class WingNode(FreeFlightTopics, Node):
    """The node (rclpy must be initialised); raises StartupError.  ``core``:
    its :class:`WingSim`; ``p``: the parameter dict it shares with the core."""

    def __init__(self, node_name=NODE_NAME, argv=None, **kwargs):
        super().__init__(node_name, **kwargs)
        # the command line (to name the params file of an unknown parameter)
        self._argv = sys.argv if argv is None else list(argv)
        self._closed = False
        self.mirror = None
        self.core = None
        try:
            self._setup()
        except BaseException:      # nothing half-started: no node is left behind
            self.close()
            self.destroy_node()
            raise

    # ------------------------------------------------------------------ set-up
    def _declare(self) -> dict:
        values = {}
        for prm in TABLE:
            name, default = prm.name, prm.default
            try:
                if default is None:      # string array without a default
                    self.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor(prm))
                    try:
                        values[name] = list(self.get_parameter(name).value)
                    except ParameterUninitializedException:
                        values[name] = []
                else:
                    values[name] = coerce(
                        name, self.declare_parameter(name, default, descriptor(prm)).value)
            except InvalidParameterTypeException as exc:
                given = self._parameter_overrides.get(name)
                got = given.value if given is not None else "?"
                want = type(default).__name__ if default is not None else "string array"
                raise StartupError(f"parameter '{name}' must be "
                                   f"{TYPE_NAMES.get(want, want)}, got {got!r}") from exc
            except InvalidParameterValueException as exc:
                raise StartupError(f"parameter '{name}': {exc}") from exc
        if values.get("rerun_mode") is False:
            values["rerun_mode"] = "off"
        values["use_sim_time"] = bool(self.get_parameter("use_sim_time").value)
        # rclpy ignores overrides nobody declares: a typo (body_axis: FRD)
        # would run on the default (FLU, every input flipped). Refuse it.
        unknown = unknown_parameters(self._parameter_overrides,
                                     [n for n in self._parameters], self._argv)
        if unknown:
            raise StartupError("; ".join(unknown))
        return values

    def _setup(self):
        p = self.p = self._declare()
        if p["executor"] == "events":
            try:
                from rclpy.experimental import EventsExecutor  # noqa: F401
            except ImportError as exc:      # older rclpy releases have none
                raise StartupError(f"executor events: this rclpy has no EventsExecutor "
                                   f"({first_line(exc)}); use executor single") from exc
        preload_kernels()        # the cached machine code now, not inside the first ticks
        self.core = core = self.make_core(p)
        # optional outputs are evaluated only when something consumes them
        core.wants = self._wants
        self._pubs_ready = False
        self._sub_counts = SubscriberCounts(SUBSCRIBER_REFRESH_S, p["rate_hz"])
        model = self.model = core.model
        self.model_file = core.model_file
        self.extent = model_extent(model)
        # load arrows: one scale for the run, the rerun mirror's rule [m/N]
        self.load_scale = default_load_scale(model)
        if p["rerun_mode"] != "off":
            from ..viz.rerun_mirror import RerunMirror, RerunUnavailable
            fq = self.get_fully_qualified_name()
            try:
                self.mirror = RerunMirror(
                    model, p["rerun_mode"], url=p["rerun_url"], path=p["rerun_path"],
                    app_id="strainbeam_ros", recording_id=f"{fq}-{os.getpid()}-{time.time_ns()}",
                    gauge_names=core.gauge_names,
                    root_members=[m.name for m in model.members if m.parent is None]
                    if core.has_flight_outputs else (),
                    imu_names=[u.name for u in model.imus] if core.has_flight_outputs
                    else (),
                    # free flight: the aircraft in the odom frame, its trail, the ground
                    world_view=core.free, ground_altitude=p["ground_altitude"],
                    start_position=core.flight_output().position if core.free else None)
            except (RerunUnavailable, ValueError, OSError) as exc:
                raise StartupError(f"rerun_mode {p['rerun_mode']}: {exc}") from exc
            except Exception as exc:  # rerun raises its own error types
                raise StartupError(f"rerun_mode {p['rerun_mode']}: {exc}") from exc
            self.mirror.start_worker(max_queue=max(10, int(2 * p["rate_hz"])))
        self.frame_id = p["frame_id"]
        self.n_prev_load_markers = 0
        self.member_nodes = [np.asarray(model.member_nodes(m.name)) for m in model.members]
        # ROS interfaces (only once everything above succeeded).  rclpy's
        # default QoS event handlers are kept on every publisher and
        # subscription: its single-threaded executor walks them in Python on
        # every wake-up (two per entity, part of its 0.7 ms per wake-up here),
        # but with them off the process crashed (SIGSEGV) at SIGINT in about
        # one stop in ten here (cf. ros2/rclpy#1644); executor: events avoids
        # the cost instead.
        self.pub_poses = self.create_publisher(PoseArray, "poses", QOS_STREAM)
        self.pub_strain = self.create_publisher(Float64MultiArray, "strain", QOS_STREAM)
        self.pub_gauges = self.create_publisher(Float64MultiArray, "gauges", QOS_STREAM)
        self.pub_markers = self.create_publisher(MarkerArray, "markers", QOS_MARKERS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", QOS_DIAG)
        self.pub_clock = (self.create_publisher(ClockMsg, "/clock", QOS_CLOCK)
                          if p["publish_clock"] else None)
        self.station_topics = {n: "loads/" + topic_token(n) for n in model.stations}
        self.member_topics = {m.name: "distributed_loads/" + topic_token(m.name)
                              for m in model.members}
        self.subs = [self.create_subscription(
            WrenchStamped, topic, lambda msg, n=name, tp=topic: self._on_load(
                core.receive_point_load, n, tp, msg), QOS_LOADS)
            for name, topic in self.station_topics.items()]
        self.subs += [self.create_subscription(
            WrenchStamped, topic, lambda msg, n=name, tp=topic: self._on_load(
                core.receive_distributed_load, n, tp, msg), QOS_LOADS)
            for name, topic in self.member_topics.items()]
        # flight stack (docs/node.md "Flight stack"): best-effort subscriptions
        # match both reliable and best-effort publishers (a PX4 bridge is the
        # latter); nodal_loads is a load like the others (reliable)
        lockstep = bool(p["lockstep_topic"])
        paired = p["lockstep_topic"] == "body_imu+body_accel"
        if lockstep:
            self.subs.append(self.create_subscription(Imu, "body_imu", self._on_lockstep_imu,
                                                      QOS_LOCKSTEP_IN))
            self.subs.append(self.create_subscription(
                Imu, "tentative/body_imu", self._on_tentative_imu, QOS_LOCKSTEP_IN))
        else:
            self.subs.append(self.create_subscription(Imu, "body_imu", self._on_body_imu,
                                                      QOS_STREAM))
        qos_flight = QOS_LOCKSTEP_OUT if lockstep else QOS_STREAM
        if paired:
            self.subs.append(self.create_subscription(
                AccelStamped, "body_accel", self._on_lockstep_accel, QOS_LOCKSTEP_IN))
            self.subs.append(self.create_subscription(
                AccelStamped, "tentative/body_accel", self._on_tentative_accel,
                QOS_LOCKSTEP_IN))
        else:
            self.subs.append(self.create_subscription(AccelStamped, "body_accel",
                                                      self._on_body_accel, QOS_STREAM))
        self.subs.append(self.create_subscription(Float64MultiArray, "nodal_loads",
                                                  self._on_nodal_loads, QOS_LOADS))
        self.pub_root = {m.name: self.create_publisher(
            WrenchStamped, "root_wrench/" + topic_token(m.name), qos_flight)
            for m in model.members if m.parent is None}
        # the whole model (node/aircraft.py; docs/node.md "Aircraft"): its
        # wrench on the body every tick; mass properties and added mass
        # latched, computed only while subscribed; the gauge names once
        self.pub_body = self.create_publisher(WrenchStamped, "body_wrench", qos_flight)
        self.pub_inertia = {None: self.create_publisher(InertiaStamped, "inertia",
                                                        QOS_LATCHED)}
        self.pub_added = {None: self.create_publisher(Float64MultiArray, "added_mass",
                                                      QOS_LATCHED)}
        for name in self.pub_root:
            self.pub_inertia[name] = self.create_publisher(
                InertiaStamped, "inertia/" + topic_token(name), QOS_LATCHED)
            self.pub_added[name] = self.create_publisher(
                Float64MultiArray, "added_mass/" + topic_token(name), QOS_LATCHED)
        self.pub_gauge_names = self.create_publisher(String, "gauges/names", QOS_LATCHED)
        self.pub_gauge_names.publish(String(data="\n".join(core.gauge_names)))
        # the stamp of the body sample each tick used (docs/node.md "Output stamps")
        self.pub_input_stamp = self.create_publisher(TimeReference, "body_sample_stamp",
                                                     qos_flight)
        self.pub_try_root, self.pub_try_imu = {}, {}
        if lockstep:
            self.pub_try_root = {m.name: self.create_publisher(
                WrenchStamped, "tentative/root_wrench/" + topic_token(m.name),
                QOS_LOCKSTEP_OUT) for m in model.members if m.parent is None}
            self.pub_try_imu = {u.name: self.create_publisher(
                Imu, "tentative/imu/" + topic_token(u.name), QOS_LOCKSTEP_OUT)
                for u in model.imus}
        self.flap_topics = {}
        if core.aero is not None:
            # air loads (docs/node.md "Air loads"): air data and gust are flight
            # data (sensor QoS); a flap command is a held input like a load
            self.subs.append(self.create_subscription(
                TwistStamped, "air_velocity", self._on_air_velocity, QOS_STREAM))
            self.subs.append(self.create_subscription(
                Vector3Stamped, "gust", self._on_gust, QOS_STREAM))
            self.flap_topics = {n: "flaps/" + topic_token(n) for n in core.aero.flap_names}
            self.subs += [self.create_subscription(
                Float64, topic, lambda msg, n=name, tp=topic: self._on_flap(n, tp, msg),
                QOS_LOADS) for name, topic in self.flap_topics.items()]
        self._setup_free_flight(core, QOS_LOADS, QOS_STREAM)
        self.lift_scale = None
        self.pub_imu = {u.name: self.create_publisher(Imu, "imu/" + topic_token(u.name),
                                                      qos_flight) for u in model.imus}
        self.wires = Wires()               # per-tick messages refilled in place
        self._pubs_ready = True
        self.srv_reset = self.create_service(Trigger, "~/reset", self._srv_reset)
        self.srv_pause = self.create_service(SetBool, "~/pause", self._srv_pause)
        self.srv_static = self.create_service(Trigger, "~/solve_static", self._srv_static)
        self.srv_trim = self.create_service(Trigger, "~/trim", self._srv_trim)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = None
        self._make_timer()
        self.diag_timer = self.create_timer(1.0, self._publish_diagnostics, clock=self.steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        if not p["model_file"] and self.get_namespace() != "/":
            # wing.launch.py namespace:=left_wing used to start the right wing
            # without a word: a namespace never picks a model
            self.get_logger().warning(
                f"namespace {self.get_namespace()} runs the default model {self.model_file} "
                "(the right wing); set model_file (e.g. hale_wing_flight_left.yaml) or run "
                "the whole aircraft in one node (aircraft.launch.py)")
        renamed = [f"{n}->{t}" for n, t in {**self.station_topics, **self.member_topics}.items()
                   if not t.endswith("/" + n)]
        if renamed:
            self.get_logger().warning("names that are not ROS topic tokens were renamed: "
                                      + ", ".join(renamed))
        self.get_logger().info(
            f"model {self.model_file}: {len(model.members)} member(s), {model.n_elements} "
            f"elements, {model.n_nodes} nodes, stations {', '.join(model.stations) or '-'}, "
            f"gauges {len(core.gauges)}; {p['rate_hz']:g} Hz, dt {p['dt']:g} s"
            + (f", /clock lockstep x{p['realtime_factor']:g}" if p["publish_clock"] else "")
            + (f"; free flight ({len(core.thruster_names)} thruster(s))" if core.free else "")
            + (f", lockstep on {p['lockstep_topic']} (one tick per sample)" if lockstep
               else "")
            + (f"; rerun {p['rerun_mode']}: {self.mirror.target}" if self.mirror else ""))

    def make_core(self, params: dict) -> WingSim:
        """The simulation core for the declared parameters (a subclass may
        return another, e.g. one over a different stepper).  Output stamps
        follow this node's clock."""
        return WingSim.from_params(params, stamp_clock=self._stamp_clock, log=self._log)

    def _stamp_clock(self) -> int:
        # the ROS clock without use_sim_time is the system clock
        # (CLOCK_REALTIME, as time.time_ns); asking rclpy for it makes a
        # Time object per tick (about 5 us here)
        if not self.p["use_sim_time"]:
            return time.time_ns()
        return self.get_clock().now().nanoseconds

    def _log(self, level, text, throttle=False):
        # one call site per level: rclpy throttles per call site, and a
        # throttled warning must not silence an error
        lg = self.get_logger()
        kw = {"throttle_duration_sec": 1.0} if throttle else {}
        if level == "error":
            lg.error(text, **kw)
        elif level == "warning":
            lg.warning(text, **kw)
        elif level == "info":
            lg.info(text, **kw)
        else:
            lg.debug(text, **kw)

    def _make_timer(self):
        if self.timer is not None:
            self.destroy_timer(self.timer)
            self.timer = None
        if self.core.lockstep:       # the samples drive the ticks
            return
        clock = self.get_clock() if self.p["use_sim_time"] else self.steady
        self.timer = self.create_timer(self.core.timer_period(), self._on_timer, clock=clock)
        self.core.retimed()

    # ------------------------------------------------------------------ callbacks
    def _on_load(self, receive, name, topic, msg):
        f, m = ros_msgs.wrench_to_numpy(msg)
        self._warn_rejected(topic, receive(name, f, m, msg.header.frame_id))

    def _warn_rejected(self, topic, reason):
        """Log what the core refused (throttled); None: nothing was refused."""
        if not reason:
            return
        self.get_logger().warning(f"rejected message on {topic}: {reason} "
                                  f"(rejected so far: {self.core.rejected})",
                                  throttle_duration_sec=1.0)

    def _on_body_imu(self, msg):
        w, f, q = ros_msgs.imu_to_numpy(msg)
        st = msg.header.stamp
        stamp = ros_msgs.stamp_seconds(st)
        self._warn_rejected("body_imu", self.core.receive_body_imu(
            w, f, msg.header.frame_id, orientation=q, stamp=stamp,
            stamp_ns=(st.sec * 1_000_000_000 + st.nanosec) or None))

    def _on_lockstep_imu(self, msg):
        # one tick per sample, run here: the callback computes, it never
        # waits (the next sample is queued by the middleware meanwhile)
        if not self.context.ok():
            return
        w, f, q = ros_msgs.imu_to_numpy(msg)
        st = msg.header.stamp
        self._warn_rejected("body_imu", self.core.lockstep_sample(
            w, f, msg.header.frame_id, orientation=q,
            stamp_ns=st.sec * 1_000_000_000 + st.nanosec, publish=self._publish))

    def _on_lockstep_accel(self, msg):
        if not self.context.ok():
            return
        a, st = msg.accel.angular, msg.header.stamp
        self._warn_rejected("body_accel", self.core.lockstep_accel(
            [a.x, a.y, a.z], msg.header.frame_id,
            stamp_ns=st.sec * 1_000_000_000 + st.nanosec, publish=self._publish))

    def _on_tentative_imu(self, msg):
        if not self.context.ok():
            return
        w, f, q = ros_msgs.imu_to_numpy(msg)
        st = msg.header.stamp
        self._publish_try("tentative/body_imu", *self.core.tentative_sample(
            w, f, msg.header.frame_id, orientation=q,
            stamp_ns=st.sec * 1_000_000_000 + st.nanosec))

    def _on_tentative_accel(self, msg):
        if not self.context.ok():
            return
        a, st = msg.accel.angular, msg.header.stamp
        self._publish_try("tentative/body_accel", *self.core.tentative_accel(
            [a.x, a.y, a.z], msg.header.frame_id,
            stamp_ns=st.sec * 1_000_000_000 + st.nanosec))

    def _publish_try(self, topic, r, stamp_ns, reason):
        """A try's outputs on tentative/* (nothing: rejected, failed, or
        waiting for its other part)."""
        if reason:
            self._warn_rejected(topic, reason)
            return
        if r is None:
            return
        stamp = ros_msgs.time_from_ns(stamp_ns)
        for i, name in enumerate(r.root_members):
            pub = self.pub_try_root.get(name)
            if pub is not None:
                pub.publish(ros_msgs.wrench_stamped(r.root_force[i], r.root_moment[i],
                                                    self.frame_id, stamp))
        for i, name in enumerate(r.imus):
            self.pub_try_imu[name].publish(ros_msgs.imu_message(
                r.imu_specific_force[i], r.imu_angular_velocity[i], None,
                f"{self.frame_id}/{name}", stamp))

    def _on_body_accel(self, msg):
        a = msg.accel.angular
        self._warn_rejected("body_accel", self.core.receive_body_accel(
            [a.x, a.y, a.z], msg.header.frame_id))

    def _on_nodal_loads(self, msg):
        self._warn_rejected("nodal_loads", self.core.receive_nodal_loads(
            msg.data, [d.size for d in msg.layout.dim], msg.layout.data_offset))

    def _on_air_velocity(self, msg):
        v = msg.twist.linear
        self._warn_rejected("air_velocity", self.core.receive_air_velocity(
            [v.x, v.y, v.z], msg.header.frame_id))

    def _on_gust(self, msg):
        v = msg.vector
        self._warn_rejected("gust", self.core.receive_gust([v.x, v.y, v.z],
                                                           msg.header.frame_id))

    def _on_flap(self, name, topic, msg):
        self._warn_rejected(topic, self.core.receive_flap(name, msg.data))

    def _on_timer(self):
        # a timer that fires while SIGINT shuts the context down would call
        # into publishers whose context is gone
        if not self.context.ok():
            return
        self.core.tick(publish=self._publish)
        report_kernels(self.get_logger().info)     # once: cache hits or compiled kernels

    def _wants(self, kind: str) -> bool:
        """The core's ``wants``: the flight outputs (root wrench, IMU
        readings, body wrench) and the lift arrows are evaluated only for
        the rerun mirror or a subscriber (about a solver step each at 1
        kHz); the mass properties and the added mass only for a subscriber
        of theirs."""
        if not self._pubs_ready:
            return kind not in ON_DEMAND
        if self.mirror is not None and kind in ("flight", "lift"):
            return True
        sub = self._subscribed
        if kind == "flight":
            return any(sub(pub) for pub in (*self.pub_root.values(), *self.pub_imu.values(),
                                             self.pub_body))
        if kind == "inertia":
            return any(sub(pub) for pub in self.pub_inertia.values())
        if kind == "added_mass":
            return any(sub(pub) for pub in self.pub_added.values())
        if kind == "lift":
            return sub(self.pub_markers)
        if kind == "body_wrench":
            return sub(self.pub_body)
        return True

    def _subscribed(self, pub) -> bool:
        """Whether ``pub`` has a subscriber (a count refreshed every
        SUBSCRIBER_REFRESH_S of ticks: node/wire.py SubscriberCounts)."""
        return self._sub_counts(pub, self.core.ticks)

    def _publish(self, out):
        # a topic without a subscriber costs nothing: its message is neither
        # built nor published; the counts are DDS matches (about 1 us each),
        # refreshed every SUBSCRIBER_REFRESH_S of ticks (_subscribed).
        # The per-tick topics go out as serialized bytes refilled in place
        # (node/wire.py: a few us each; a pose array of 33 nodes built as a
        # message was 0.2 ms to fill and 0.06-0.2 ms to publish)
        sec, nsec = stamp_parts(out.stamp_ns)
        sub = self._subscribed
        stamp = None                     # the Time message, only if one is built
        wires, frame = self.wires, self.frame_id
        if self.pub_clock is not None:
            stamp = ros_msgs.time_from_ns(out.stamp_ns)
            self.pub_clock.publish(ClockMsg(clock=stamp))
        if sub(self.pub_input_stamp):
            stamp = stamp or ros_msgs.time_from_ns(out.stamp_ns)
            ref = TimeReference(source="body_imu" if out.input_stamp_ns is not None else "")
            ref.header.stamp = stamp
            ref.header.frame_id = frame
            if out.input_stamp_ns is not None:
                ref.time_ref = ros_msgs.time_from_ns(out.input_stamp_ns)
            self.pub_input_stamp.publish(ref)
        if sub(self.pub_poses):
            self.pub_poses.publish(wires.poses(out.H, frame, sec, nsec))
        if sub(self.pub_strain):
            self.pub_strain.publish(wires.multiarray("strain", out.eps, ("element", "component")))
        if sub(self.pub_gauges):
            self.pub_gauges.publish(wires.multiarray("gauges", out.gauges, ("gauge",)))
        if out.root_force is not None:
            for i, name in enumerate(out.root_members):
                pub = self.pub_root.get(name)
                if pub is not None and sub(pub):
                    pub.publish(wires.wrench(name, frame, out.root_force[i],
                                             out.root_moment[i], sec, nsec))
            for i, name in enumerate(out.imus):
                pub = self.pub_imu[name]
                if not sub(pub):
                    continue
                q = None if out.imu_orientation is None else out.imu_orientation[i]
                pub.publish(wires.imu(name, f"{frame}/{name}", out.imu_specific_force[i],
                                      out.imu_angular_velocity[i], q, sec, nsec))
        if stamp is None and (out.flight is not None or out.mass_properties is not None
                              or out.markers_due):
            stamp = ros_msgs.time_from_ns(out.stamp_ns)
        if out.flight is not None:
            self._publish_flight(out.flight, stamp)
        if out.body_force is not None and sub(self.pub_body):
            self.pub_body.publish(wires.wrench(None, frame, out.body_force, out.body_moment,
                                               sec, nsec))
        if out.mass_properties is not None:
            mp = out.mass_properties
            for name, pub in self.pub_inertia.items():
                props = mp["total"] if name is None else mp["members"][name]
                pub.publish(ros_msgs.inertia_stamped(props, self.frame_id, stamp))
        if out.added_mass is not None:
            am = out.added_mass
            for name, pub in self.pub_added.items():
                pub.publish(ros_msgs.added_mass_message(
                    am["total"] if name is None else am["members"][name]))
        if out.markers_due and sub(self.pub_markers):
            o, v, kinds = load_arrows(self.model, out.H, out.point_loads, out.distributed_loads)
            ma = MarkerArray()
            ma.markers = ros_msgs.beam_markers(out.H, self.member_nodes, self.frame_id, stamp,
                                               self.extent, o, v, kinds,
                                               self.n_prev_load_markers, self.load_scale)
            self.n_prev_load_markers = len(v)
            if out.lift is not None:
                o, f = out.lift
                if self.lift_scale is None:      # fixed for the run, as in the mirror
                    self.lift_scale = lift_scale(f, self.extent)
                if self.lift_scale is not None:
                    ma.markers += ros_msgs.lift_markers(o, f, self.frame_id, stamp,
                                                        self.extent, self.lift_scale)
            self.pub_markers.publish(ma)
        if self.mirror is not None:
            if self.mirror.errors:   # never let the viewer stop the simulation
                self.get_logger().error(f"rerun logging failed, mirror off: "
                                        f"{self.mirror.errors[0]}")
                self.mirror.close()
                self.mirror = None
            else:
                self.mirror.submit(MirrorFrame(
                    out.t, out.H, out.eps, out.gauges if self.core.gauges else None,
                    out.point_loads, out.distributed_loads, root_force=out.root_force,
                    root_moment=out.root_moment, imu_specific_force=out.imu_specific_force,
                    imu_angular_velocity=out.imu_angular_velocity, lift=out.lift,
                    body_position=None if out.flight is None else out.flight.position,
                    body_orientation=None if out.flight is None else out.flight.orientation))

    def _publish_diagnostics(self):
        if not self.context.ok():
            return
        rep = self.core.report(rerun_dropped=self.mirror.dropped if self.mirror else 0)
        st = DiagnosticStatus(level=LEVELS[rep.level], message=rep.message,
                              name=f"{self.get_fully_qualified_name().lstrip('/')}: simulation",
                              hardware_id=os.path.basename(self.model_file))
        st.values = [KeyValue(key=k, value=("true" if v else "false") if isinstance(v, bool)
                              else f"{v:.6g}" if isinstance(v, float) else str(v))
                     for k, v in rep.values.items()]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)

    def _srv_reset(self, request, response):
        response.success, response.message = self.core.reset()
        return response

    def _srv_pause(self, request, response):
        response.message = self.core.pause(bool(request.data))
        response.success = True
        return response

    def _srv_static(self, request, response):
        response.success, response.message = self.core.solve_static()
        return response

    def _on_set_parameters(self, params):
        reason = check_change(self.p, {prm.name: coerce(prm.name, prm.value)
                                       for prm in params})
        return SetParametersResult(successful=reason is None, reason=reason or "")

    def _after_set_parameters(self, params):
        changes = {prm.name: coerce(prm.name, prm.value) for prm in params
                   if prm.name in RUNTIME or prm.name == "use_sim_time"}
        retime = self.core.set_params(changes)
        for name, value in changes.items():
            self.get_logger().info(f"parameter {name} = {value}")
        if retime:
            self._make_timer()

    # ------------------------------------------------------------------ shutdown
    def summary(self) -> str:
        return self.core.summary() + (f"; rerun: {self.mirror.target}" if self.mirror else "")

    def close(self):
        if self._closed:
            return
        self._closed = True
        if self.mirror is not None:
            try:
                self.mirror.close()
            except Exception:
                pass
            self.mirror = None


def make_executor(kind: str = "single"):
    """The executor of the ``executor`` parameter: ``single`` rclpy's
    SingleThreadedExecutor; ``events`` its experimental EventsExecutor
    (it must be spun from the main thread).  Measured here (docs/node.md
    "Timing"): a 1 kHz timer costs 0.7 ms of CPU (0.4 ms for a bare node) per wake-up in the
    single-threaded executor's Python wait-set loop, 0.1 ms in the events
    executor."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def run(node, executor=None, stop=None) -> int:
    """Spin ``node`` until shutdown, SIGINT, SIGTERM, ``stop_after`` or
    ``stop`` (a threading.Event: what :func:`main`'s signal handlers set),
    with ``executor`` or the one its ``executor`` parameter names."""
    from rclpy.executors import ExternalShutdownException

    own = executor is None
    # before the executor exists, so that its own threads (the events
    # executor's timer thread) inherit the policy
    rt = set_realtime(int(node.p.get("realtime_priority", 0)), node.get_logger())
    if own:
        executor = make_executor(node.p.get("executor", "single"))
    executor.add_node(node)
    # everything made at start-up (modules, kernels, the model: ~10^5
    # objects) out of the collector's way: a full collection over them
    # took 0.1 s of CPU here, a hundred 1 kHz ticks; later ones scan only
    # what the run itself allocates (docs/node.md "Timing")
    gc.freeze()
    try:
        while rclpy.ok() and not node.core.finished and not (stop is not None
                                                            and stop.is_set()):
            try:
                executor.spin_once(timeout_sec=0.25)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as exc:
                # rclpy itself failed to take a message (seen here as a
                # pybind11 conversion error while SIGINT shuts the context
                # down): never let that end the node; during shutdown it
                # simply ends the loop
                if not rclpy.ok():
                    break
                reason = node.core.reject("undecodable", first_line(exc))
                node.get_logger().warning(f"a message could not be taken: {reason} "
                                          f"(rejected so far: {node.core.rejected})",
                                          throttle_duration_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        if own:
            executor.shutdown()
        if rt:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return 0


def main(argv=None) -> int:
    """Console entry point ``wing_node [--ros-args ...]``."""
    from rclpy.utilities import remove_ros_args

    args = list(sys.argv if argv is None else argv)
    try:
        extra = remove_ros_args(args)[1:]
    except Exception as exc:   # unreadable params file, bad remap, ...
        print(f"wing_node: error: bad --ros-args: {first_line(exc)}", file=sys.stderr)
        return 2
    if extra:
        if extra[0] in ("-h", "--help"):
            print(__doc__.strip().splitlines()[0])
            print("usage: wing_node [--ros-args -p NAME:=VALUE ... | --params-file FILE]")
            print("parameters:")
            for prm in TABLE:
                print(f"  {prm.name} (default {prm.default!r}"
                      f"{'' if prm.runtime else ', read-only'}): {prm.description}")
            return 0
        print(f"wing_node: error: unexpected arguments {' '.join(extra)} "
              "(parameters go after --ros-args, e.g. --ros-args -p rate_hz:=50.0)",
              file=sys.stderr)
        return 2
    # SIGINT and SIGTERM end the spin loop from Python, and the node and
    # the context are then torn down in order from this thread.  With
    # rclpy's own handlers the context was shut down asynchronously under
    # a waiting executor, which crashed the process (SIGSEGV) in about one
    # stop in five here once ticks had become short enough for SIGINT to
    # arrive mostly inside the wait (cf. ros2/rclpy#178, #253).
    import signal
    import threading
    from rclpy.signals import SignalHandlerOptions
    stop = threading.Event()
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:
        print(f"wing_node: error: cannot initialise ROS (bad --ros-args or params file?): "
              f"{first_line(exc)}", file=sys.stderr)
        return 2
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    node = None
    rc = 0
    try:
        try:
            node = WingNode(argv=args)
        except StartupError as exc:
            print(f"wing_node: error: {exc}", file=sys.stderr)
            return 2
        if not stop.is_set():
            rc = run(node, stop=stop)
    except KeyboardInterrupt:
        rc = 0
    finally:
        if node is not None:
            try:
                print(f"wing_node: {node.summary()}", flush=True)
            except Exception:
                pass
            node.close()
            try:
                node.destroy_node()
            except Exception:
                pass
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    sys.exit(main())
