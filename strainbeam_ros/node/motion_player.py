"""``motion_player``: replay a body-motion CSV onto ``body_imu`` for ``wing_node``.

Examples::

    motion_player --csv config/manoeuvre.csv
    motion_player --csv config/manoeuvre.csv --use-sim-time      # /clock lockstep
    motion_player --csv px4_log.csv --axes FRD --frame-id base_link_frd

Every ``1/rate`` seconds it publishes the table's values at the time since
start (piecewise linear; see :mod:`strainbeam_ros.node.motion_schedule`)
as sensor_msgs/Imu on ``body_imu``: ``angular_velocity`` and
``linear_acceleration`` (the specific force, +9.81 up at rest),
``orientation_covariance[0] = -1`` (no attitude), ``header.frame_id`` the
node's ``frame_id``, stamped with the player's clock; with columns
``ax,ay,az`` also geometry_msgs/AccelStamped on ``body_accel``; with
``gx,gy,gz`` geometry_msgs/Vector3Stamped on ``gust`` (best effort QoS, as
an IMU driver); with ``flap.<name>`` std_msgs/Float64 on ``flaps/<name>``
(reliable, like loads), and at the end a zero gust and zero flaps (back to
trim; not with ``--hold-end``).  ``--axes FRD`` negates y and z of every
vector (the table is FLU; send it as an FRD stack would, for a node with
``body_axes: FRD``).  After the table's last time (or ``--duration``) it
stops; wing_node returns to its model's gravity after
``body_motion_timeout``.  With ``--use-sim-time`` the time base is /clock
(``wing_node`` with ``publish_clock: true``): the table plays in
simulated time, one sample per /clock tick at most, and the player stops
when /clock stands still for 5 s.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import rclpy
import rclpy.duration
import rclpy.parameter
from geometry_msgs.msg import AccelStamped, Vector3Stamped
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from .common import topic_token
from .flight import FRD_TO_FLU
from .load_schedule import PlayerError
from .motion_schedule import MotionTable, check_rate, read_motion_csv
from .player import play, run_notes, spin_timer, start_clock, wait_for_subscribers


def build_parser():
    p = argparse.ArgumentParser(
        prog="motion_player",
        description="Replay body motion (angular velocity, specific force) onto body_imu.",
        epilog="ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/left_wing).")
    p.add_argument("--csv", required=True, metavar="FILE",
                   help="body motion table t,wx,wy,wz,fx,fy,fz[,ax,ay,az] (FLU, SI units)")
    p.add_argument("--rate", type=float, default=100.0, help="publish rate [Hz] (default 100)")
    p.add_argument("--duration", type=float, default=None,
                   help="seconds to play (default: the table's last time)")
    p.add_argument("--axes", choices=("FLU", "FRD"), default="FLU",
                   help="axes to send in (the node's body_axes; default FLU)")
    p.add_argument("--frame-id", default="base_link",
                   help="header.frame_id of the messages (default base_link)")
    p.add_argument("--namespace", default="", help="namespace of the wing_node")
    p.add_argument("--wait", type=float, default=5.0,
                   help="seconds to wait for wing_node to subscribe (default 5)")
    p.add_argument("--subscribers", type=int, default=1, metavar="N",
                   help="subscribers on body_imu to wait for (default 1: wing_node; more "
                   "when a recorder listens too)")
    p.add_argument("--use-sim-time", action="store_true",
                   help="time base /clock instead of the wall clock")
    p.add_argument("--hold-end", action="store_true",
                   help="at the end send no zero gust and zero flaps: the node keeps the "
                   "last values (free flight: absolute deflections about a trim)")
    p.add_argument("--quiet", action="store_true", help="no summary line")
    return p


def imu_sample(w, f, axes, frame_id, stamp) -> Imu:
    """One body_imu message of FLU values w [rad/s], f [m/s^2] in ``axes``."""
    if axes == "FRD":            # the same rotation of pi about x, both ways
        w, f = w * FRD_TO_FLU, f * FRD_TO_FLU
    msg = Imu()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, w)
    a = msg.linear_acceleration
    a.x, a.y, a.z = map(float, f)
    msg.orientation.w = 1.0
    msg.orientation_covariance[0] = -1.0
    return msg


class MotionPlayer(Node):
    """Publishes a :class:`MotionTable` (rclpy must be initialised)."""

    def __init__(self, table: MotionTable, rate=100.0, duration=None, axes="FLU",
                 frame_id="base_link", use_sim_time=False, wait=5.0, namespace="",
                 subscribers=1, hold_end=False):
        super().__init__("motion_player", **({"namespace": namespace} if namespace else {}))
        if use_sim_time:
            self.set_parameters([rclpy.parameter.Parameter("use_sim_time", value=True)])
        self.table = table
        self.rate = rate
        self.duration = table.duration if duration is None else float(duration)
        self.axes = axes
        self.frame_id = frame_id
        self.use_sim_time = use_sim_time
        self.wait = wait
        self.subscribers = int(subscribers)
        self.hold_end = bool(hold_end)
        self.pub = (self.create_publisher(Imu, "body_imu", qos_profile_sensor_data)
                    if table.w is not None else None)
        self.pub_accel = (self.create_publisher(AccelStamped, "body_accel",
                                                qos_profile_sensor_data)
                          if table.alpha is not None else None)
        self.pub_gust = (self.create_publisher(Vector3Stamped, "gust", qos_profile_sensor_data)
                         if table.gust is not None else None)
        from .load_player import LoadPlayer
        self.pub_flaps = {k: self.create_publisher(Float64, "flaps/" + topic_token(k),
                                                   LoadPlayer.QOS) for k in table.flaps}
        self.sent = 0
        self.t = 0.0
        self.done = False
        self.stalled = False
        self._last_ns = None

    @property
    def publishers(self) -> list:
        return [p for p in (self.pub, self.pub_accel, self.pub_gust) if p is not None] + list(
            self.pub_flaps.values())

    def _vec3(self, v):
        return v * FRD_TO_FLU if self.axes == "FRD" else v

    def publish_gust_flaps(self, gust, flaps, stamp):
        if self.pub_gust is not None and gust is not None:
            m = Vector3Stamped()
            m.header.frame_id = self.frame_id
            m.header.stamp = stamp
            m.vector.x, m.vector.y, m.vector.z = map(float, self._vec3(gust))
            self.pub_gust.publish(m)
        for k, d in flaps.items():
            self.pub_flaps[k].publish(Float64(data=float(d)))

    def publish_at(self, t, stamp):
        w, f, alpha = self.table.at(t)
        if self.pub is not None:
            self.pub.publish(imu_sample(w, f, self.axes, self.frame_id, stamp))
        self.publish_gust_flaps(self.table.gust_at(t), self.table.flaps_at(t), stamp)
        if self.pub_accel is not None:
            a = alpha * FRD_TO_FLU if self.axes == "FRD" else alpha
            m = AccelStamped()
            m.header.frame_id = self.frame_id
            m.header.stamp = stamp
            m.accel.angular.x, m.accel.angular.y, m.accel.angular.z = map(float, a)
            self.pub_accel.publish(m)
        self.sent += 1

    def run(self, ex, stop) -> str:
        wait_for_subscribers(self, ex, self.publishers, self.subscribers, self.wait, stop)
        clock, start = start_clock(self, ex, stop)

        def tick():
            if self.done:
                return
            now = clock.now()
            if self.use_sim_time and now.nanoseconds == self._last_ns:
                return          # lockstep: one sample per /clock value
            self._last_ns = now.nanoseconds
            self.t = (now.nanoseconds - start) * 1e-9
            if self.t > self.duration + 1e-9:
                self.done = True
                return
            # stamp with this node's clock (ROS time): wall or simulated
            self.publish_at(self.t, self.get_clock().now().to_msg())

        spin_timer(self, ex, clock, self.rate, tick, stop, self.use_sim_time)
        if (self.pub_gust is not None or self.pub_flaps) and not self.hold_end:
            # back to trim: still air, flaps neutral (held inputs otherwise stay)
            self.publish_gust_flaps(np.zeros(3), {k: 0.0 for k in self.pub_flaps},
                                    self.get_clock().now().to_msg())
            for p in self.pub_flaps.values():
                p.wait_for_all_acked(rclpy.duration.Duration(seconds=2.0))
        return (f"{self.sent} samples on "
                f"{', '.join(p.topic_name for p in self.publishers)} over {self.t:.2f} s"
                + run_notes(self, stop))


def main(argv=None) -> int:
    def prepare(rest):
        a = build_parser().parse_args(rest)
        check_rate(a.rate)
        table = read_motion_csv(a.csv)
        if a.duration is not None and not a.duration >= 0:
            raise PlayerError("--duration must be >= 0")
        return (lambda: MotionPlayer(table, rate=a.rate, duration=a.duration, axes=a.axes,
                                     frame_id=a.frame_id, use_sim_time=a.use_sim_time,
                                     wait=a.wait, namespace=a.namespace,
                                     subscribers=a.subscribers, hold_end=a.hold_end)), a.quiet

    return play("motion_player", argv, prepare)


if __name__ == "__main__":
    sys.exit(main())
