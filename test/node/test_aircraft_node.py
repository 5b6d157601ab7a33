"""The aircraft in one node, end to end over DDS: config/hale_aircraft.yaml
(named relative, found in the package's config folder) in one wing_node;
``body_wrench`` beside the four ``root_wrench/<member>``, the latched mass
properties and added mass with their documented layout."""

import numpy as np
import pytest
from geometry_msgs.msg import InertiaStamped, WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from strainbeam_ros.node import messages as ros_msgs

MEMBERS = ("wing_right", "wing_left", "tail_right", "tail_left")
#: root points of config/hale_aircraft.yaml [m, B] (its root.position)
ROOTS = {"wing_right": (0.0, 0.0, 0.0), "wing_left": (0.0, 0.0, 0.0),
         "tail_right": (-10.0, 0.0, 0.0), "tail_left": (-10.0, 0.0, 0.0)}
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _key(msg):
    return (msg.header.stamp.sec, msg.header.stamp.nanosec)


def test_one_node_aircraft(probe, inproc_node):
    ref = np.array([-1.0, 0.0, 0.5])
    node = inproc_node(model_file="hale_aircraft.yaml", start_static=True,
                       wrench_reference=list(ref), mass_properties_period=0.5)
    assert node.model_file.endswith("config/hale_aircraft.yaml")
    assert sorted(node.pub_root) == sorted(MEMBERS)
    roots = {m: probe.collect(f"root_wrench/{m}", WrenchStamped) for m in MEMBERS}
    body = probe.collect("body_wrench", WrenchStamped)
    probe.spin_until(lambda: len(body) > 5 and all(len(v) > 5 for v in roots.values()), 60,
                     "body and root wrenches")
    # the body wrench of a stamp is the sum of that stamp's root wrenches
    # with the moments moved from each root point to wrench_reference
    by_stamp = {m: {_key(msg): msg for _, msg in v} for m, v in roots.items()}
    checked = 0
    for _, msg in body:
        k = _key(msg)
        if not all(k in by_stamp[m] for m in MEMBERS):
            continue          # best effort: one of them may be lost or still coming
        F = np.zeros(3)
        M = np.zeros(3)
        for m in MEMBERS:
            f, mo = ros_msgs.wrench_to_numpy(by_stamp[m][k])
            F += f
            M += mo + np.cross(np.array(ROOTS[m]) - ref, f)
        fb, mb = ros_msgs.wrench_to_numpy(msg)
        np.testing.assert_allclose(fb, F, rtol=0, atol=1e-9 * (1 + np.abs(F).max()))
        np.testing.assert_allclose(mb, M, rtol=0, atol=1e-9 * (1 + np.abs(M).max()))
        assert msg.header.frame_id == "base_link"
        checked += 1
    assert checked >= 3
    # at the static aeroelastic trim each wing's lift carries its own weight
    # (the file's root incidence): the body carries about the tail's weight
    fz = ros_msgs.wrench_to_numpy(body[-1][1])[0][2]
    assert fz == pytest.approx(-2 * 2.5 * 0.3 * 9.81, rel=0.2)

    # mass properties: latched (subscribed after they were first due)
    inertia = probe.collect("inertia", InertiaStamped, qos=LATCHED)
    inertia_r = probe.collect("inertia/wing_right", InertiaStamped, qos=LATCHED)
    probe.spin_until(lambda: inertia and inertia_r, 30, "mass properties")
    m, com, J = ros_msgs.inertia_to_numpy(inertia[-1][1])
    assert m == pytest.approx(25.5, rel=1e-12)       # 2 x 16 m x 0.75 + 2 x 2.5 m x 0.3
    assert abs(com[1]) < 1e-9 and -1.0 < com[0] < 0.0   # symmetric; the tail pulls it aft
    np.testing.assert_allclose(J, J.T, rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(J) > 0)
    mr, comr, _ = ros_msgs.inertia_to_numpy(inertia_r[-1][1])
    assert mr == pytest.approx(12.0, rel=1e-12) and comr[1] == pytest.approx(-8.0, abs=0.1)
    assert inertia[-1][1].header.frame_id == "base_link"

    # added mass: 6x6, labelled rows (wrench) and columns (acceleration)
    added = probe.collect("added_mass", Float64MultiArray, qos=LATCHED)
    added_r = probe.collect("added_mass/wing_right", Float64MultiArray, qos=LATCHED)
    probe.spin_until(lambda: added and added_r, 60, "added mass")
    msg = added[-1][1]
    assert [d.label for d in msg.layout.dim] == list(ros_msgs.ADDED_MASS_LABELS)
    assert [(d.size, d.stride) for d in msg.layout.dim] == [(6, 36), (6, 6)]
    A = ros_msgs.multiarray_to_numpy(msg)
    # sway (spanwise): extension does not yield within one 10 ms exchange,
    # the whole mass is in it (docs/cosimulation.md); plunge keeps a part
    assert 0.98 * 25.5 < A[1, 1] <= 1.001 * 25.5
    assert 0.0 < A[2, 2] < 0.5 * 25.5
    Ar = ros_msgs.multiarray_to_numpy(added_r[-1][1])
    assert 0.98 * 12.0 < Ar[1, 1] <= 1.001 * 12.0
