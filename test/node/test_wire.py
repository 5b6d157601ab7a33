"""node/wire.py: the per-tick messages kept serialized and refilled in
place deserialize to exactly the message node/messages.py builds (every
field equal, bit for bit), on every refill, and are as long as rclpy's
serialization of it (the alignment padding between fields is not
initialised by the serializer, so the bytes themselves are not compared);
no ROS graph needed."""

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu

from strainbeam_ros.node import messages as ros_msgs
from strainbeam_ros.node.wire import Wire, WireError, Wires, stamp_parts

rng = np.random.default_rng(18)


def frames(n):
    H = np.zeros((n, 4, 3))
    H[:, 0] = rng.normal(size=(n, 3))
    for i in range(n):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        H[i, 1:] = q.T * np.sign(np.linalg.det(q))
    return H


def same(raw, msg):
    """raw deserializes to msg (field by field) and has its serialized size."""
    back = deserialize_message(raw, type(msg))
    return back == msg and len(raw) == len(serialize_message(msg))


def stamps():
    return [0, 1, 999_999_999, 1_797_750_546_847_339_350, 12_345_678_901_234]


def test_stamp_parts_split_as_time_from_ns():
    for ns in stamps() + [-5]:
        t = ros_msgs.time_from_ns(ns)
        assert stamp_parts(ns) == (t.sec, t.nanosec)


def test_poses_equal_the_serialized_message_on_every_refill():
    w = Wires()
    for n in (33, 33, 5, 33):          # refills, and another node count
        H = frames(n)
        for ns in stamps():
            raw = w.poses(H, "wing_root", *stamp_parts(ns))
            msg = ros_msgs.pose_array(H, "wing_root", ros_msgs.time_from_ns(ns))
            assert same(raw, msg)
    back = deserialize_message(raw, PoseArray)
    P, _ = ros_msgs.pose_array_to_numpy(back)
    assert np.array_equal(P, H[:, 0]) and back.header.frame_id == "wing_root"


def test_wrench_imu_and_multiarray_equal_the_serialized_messages():
    w = Wires()
    for _ in range(3):
        f, m = rng.normal(size=3), rng.normal(size=3)
        for ns in stamps():
            sp = stamp_parts(ns)
            t = ros_msgs.time_from_ns(ns)
            assert same(w.wrench("wing", "base_link", f, m, *sp),
                        ros_msgs.wrench_stamped(f, m, "base_link", t))
            for q in (None, rng.normal(size=4), None):
                assert same(w.imu("tip", "base_link/tip", f, m, q, *sp),
                            ros_msgs.imu_message(f, m, q, "base_link/tip", t))
        for shape, labels in (((16, 4), ("element", "component")), ((5,), ("gauge",)),
                              ((0,), ("gauge",))):
            a = rng.normal(size=shape)
            assert same(w.multiarray(str(shape), a, labels), ros_msgs.multiarray(a, labels))
    back = deserialize_message(w.imu("tip", "base_link/tip", f, m, None, 3, 4), Imu)
    assert back.orientation_covariance[0] == -1.0 and back.header.stamp.sec == 3
    assert np.array_equal(ros_msgs.imu_to_numpy(back)[1], f)
    assert isinstance(deserialize_message(w.wrench("wing", "b", f, m, 0, 0), WrenchStamped),
                      WrenchStamped)
    # and the comparison tells one ulp apart
    assert not same(w.multiarray("g", np.ones(5), ("gauge",)),
                    ros_msgs.multiarray(np.full(5, np.nextafter(1.0, 2.0)), ("gauge",)))


def test_a_block_that_is_not_one_run_of_doubles_is_refused():
    def put(msg, vals):            # two fields apart: orientation and angular velocity
        o, a = msg.orientation, msg.angular_velocity
        o.x, a.x = vals
    with pytest.raises(WireError):
        Wire(Imu, {"split": (2, put)})


def test_subscriber_counts_refresh_once_per_interval():
    """SubscriberCounts queries each publisher at most once per refresh
    interval (round(0.1 s * rate) ticks) and sees a late subscriber from the
    next interval on."""
    from strainbeam_ros.node.wire import SubscriberCounts

    class Pub:
        def __init__(self):
            self.count, self.calls = 0, 0

        def get_subscription_count(self):
            self.calls += 1
            return self.count

    subs = SubscriberCounts(0.1, 1000.0)
    assert subs.every == 100
    a, b = Pub(), Pub()
    seen = []
    for tick in range(300):
        if tick == 150:
            a.count = 1                    # a subscriber comes late
        seen.append(subs(a, tick))
        subs(a, tick)
        subs(b, tick)
    assert a.calls == 3 and b.calls == 3   # one query per interval each
    assert not any(seen[:200]) and all(seen[200:])
    assert SubscriberCounts(0.1, 5.0).every == 1      # slow rates: every tick
