"""The ROS side of ``flight_mode: free`` in ``wing_node`` (docs/node.md
"Free flight"): the ``thrust/<name>`` and ``wind`` subscriptions, the
``odom`` and ``imu/body`` publishers and the ``~/trim`` service callback.
A mixin of :class:`~strainbeam_ros.node.wing_node.WingNode`; like it, it
only converts messages: the core (node/free_flight.py) decides."""

from __future__ import annotations

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from . import messages as ros_msgs
from .common import topic_token
from .params import StartupError


class FreeFlightTopics:
    """Free-flight topics of WingNode (uses its ``core``, ``subs``,
    ``frame_id``, ``_warn_rejected``, ``_subscribed`` and rclpy's create_* methods)."""

    def _setup_free_flight(self, core, qos_loads, qos_stream):
        """flight_mode free (node/free_flight.py, docs/node.md "Free flight"):
        thrust/<name> (a held input like a load), wind (flight data);
        outputs odom and imu/body."""
        self.pub_odom = self.pub_imu_body = None
        self.thrust_topics = {}
        if not core.free:
            return
        if any(u.name == "body" for u in core.model.imus):
            raise StartupError("flight_mode free publishes imu/body: rename the model's IMU "
                               "'body'")
        self.thrust_topics = {n: "thrust/" + topic_token(n) for n in core.thruster_names}
        self.subs += [self.create_subscription(
            Float64, topic, lambda msg, n=name, tp=topic: self._warn_rejected(
                tp, self.core.receive_thrust(n, msg.data)), qos_loads)
            for name, topic in self.thrust_topics.items()]
        self.subs.append(self.create_subscription(Vector3Stamped, "wind", self._on_wind,
                                                  qos_stream))
        self.pub_odom = self.create_publisher(Odometry, "odom", qos_stream)
        self.pub_imu_body = self.create_publisher(Imu, "imu/body", qos_stream)

    def _on_wind(self, msg):
        v = msg.vector
        self._warn_rejected("wind", self.core.receive_wind([v.x, v.y, v.z],
                                                           msg.header.frame_id))

    def _publish_flight(self, fl, stamp):
        if self._subscribed(self.pub_odom):
            self.pub_odom.publish(ros_msgs.odometry(fl, stamp, "odom", self.frame_id))
        if self._subscribed(self.pub_imu_body):    # refilled in place (node/wire.py)
            self.pub_imu_body.publish(self.wires.imu(
                "body", self.frame_id, fl.specific_force, fl.angular_velocity, fl.orientation,
                stamp.sec, stamp.nanosec))

    def _srv_trim(self, request, response):
        response.success, response.message = self.core.trim()
        return response
