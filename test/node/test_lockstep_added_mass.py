"""The added-mass recipe closed through ROS with the added mass the node
publishes (issue 16, coupled stability at small scale): wing_node in
lockstep (``lockstep_topic: body_imu``) on the small wing of
test_lockstep.py (3 kg, no gravity), ``added_mass/wing`` (latched, 6x6,
``added_mass_period`` 0: once) and ``inertia`` read from the node, and a
sway rigid body of a quarter of the wing's mass closed over 5 ms
exchanges with the flight stack's side of docs/cosimulation.md "The stable
recipe" -- ``(M_b + A) u1 = F_ext + W(u0) + A u0 - bias``, the update of
beam/coupling.py ``Cosimulation(..., scheme="added_mass")``.  The loose
exchange at the same ratio grows (the mechanism the recipe fixes): the
loose loop through ROS is otherwise tested only at stable ratios
(test_lockstep_ros.py, ratio 2 in sway)."""

import numpy as np
import pytest
from geometry_msgs.msg import InertiaStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from strainbeam_ros.beam.coupling import DOFS, Cosimulation, RigidBody, added_mass
from strainbeam_ros.formats.model_file import load_model
from strainbeam_ros.node import messages as ros_msgs
from strainbeam_ros.node.startup import make_transient
from test_lockstep import DT, PERIOD_NS, SMALL_WING, T0_NS, lockstep_params
from test_lockstep_ros import RosWing, node_params

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
J = DOFS.index("y")
RATIO = 0.25            # body mass / wing mass: loose grows x A_yy / m_body = 4 per exchange


@pytest.fixture
def wing_file(tmp_path):
    p = tmp_path / "small_wing.yaml"
    p.write_text(SMALL_WING)
    return p


def sway_body(mass, size):
    F = np.zeros(6)
    F[J] = size
    return RigidBody(mass, inertia_cm=np.eye(3), dofs=("y",), force=lambda t, b: F)


def close(ros, n, T, make_body):
    """n exchanges of a rigid body through ROS with the update of
    Cosimulation.step: loose, or the added-mass recipe with A (6x6 about
    B's origin).  ``make_body() -> (RigidBody, A or None)`` is called after
    the first exchange, whose sample (at rest: w = 0, u = 0) does not
    depend on the body: the node publishes the added mass and the inertia
    on its first tick.  ``T``: the root wrench to B's origin.  Returns the
    accelerations (n+1, 6) [m/s^2; rad/s^2]."""
    b, A, us = None, None, [np.zeros(6)]
    for k in range(n):
        u0 = us[-1]
        w = np.zeros(3) if b is None else b.velocity[3:] + DT * u0[3:]
        Fr, Mr = ros.exchange(w, u0[:3], T0_NS + k * PERIOD_NS)
        if b is None:
            b, A = make_body()
        W = T @ np.concatenate([Fr, Mr])
        f = b.external(0.0) + W - b.bias(w)
        M = b.M6
        if A is not None:                 # (M_b + A) u1 = F_ext + W(u0) + A u0 - bias
            f, M = f + A @ u0, M + A
        u1 = np.zeros(6)
        u1[b.free] = np.linalg.solve(M[np.ix_(b.free, b.free)], f[b.free])
        b.velocity = b.velocity + 0.5 * DT * (u0 + u1)
        b.accel = u1
        us.append(u1)
    return np.array(us)


def transform(wing_file):
    """T(p_root): the root wrench about B's origin (Cosimulation's)."""
    sim = make_transient(load_model(wing_file), lockstep_params(wing_file))
    return Cosimulation(sim, sway_body(1.0, 0.0), DT, scheme="loose")._T[0]


def start(probe, start_node, wing_file):
    """wing_node in lockstep with added_mass/wing and inertia subscribed
    (latched, computed once on the first tick with a subscriber)."""
    node = start_node(node_params(wing_file, added_mass_period=0.0,
                                  mass_properties_period=0.0))
    added = probe.collect("added_mass/wing", Float64MultiArray, qos=LATCHED)
    inertia = probe.collect("inertia", InertiaStamped, qos=LATCHED)
    probe.spin_until(lambda: probe.node.count_publishers("added_mass/wing")
                     and probe.node.count_publishers("inertia"), 60,
                     "the node's added mass and inertia")
    ros = RosWing(probe, node)            # waits for the lockstep topics and settles

    def published():
        probe.spin_until(lambda: added and inertia, 30, "added_mass/wing and inertia")
        msg = added[-1][1]
        assert [d.label for d in msg.layout.dim] == list(ros_msgs.ADDED_MASS_LABELS)
        return (ros_msgs.multiarray_to_numpy(msg),
                ros_msgs.inertia_to_numpy(inertia[-1][1])[0])
    return node, ros, published


def test_published_added_mass_closes_sway_at_a_quarter_of_the_wing_mass(
        probe, start_node, wing_file):
    """The published 6x6 is beam.coupling.added_mass of an offline
    Transient of the same model (node.startup.make_transient, the node's
    parameters) at the same state (one step of the first sample: at rest,
    nothing held) to round-off; the wing's mass from ``inertia`` is 0.75
    kg/m x 4 m.  The body (0.75 kg) under 1 N, the recipe with that A
    through ROS for 300 exchanges: bit for bit Cosimulation's added_mass
    scheme given the same A (doubles pass unchanged through the messages),
    bounded (never above F / (m_body + m_wing) by more than 1 %: measured
    1e-4, the wing's flexible overshoot; loose multiplies by 4 per
    exchange), the exchange-to-exchange oscillation decayed by 1e3, and at
    the end the uniform acceleration F / (m_body + m_wing) (Newton's
    second law) to 1e-6 of it, the tolerance of test/beam/test_coupling.py's
    same check (the damped wing's transient has died out after 300
    exchanges; measured 2e-10)."""
    node, ros, published = start(probe, start_node, wing_file)
    T, got, n = transform(wing_file), {}, 300

    def make_body():
        got["A"], got["m"] = published()
        got["A_o"] = T @ got["A"]          # rows about B's origin (columns already are)
        return sway_body(RATIO * got["m"], 1.0), got["A_o"]
    u = close(ros, n, T, make_body)
    assert node.stop() == 0

    # the published matrix against the library at the same state
    assert got["m"] == pytest.approx(3.0, rel=1e-12)
    off = make_transient(load_model(wing_file), lockstep_params(wing_file))
    off.set_body_motion(np.zeros(3), np.zeros(3), np.zeros(3))
    off.step(DT)
    A_lib = added_mass(off, DT)["wing"]
    assert np.abs(got["A"] - A_lib).max() <= 1e-12 * np.abs(A_lib).max()
    assert 0.99 * 3.0 < got["A"][J, J] < 1.001 * 3.0     # sway: the whole wing

    # the loop through ROS is the library's recipe with the published A
    lib = Cosimulation(make_transient(load_model(wing_file), lockstep_params(wing_file)),
                       sway_body(RATIO * got["m"], 1.0), DT, scheme="added_mass",
                       added_mass_matrix=got["A_o"])
    assert np.array_equal(u, lib.run(n)["u"])

    uj = u[:, J]
    m = RATIO * got["m"] + got["m"]
    assert np.abs(uj).max() <= 1.01 / m
    d = np.abs(np.diff(uj))
    assert d[-20:].max() < 1e-3 * d[5:25].max()
    assert abs(uj[-1] - 1.0 / m) <= 1e-6 / m


def test_loose_at_the_same_ratio_grows_by_the_published_added_mass(
        probe, start_node, wing_file):
    """The same body loose (the one-exchange lag, no A on its side), a
    force of 1e-6 N so that 10 exchanges stay within what the wing's Newton
    iteration converges on (0.3 m/s^2 at the end): bit for bit
    Cosimulation's loose loop, and the exchange-to-exchange difference
    alternates in sign and grows by A_yy / m_body = 4 per exchange
    (published A_yy): the lagged wrench W(u0) ~ -A u0 makes u1 ~ (F -
    A_yy u0) / m_body, to 1 % (the wing's flexible response within a step;
    measured 1e-4)."""
    node, ros, published = start(probe, start_node, wing_file)
    T, got, n = transform(wing_file), {}, 10

    def make_body():
        got["A"], got["m"] = published()
        return sway_body(RATIO * got["m"], 1e-6), None
    u = close(ros, n, T, make_body)
    assert node.stop() == 0
    lib = Cosimulation(make_transient(load_model(wing_file), lockstep_params(wing_file)),
                       sway_body(RATIO * got["m"], 1e-6), DT, scheme="loose")
    assert np.array_equal(u, lib.run(n)["u"])
    d = np.diff(u[:, J])
    amp = d[2:] / d[1:-1]
    assert np.all(amp < 0)
    assert np.abs(-amp / (got["A"][J, J] / (RATIO * got["m"])) - 1.0).max() <= 1e-2
