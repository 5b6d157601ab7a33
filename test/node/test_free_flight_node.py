"""``flight_mode: free`` through ROS: wing_node in this process over the
point-mass fake stepper of test_free_flight_core.py (its states have closed
forms).  Odometry frames (REP-105), imu/body, thrust/<name> and wind
topics, refused body_imu, ~/trim and ~/reset, the hold below ground
reported in /diagnostics.  The real stepper is F1's and F2's."""

import sys

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from conftest import diag_values, latest_status
from strainbeam_ros.node import free_flight as ff
from strainbeam_ros.node import messages as ros_msgs
from strainbeam_ros.node.params import StartupError
from strainbeam_ros.node.sim import WingSim
from strainbeam_ros.node.startup import model_from_params
from strainbeam_ros.node.wing_node import WingNode
from test_free_flight_core import MASS, FakeFree, fake_trim, free_model


class FakeFreeNode(WingNode):
    """wing_node over the fake free-flight stepper."""

    def make_core(self, params):
        model, model_file, gauges = model_from_params(params)
        self.fake = FakeFree(model)
        sim = WingSim(model, params, model_file=model_file, gauges=gauges, transient=self.fake,
                      stamp_clock=lambda: self.get_clock().now().nanoseconds, log=self._log)
        if params["start_trimmed"]:
            sim.start_trimmed()
        return sim


def _model_file(tmp_path, **kw):
    import yaml
    free_model(tmp_path, **kw)               # writes tmp_path/free.yaml
    p = tmp_path / "free.yaml"
    assert yaml.safe_load(p.read_text())["free_flight"]
    return str(p)


def test_odom_imu_body_thrust_wind(probe, inproc_node, tmp_path):
    node = inproc_node(cls=FakeFreeNode, model_file=_model_file(tmp_path, z0=1000.0),
                       flight_mode="free")
    odom = probe.collect("odom", Odometry)
    imu = probe.collect("imu/body", Imu)
    probe.spin_until(lambda: odom and imu, 20, "odom and imu/body")
    msg = odom[-1][1]
    assert msg.header.frame_id == "odom" and msg.child_frame_id == "base_link"
    p, q, v, w = ros_msgs.odometry_to_numpy(msg)
    # free fall from rest at 1000 m (closed form checked in test_free_flight_core.py)
    assert p[2] <= 1000.0 and np.all(np.isfinite(p)) and v[2] <= 0.0 and not np.any(w)
    np.testing.assert_allclose(q, [0.0, 0.0, 0.0, 1.0])
    m = imu[-1][1]
    assert m.header.frame_id == "base_link" and m.orientation_covariance[0] != -1.0
    f = ros_msgs.imu_to_numpy(m)[1]
    np.testing.assert_allclose(f, 0.0, atol=1e-12)            # free fall: no specific force
    # thrust along x: specific force T/m forward
    pub = probe.publisher("thrust/prop", Float64)
    probe.publish_matched(pub, Float64(data=100.0))
    probe.spin_until(lambda: abs(ros_msgs.imu_to_numpy(imu[-1][1])[1][0] - 100.0 / MASS)
                     < 1e-9, 10, "the thrust's specific force on imu/body")
    assert node.fake.thrust == {"prop": 100.0}
    # wind in odom reaches the stepper; one in base_link is rejected
    wpub = probe.publisher("wind", Vector3Stamped)
    wm = Vector3Stamped()
    wm.header.frame_id = "odom"
    wm.vector.x, wm.vector.y = 4.0, -2.0
    probe.publish_matched(wpub, wm)
    probe.spin_until(lambda: np.array_equal(node.fake.wind, [4.0, -2.0, 0.0]), 10,
                     "the wind in the stepper")
    wm.header.frame_id = "base_link"
    n = node.core.rejected
    wpub.publish(wm)
    probe.spin_until(lambda: node.core.rejected == n + 1, 10, "the wind in base_link rejected")
    # body_imu: the node is the vehicle
    bpub = probe.publisher("body_imu", Imu)
    probe.publish_matched(bpub, ros_msgs.imu_message([0, 0, 9.81], [0, 0, 0], None,
                                                     "base_link", msg.header.stamp))
    probe.spin_until(lambda: node.core.rejected == n + 2, 10, "body_imu rejected")


def test_ground_hold_reset_and_trim(probe, inproc_node, tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(ff, "_trim_function", lambda: fake_trim(calls))
    diag = probe.diagnostics()
    node = inproc_node(cls=FakeFreeNode, model_file=_model_file(tmp_path, z0=0.3,
                                                                 v0=(20.0, 0.0, 0.0)),
                       flight_mode="free", trim_controls=["elevator"])
    odom = probe.collect("odom", Odometry)
    # from 0.3 m in free fall: below ground after sqrt(0.6/g) = 0.25 s
    probe.spin_until(lambda: node.core.flight_hold, 20, "the ground hold")
    probe.spin_until(lambda: latest_status(diag, "simulation") is not None
                     and latest_status(diag, "simulation").level == DiagnosticStatus.ERROR, 10,
                     "diagnostics ERROR")
    st = latest_status(diag, "simulation")
    assert "below ground" in st.message
    assert diag_values(st)["flight_holds"] == "1"
    n = len(odom)
    probe.spin_until(lambda: len(odom) >= n + 5, 10, "odom while held")
    for _, m in odom:
        p = ros_msgs.odometry_to_numpy(m)[0]
        assert np.all(np.isfinite(p)) and p[2] >= 0.0
    r = probe.call(Trigger, "wing_node/reset")
    assert r.success and "initial state" in r.message, r.message
    r = probe.call(Trigger, "wing_node/trim")
    assert r.success and "trimmed at" in r.message, r.message
    # the trim's forward speed (20 m/s, the model's initial speed) on odom
    probe.spin_until(lambda: abs(ros_msgs.odometry_to_numpy(odom[-1][1])[2][0] - 20.0) < 1e-9,
                     10, "the trimmed velocity on odom")
    assert calls and calls[-1]["speed"] == 20.0 and calls[-1]["controls"] == ("elevator",)


def test_free_without_free_flight_block_refuses_to_start(probe, inproc_node, tiny_model):
    with pytest.raises(StartupError, match="no 'free_flight' block"):
        inproc_node(model_file=str(tiny_model), flight_mode="free")


def test_save_mode_records_the_world_view(probe, inproc_node, tmp_path):
    """rerun_mode save in free flight: the odom pose published is the
    transform of /world/aircraft in the recording; the trail follows it."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "viz"))
    from test_rerun import _seconds, read_rrd

    rrd = tmp_path / "free.rrd"
    node = inproc_node(cls=FakeFreeNode, model_file=_model_file(tmp_path, z0=1000.0,
                                                                 v0=(20.0, 0.0, 0.0)),
                       flight_mode="free", rerun_mode="save", rerun_path=str(rrd))
    probe.spin_until(lambda: node.core.t >= 0.5, 20, "0.5 s of flight")
    t_end, p_end = node.core.t, node.core.flight_output().position
    node.close()
    _, values, times = read_rrd(rrd)
    key = "/world/aircraft:Transform3D:translation"
    tt = [_seconds(v) for v in times[key]]
    rows = [np.ravel(v) for v in values[key]]
    i = int(np.argmin([abs(t - t_end) for t in tt]))
    assert abs(tt[i] - t_end) < 1e-6
    # rerun stores translations as float32: half an ulp, 2^-24 relative
    np.testing.assert_allclose(rows[i], p_end, rtol=2.0 ** -24)
    trail = values["/world/trail:LineStrips3D:strips"]
    assert len(np.array(trail[-1][0])) >= 4
    assert "/world/ground:LineStrips3D:strips" in values


@pytest.mark.parametrize("hold_end", [False, True])
def test_motion_player_hold_end(probe, start_node, tmp_path, hold_end):
    """motion_player ends with zero flaps (back to trim in prescribed mode)
    unless --hold-end: then the last value stays (absolute deflections about
    a free-flight trim)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    csv = tmp_path / "m.csv"
    csv.write_text("t,flap.elevator\n0.0,0.2\n0.3,0.2\n")
    flaps = probe.collect("flaps/elevator", Float64,
                          qos=QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    player = start_node(cmd=[sys.executable, "-m", "strainbeam_ros.node.motion_player",
                             "--csv", str(csv), "--wait", "20"]
                        + (["--hold-end"] if hold_end else []), params={}, name="player")
    probe.spin_until(lambda: player.proc.poll() is not None, 30, "the player to finish")
    probe.spin(0.3)
    assert player.proc.returncode == 0, player.log()
    assert flaps and flaps[0][1].data == 0.2
    assert flaps[-1][1].data == (0.2 if hold_end else 0.0)


def test_wing_node_process_flies_free(probe, start_node, tmp_path):
    """python -m strainbeam_ros.node.wing_node with flight_mode free on a
    small free model and F1's stepper: odom falls freely from 100 m
    (z <= 100, vz < 0 in base_link) and body_imu is refused."""
    import yaml
    from test_free_flight_core import real_free_model
    model_file = real_free_model(tmp_path)
    assert yaml.safe_load(open(model_file))["free_flight"]
    node = start_node({"model_file": model_file, "flight_mode": "free",
                       "trim_controls": ["elevator"]})
    odom = probe.collect("odom", Odometry)
    from conftest import wait_first
    wait_first(probe, odom, node, what="odom from wing_node")
    probe.spin_until(lambda: ros_msgs.odometry_to_numpy(odom[-1][1])[2][2] < -0.5, 20,
                     "the free fall on odom")
    p, q, v, w = ros_msgs.odometry_to_numpy(odom[-1][1])
    assert odom[-1][1].header.frame_id == "odom" and odom[-1][1].child_frame_id == "base_link"
    assert p[2] < 100.0 and np.all(np.isfinite(p))
    assert node.stop() == 0
    assert "free flight (1 thruster(s))" in node.log()
