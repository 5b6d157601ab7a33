"""wing_node in this process: wrench messages in, poses, strain, gauges and
markers out, against the engine.

References: the engine's own ``solve_static`` (the node must add no
physics) and the frame rules of docs/node.md.  The simulation logic itself
(held loads settling to the static solution, timeouts, the marker schedule)
is tested on the core with a fake clock in test_sim.py; these tests check
the ROS path end to end, with conditions waited for rather than timed.
"""

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray, WrenchStamped
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from conftest import wait_positions
from strainbeam_ros.node import messages as ros_msgs
from strainbeam_ros.node.sim import WingSim
from strainbeam_ros.node.wing_node import WingNode
from strainbeam_ros.beam.loads import DistributedLoad, LoadSet, PointLoad
from strainbeam_ros.formats.model_file import load_model
from strainbeam_ros.beam.static import solve_static

F_TIP = np.array([0.0, 0.0, 10.0])      # N; PL^2/EI = 0.2: clearly nonlinear-free-ish


def _wrench(f, m=(0.0, 0.0, 0.0), frame=""):
    return ros_msgs.wrench_stamped(f, m, frame)


def _send(probe, node, topic, msg):
    pub = probe.publisher(topic, WrenchStamped)
    probe.publish_matched(pub, msg)
    return pub


def _static_via_service(probe, node, topic, msg, expect, atol):
    """Send a load, let the node take it, call ~/solve_static while paused
    and return the published positions once they are within atol of
    ``expect`` (the test's reference; a wrong solution times out)."""
    poses = probe.collect("poses", PoseArray)
    probe.spin_until(lambda: len(poses) > 0, 20, "poses")
    assert probe.call(SetBool, "wing_node/pause", SetBool.Request(data=True)).success
    _send(probe, node, topic, msg)
    key = topic.split("/", 1)[1]
    probe.spin_until(lambda: key in node.core.point_loads or key in node.core.distributed_loads,
                     20, f"load on {topic}")
    r = probe.call(Trigger, "wing_node/solve_static")
    assert r.success, r.message
    return wait_positions(probe, poses, expect, atol, what="poses after solve_static")


@pytest.mark.parametrize("frame,follower", [("", False), ("base_link", False),
                                            ("base_link/tip", True)])
def test_point_load_frames_dead_and_follower(probe, inproc_node, tiny_model, frame, follower):
    """Frame rule: '' or frame_id = dead (body components), '<frame_id>/tip'
    = follower (local components).  Checked against solve_static with the
    matching PointLoad; a moment about the local y axis makes the two
    differ by far more than the tolerance."""
    node = inproc_node(model_file=str(tiny_model))
    f = np.array([0.0, 0.0, 15.0])
    m = np.array([0.0, -8.0, 0.0])
    model = load_model(tiny_model)
    tip = model.stations["tip"].node
    ref = solve_static(model, LoadSet(point=[PointLoad(tip, f, m, follower=follower)]))
    other = solve_static(model, LoadSet(point=[PointLoad(tip, f, m, follower=not follower)]))
    span = 1.0
    P = _static_via_service(probe, node, "loads/tip", _wrench(f, m, frame), ref.H[:, 0],
                            1e-7 * span)
    np.testing.assert_allclose(P, ref.H[:, 0], atol=1e-7 * span)
    assert np.max(np.abs(other.H[:, 0] - ref.H[:, 0])) > 1e-2 * span
    assert node.core.point_loads["tip"].follower is follower


@pytest.mark.parametrize("frame,follower", [("", False), ("base_link/wing", True)])
def test_distributed_load_dead_and_follower(probe, inproc_node, tiny_model, frame, follower):
    """distributed_loads/<member>: force per unit length, uniform over the
    member, same frame rule with '<frame_id>/<member>'."""
    node = inproc_node(model_file=str(tiny_model))
    q = np.array([3.0, 0.0, 20.0])          # N/m: chordwise and vertical
    mq = np.array([0.0, 0.0, 0.0])
    model = load_model(tiny_model)
    ref = solve_static(model, LoadSet(distributed=[DistributedLoad("wing", q, mq,
                                                                   follower=follower)]))
    P = _static_via_service(probe, node, "distributed_loads/wing", _wrench(q, mq, frame),
                            ref.H[:, 0], 1e-7)
    np.testing.assert_allclose(P, ref.H[:, 0], atol=1e-7)
    tip = model.stations["tip"].node
    assert ref.H[tip, 0, 2] > 0.02


def test_gauges_follow_strain_with_bias(probe, inproc_node, tiny_model):
    """gauges = gauge_strains of the published strain, plus gauge_bias;
    parameter gauges are appended after the model's."""
    from strainbeam_ros.beam.outputs import gauge_strains
    node = inproc_node(model_file=str(tiny_model), gauge_bias=1.0e-4,
                       gauges=["tip_top wing 1.0 0.0 0.01"])
    gauges = probe.collect("gauges", Float64MultiArray)
    model = load_model(tiny_model)
    tip = model.stations["tip"].node
    ref = solve_static(model, LoadSet(point=[PointLoad(tip, F_TIP, np.zeros(3))]))
    _static_via_service(probe, node, "loads/tip", _wrench(F_TIP), ref.H[:, 0], 1e-7)
    expect = np.asarray(gauge_strains(model, ref.eps), float).ravel() + 1.0e-4

    def latest_close():
        if not gauges:
            return False
        g = ros_msgs.multiarray_to_numpy(gauges[-1][1])
        return len(g) == 3 and np.allclose(g[:2], expect, rtol=1e-6, atol=1e-12)
    probe.spin_until(latest_close, 20, "gauges of the static state")
    g = ros_msgs.multiarray_to_numpy(gauges[-1][1])
    assert gauges[-1][1].layout.dim[0].label == "gauge"
    # the gauge map of the published strain, exactly (same state)
    np.testing.assert_allclose(g[:2], np.asarray(gauge_strains(model, node.core.eps),
                                                 float).ravel() + 1.0e-4, rtol=1e-9, atol=1e-12)
    assert g[0] < 1.0e-4 < g[1] or g[1] < 1.0e-4 < g[0]   # upper and lower opposite
    assert node.core.gauge_names == ["root_upper", "root_lower", "tip_top"]


def test_markers_and_load_timeout(probe, inproc_node, tiny_model):
    """markers: a beam strip, node frames and one arrow per load; a load not
    renewed within load_timeout is dropped (its arrow deleted)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from visualization_msgs.msg import Marker, MarkerArray
    node = inproc_node(model_file=str(tiny_model), load_timeout=0.3, markers_rate_hz=20.0)
    markers = probe.collect("markers", MarkerArray,
                            qos=QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
    probe.spin_until(lambda: len(markers) > 0, 20, "markers")
    _send(probe, node, "loads/tip", _wrench([0.0, 0.0, 5.0]))
    probe.spin_until(lambda: any(m.ns == "loads" and m.action == Marker.ADD
                                 for m in markers[-1][1].markers), 20, "a load arrow")
    ma = markers[-1][1].markers
    by_ns = {}
    for m in ma:
        by_ns.setdefault(m.ns, []).append(m)
    assert by_ns["beam"][0].type == Marker.LINE_STRIP
    assert len(by_ns["beam"][0].points) == load_model(tiny_model).n_nodes
    assert by_ns["frames"][0].type == Marker.LINE_LIST
    assert len(by_ns["frames"][0].points) == 6 * load_model(tiny_model).n_nodes
    (arrow,) = by_ns["loads"]
    assert arrow.type == Marker.ARROW and arrow.header.frame_id == "base_link"
    assert arrow.points[1].z > arrow.points[0].z          # pointing up
    # the rerun mirror's arrow rule: default_load_scale m per N, fixed for the model
    from strainbeam_ros.viz.geometry import default_load_scale
    length = arrow.points[1].z - arrow.points[0].z
    assert abs(length - 5.0 * default_load_scale(load_model(tiny_model))) < 1e-9
    # no renewal: dropped after 0.3 s, the arrow is deleted
    probe.spin_until(lambda: "tip" not in node.core.point_loads, 10, "load timeout")
    probe.spin_until(lambda: any(m.ns == "loads" and m.action == Marker.DELETE
                                 for _, a in markers for m in a.markers), 10, "arrow deleted")
    # markers keep coming (their 1-in-5 tick schedule: test_sim.py)
    n0 = len(markers)
    probe.spin_until(lambda: len(markers) > n0 + 2, 10, "more markers")


def test_node_is_a_node_and_subclasses(probe, inproc_node, tiny_model):
    """WingNode is a module-level rclpy Node class: isinstance works, and a
    subclass can swap the core (here: one that counts its ticks)."""
    from rclpy.node import Node

    class Counting(WingSim):
        count = 0

        def tick(self, *a, **kw):
            Counting.count += 1
            return super().tick(*a, **kw)

    class MyNode(WingNode):
        def make_core(self, params):
            return Counting.from_params(params)

    node = inproc_node(model_file=str(tiny_model), cls=MyNode)
    assert isinstance(node, WingNode) and isinstance(node, Node)
    assert isinstance(node.core, Counting)
    poses = probe.collect("poses", PoseArray)
    probe.spin_until(lambda: len(poses) > 3 and Counting.count > 3, 10, "ticks of the subclass")
