"""Lockstep through ROS: wing_node as a subprocess with ``lockstep_topic:
body_imu``, the test as the flight stack.  Mechanisms only, no wall-clock
rates: the same body-motion sequence at two wall paces gives bit-identical
root-wrench sequences (and one output per sample, nothing in between);
the plunge and sway rigid bodies closed through ROS equal the offline
library's loose loop (beam/coupling.py Cosimulation on the same model);
the tentative-step Aitken loop (tentative/body_imu, tentative/root_wrench,
commit by the body_imu sample) matches the library's monolithic strong
loop (interface Newton to 1e-12) to the iteration tolerance.  Small wing
(test_lockstep.SMALL_WING, 3 kg), 5 ms exchanges."""

import random
import time

import numpy as np
import pytest
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, TimeReference

from conftest import diag_values, latest_status, wait_first
from strainbeam_ros.beam.coupling import DOFS, Cosimulation, RigidBody
from strainbeam_ros.formats.model_file import load_model
from strainbeam_ros.node import messages as ros_msgs
from strainbeam_ros.node.startup import make_transient
from test_lockstep import DT, PERIOD_NS, SMALL_WING, T0_NS, lockstep_params, motion

QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)


@pytest.fixture
def wing_file(tmp_path):
    p = tmp_path / "small_wing.yaml"
    p.write_text(SMALL_WING)
    return p


def node_params(wing_file, **kw):
    """The lockstep node's parameters (the others at their defaults)."""
    return {"model_file": str(wing_file), "rate_hz": 1.0 / DT, "dt": DT,
            "lockstep_topic": "body_imu", **kw}


def ns_of(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class RosWing:
    """The flight stack's end of the lockstep protocol (docs/node.md)."""

    def __init__(self, probe, node, **extra):
        self.probe, self.node = probe, node
        self.pub = probe.node.create_publisher(Imu, "body_imu", QOS)
        self.pub_try = probe.node.create_publisher(Imu, "tentative/body_imu", QOS)
        self.wrench, self.tries, self.used = {}, {}, {}
        probe.node.create_subscription(
            WrenchStamped, "root_wrench/wing",
            lambda m: self.wrench.__setitem__(ns_of(m.header.stamp), m), QOS)
        probe.node.create_subscription(
            WrenchStamped, "tentative/root_wrench/wing",
            lambda m: self.tries.__setitem__(ns_of(m.header.stamp), m), QOS)
        probe.node.create_subscription(
            TimeReference, "body_sample_stamp",
            lambda m: self.used.__setitem__(ns_of(m.header.stamp), ns_of(m.time_ref)), QOS)

        def ready():
            if node.proc.poll() is not None:
                raise AssertionError(f"wing_node exited:\n{node.log()}")
            return (self.pub.get_subscription_count() and self.pub_try.get_subscription_count()
                    and probe.node.count_publishers("root_wrench/wing")
                    and probe.node.count_publishers("tentative/root_wrench/wing"))
        probe.spin_until(ready, 60, "the lockstep node's topics")
        probe.spin(0.3)            # both sides' matches settle

    @staticmethod
    def imu(w, f, stamp_ns):
        msg = Imu()
        msg.header.stamp = ros_msgs.time_from_ns(stamp_ns)
        msg.header.frame_id = "base_link"
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, w)
        (msg.linear_acceleration.x, msg.linear_acceleration.y,
         msg.linear_acceleration.z) = map(float, f)
        msg.orientation_covariance[0] = -1.0
        return msg

    def send(self, w, f, stamp_ns):
        self.pub.publish(self.imu(w, f, stamp_ns))

    def send_accel(self, alpha, stamp_ns):
        if not hasattr(self, "pub_accel"):
            self.pub_accel = self.probe.node.create_publisher(AccelStamped, "body_accel", QOS)
            self.probe.spin_until(lambda: self.pub_accel.get_subscription_count() > 0, 20,
                                  "the node's body_accel")
            self.probe.spin(0.2)
        msg = AccelStamped()
        msg.header.stamp = ros_msgs.time_from_ns(stamp_ns)
        msg.header.frame_id = "base_link"
        msg.accel.angular.x, msg.accel.angular.y, msg.accel.angular.z = map(float, alpha)
        self.pub_accel.publish(msg)

    def _wait(self, table, key, what):
        def got():
            if self.node.proc.poll() is not None:
                raise AssertionError(f"wing_node exited:\n{self.node.log()}")
            return key in table
        self.probe.spin_until(got, 20, what)
        return ros_msgs.wrench_to_numpy(table[key])

    def exchange(self, w, f, stamp_ns):
        """Commit the tick of this sample; its root wrench (F, M)."""
        self.send(w, f, stamp_ns)
        return self._wait(self.wrench, stamp_ns + PERIOD_NS, "the tick's root wrench")

    def try_(self, w, f, stamp_ns):
        """A tentative step; its root wrench (F, M)."""
        self.tries.pop(stamp_ns + PERIOD_NS, None)
        self.pub_try.publish(self.imu(w, f, stamp_ns))
        return self._wait(self.tries, stamp_ns + PERIOD_NS, "the tentative root wrench")


def test_same_sequence_at_two_paces_is_bit_identical(probe, start_node, wing_file):
    """60 samples (rotation, varying specific force) sent back to back
    without waiting (the node's keep-all queue takes them all), and to a
    second node one by one with random pauses of up to 20 ms: bit-identical
    root wrenches; exactly one output per sample, stamped sample + one
    tick, the sample's stamp echoed on body_sample_stamp; none without a
    sample (no timer ticks in lockstep)."""
    n = 60
    seqs = []
    for pace in ("burst", "paced"):
        node = start_node(node_params(wing_file), name=f"lockstep_{pace}")
        ros = RosWing(probe, node)
        for k in range(n):
            ros.send(*motion(k), T0_NS + k * PERIOD_NS)
            if pace == "paced":
                probe.spin(random.uniform(0.0, 0.02))
        probe.spin_until(lambda: len(ros.wrench) >= n and len(ros.used) >= n, 30,
                         f"{n} root wrenches ({pace})")
        probe.spin(0.5)
        stamps = sorted(ros.wrench)
        assert stamps == [T0_NS + (k + 1) * PERIOD_NS for k in range(n)]
        assert all(ros.used[s] == s - PERIOD_NS for s in stamps)
        seqs.append(np.array([np.concatenate(ros_msgs.wrench_to_numpy(ros.wrench[s]))
                              for s in stamps]))
        assert node.stop() == 0
        probe.node.destroy_publisher(ros.pub)
        probe.node.destroy_publisher(ros.pub_try)
        for sub in list(probe.node.subscriptions):
            probe.node.destroy_subscription(sub)
    assert np.array_equal(seqs[0], seqs[1])
    assert np.abs(seqs[0]).max() > 1.0                  # a real load


@pytest.mark.parametrize("dof,ratio", [("z", 1.0), ("y", 2.0)])
def test_plunge_and_sway_closed_through_ros(probe, start_node, wing_file, dof, ratio):
    """The plunge and sway rigid bodies under 1 N, closed through ROS in
    lockstep (loose: the flight stack's one-tick lag), 200 ticks: equal to
    Cosimulation's loose loop on the same model (bit for bit: doubles pass
    unchanged through the messages, and the node steps the same Transient
    with the same inputs), stable (the exchange-to-exchange oscillation
    decays), and the diagnostics count one sample per tick, no gaps."""
    j = DOFS.index(dof)
    F = np.zeros(6)
    F[j] = 1.0

    def body():
        return RigidBody(3.0 * ratio, inertia_cm=np.eye(3), dofs=(dof,), force=lambda t, b: F)
    n = 200
    ref = Cosimulation(make_transient(load_model(wing_file), lockstep_params(wing_file)),
                       body(), DT, scheme="loose")
    u_ref = ref.run(n)["u"]
    node = start_node(node_params(wing_file))
    diags = probe.diagnostics()
    ros = RosWing(probe, node)
    b = body()
    us = [b.accel.copy()]
    for k in range(n):
        u0 = b.accel.copy()
        w = b.velocity[3:] + DT * u0[3:]
        Fr, Mr = ros.exchange(w, u0[:3], T0_NS + k * PERIOD_NS)
        W = ref._T[0] @ np.concatenate([Fr, Mr])
        f = b.external(0.0) + W - b.bias(w)
        u1 = np.zeros(6)
        u1[b.free] = np.linalg.solve(b.M6[np.ix_(b.free, b.free)], f[b.free])
        b.velocity = b.velocity + 0.5 * DT * (u0 + u1)
        b.accel = u1
        us.append(u1)
    u = np.array(us)
    assert np.array_equal(u, u_ref)
    d = np.abs(np.diff(u[:, j]))
    assert d[-20:].max() < 0.1 * d[5:25].max()
    probe.spin_until(lambda: latest_status(diags, "wing_node") is not None and diag_values(
        latest_status(diags, "wing_node"))["lockstep_samples"] == str(n), 10,
        "the diagnostics of the run")
    v = diag_values(latest_status(diags, "wing_node"))
    assert v["lockstep"] == "true" and v["lockstep_stamp_gaps"] == "0"
    assert v["tick_overruns"] == "0" and v["ticks_skipped"] == "0"
    assert node.stop() == 0


@pytest.mark.parametrize("dof", ["z", "y"])
def test_tentative_steps_strong_coupling_matches_the_monolithic_reference(
        probe, start_node, wing_file, dof):
    """A body of a quarter of the wing's mass (loose coupling is unstable
    there, test/beam/test_coupling.py), 1 N sin(20 t), 80 exchanges: the
    flight stack's Aitken loop (as Cosimulation's, tolerance 1e-6) over
    tentative steps through ROS, committed by the converged body_imu
    sample, against the library's strong loop with the interface Newton
    iteration to 1e-12 (wing Newton tolerance 1e-10 in both: the fixed
    point of the exchange, the monolithic solution of the time-discrete
    coupled system): equal to 1e-5 of the acceleration, the tolerance of
    the library's own test of the same comparison (measured 2e-12 and
    2e-16 of it); and bit for bit the library's Aitken loop."""
    j = DOFS.index(dof)

    def force(t, b):
        f = np.zeros(6)
        f[j] = np.sin(20.0 * t)
        return f

    def body():
        return RigidBody(0.75, inertia_cm=np.eye(3), dofs=(dof,), force=force)
    n, tol, omega0 = 80, 1e-6, 0.5
    p = lockstep_params(wing_file, newton_tol=1e-10)
    ref = Cosimulation(make_transient(load_model(wing_file), p), body(), DT, scheme="strong",
                       accel="newton", tol=1e-12)
    u_ref = ref.run(n)["u"][:, j]
    node = start_node(node_params(wing_file, newton_tol=1e-10))
    ros = RosWing(probe, node)
    b, kf = body(), None
    kf = b.free
    us, iters, t = [b.accel.copy()], [], 0.0
    for k in range(n):
        stamp = T0_NS + k * PERIOD_NS
        t += DT
        u0 = b.accel.copy()
        u, r_prev, om = u0.copy(), None, omega0
        for it in range(1, 51):
            w = b.velocity[3:] + 0.5 * DT * (b.accel[3:] + u[3:])
            Fr, Mr = ros.try_(w, u[:3], stamp)
            W = ref._T[0] @ np.concatenate([Fr, Mr])
            fb = force(t, b) + W - b.bias(w)
            ut = np.zeros(6)
            ut[kf] = np.linalg.solve(b.M6[np.ix_(kf, kf)], fb[kf])
            r = (ut - u)[kf]
            if np.abs(r).max() <= tol * max(1.0, np.abs(u[kf]).max()):
                break
            if r_prev is not None:
                dr = r - r_prev
                om = -om * float(r_prev @ dr) / max(float(dr @ dr), 1e-300)
            r_prev = r
            u = u.copy()
            u[kf] += om * r
        else:
            raise AssertionError(f"no convergence at exchange {k}")
        iters.append(it)
        Fc, Mc = ros.exchange(w, u[:3], stamp)            # the commit
        assert np.array_equal(Fc, Fr) and np.array_equal(Mc, Mr)
        b.velocity = b.velocity + 0.5 * DT * (u0 + u)
        b.accel = u
        us.append(u)
    u = np.array(us)[:, j]
    scale = np.abs(u_ref).max()
    assert np.abs(u - u_ref).max() <= 1e-5 * scale
    assert 2 <= max(iters) <= 10
    # and the library's own Aitken loop over TentativeStep, iterate for
    # iterate: the same numbers (the node's tries are the library's)
    lib = Cosimulation(make_transient(load_model(wing_file), p), body(), DT, scheme="strong",
                       accel="aitken", tol=tol, omega0=omega0)
    assert np.array_equal(u, lib.run(n)["u"][:, j]) and iters == lib.iterations
    assert node.stop() == 0


def test_silent_flight_stack_is_a_diagnostic_not_a_hang(probe, start_node, wing_file):
    """No sample: no tick and no output, diagnostics WARN after
    lockstep_timeout (the flight stack is silent), services are answered
    (the executor is never blocked), a sample then runs its tick, and
    SIGINT stops the idle node cleanly (exit code 0)."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from std_srvs.srv import SetBool

    node = start_node(node_params(wing_file, lockstep_timeout=0.5))
    diags = probe.diagnostics()
    ros = RosWing(probe, node)

    def silent():
        st = latest_status(diags, "wing_node")
        return st is not None and st.level == DiagnosticStatus.WARN and "silent" in st.message
    probe.spin_until(silent, 30, "a 'silent flight stack' WARN")
    v = diag_values(latest_status(diags, "wing_node"))
    assert float(v["lockstep_silence_s"]) > 0.5 and v["lockstep_samples"] == "0"
    assert not ros.wrench
    assert probe.call(SetBool, "wing_node/pause", SetBool.Request(data=False)).success
    F, M = ros.exchange(*motion(0), T0_NS)
    assert np.all(np.isfinite(F)) and len(ros.wrench) == 1
    probe.spin(0.5)
    assert len(ros.wrench) == 1                       # nothing without a sample
    assert node.stop() == 0


def test_roll_closed_through_ros_with_body_accel(probe, start_node, wing_file):
    """lockstep_topic body_imu+body_accel: the rolling body of
    test_lockstep.py (32 kg m^2 under 1 N m) closed through ROS, each tick's
    body_accel sent before its body_imu, 150 ticks: bit for bit
    Cosimulation's loose loop (the angular acceleration reaches the wing
    exactly, paired by the stamp)."""
    j = DOFS.index("roll")
    F = np.zeros(6)
    F[j] = 1.0

    def body():
        return RigidBody(3.0, inertia_cm=32.0 * np.eye(3), dofs=("roll",),
                         force=lambda t, b: F)
    n = 150
    p = node_params(wing_file, lockstep_topic="body_imu+body_accel")
    ref = Cosimulation(make_transient(load_model(wing_file), lockstep_params(wing_file)),
                       body(), DT, scheme="loose")
    u_ref = ref.run(n)["u"]
    node = start_node(p)
    ros = RosWing(probe, node)
    b = body()
    us = [b.accel.copy()]
    for k in range(n):
        u0 = b.accel.copy()
        w = b.velocity[3:] + DT * u0[3:]
        ros.send_accel(u0[3:], T0_NS + k * PERIOD_NS)
        Fr, Mr = ros.exchange(w, u0[:3], T0_NS + k * PERIOD_NS)
        W = ref._T[0] @ np.concatenate([Fr, Mr])
        f = b.external(0.0) + W - b.bias(w)
        u1 = np.zeros(6)
        u1[b.free] = np.linalg.solve(b.M6[np.ix_(b.free, b.free)], f[b.free])
        b.velocity = b.velocity + 0.5 * DT * (u0 + u1)
        b.accel = u1
        us.append(u1)
    assert np.array_equal(np.array(us), u_ref)
    assert b.velocity[3] > 0.005
    assert node.stop() == 0
