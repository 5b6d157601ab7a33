"""Conversions between numpy arrays and the ROS messages of ``wing_node``.

Imports the ROS message packages (geometry_msgs, std_msgs,
visualization_msgs) but not rclpy itself.
"""

from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import (InertiaStamped, Point, Pose, PoseArray, Wrench,
                               WrenchStamped)
from sensor_msgs.msg import Imu
from std_msgs.msg import ColorRGBA, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker

from ..beam.quaternion import quaternions_from_axes


def time_from_ns(ns: int) -> Time:
    ns = max(int(ns), 0)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def float64_array(values) -> array.array:
    """numpy -> array('d') (the fast path of rosidl sequence<double>)."""
    a = array.array("d")
    a.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return a


def multiarray(values: np.ndarray, labels) -> Float64MultiArray:
    """Row-major Float64MultiArray with labelled dimensions."""
    values = np.asarray(values, float)
    msg = Float64MultiArray()
    dims = []
    shape = values.shape
    for i, (label, size) in enumerate(zip(labels, shape)):
        stride = int(np.prod(shape[i:])) if shape else 0
        dims.append(MultiArrayDimension(label=label, size=int(size), stride=stride))
    msg.layout.dim = dims
    msg.layout.data_offset = 0
    msg.data = float64_array(values.ravel())
    return msg


def multiarray_to_numpy(msg: Float64MultiArray) -> np.ndarray:
    """Inverse of :func:`multiarray` (for consumers and tests)."""
    shape = [d.size for d in msg.layout.dim]
    data = np.asarray(msg.data, float)[msg.layout.data_offset:]
    return data.reshape(shape) if shape else data


def pose_array(H: np.ndarray, frame_id: str, stamp: Time, reuse: PoseArray = None) \
        -> PoseArray:
    """All nodes of ``H`` (n, 4, 3) as poses: position = H[n, 0],
    orientation = rotation whose columns are w_x, w_y, w_z.  ``reuse``: a
    PoseArray from an earlier call to refill in place (rclpy converts a
    message when it is published, so a published one may be refilled;
    this skips making n Pose objects per tick); a new one when None or of
    another size."""
    n = H.shape[0]
    msg = reuse if reuse is not None and len(reuse.poses) == n else None
    if msg is None:
        msg = PoseArray()
        msg.poses = [Pose() for _ in range(n)]
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    P = H[:, 0].tolist()
    Q = quaternions_from_axes(H[:, 1:4]).tolist()
    for po, p, q in zip(msg.poses, P, Q):
        a = po.position
        a.x, a.y, a.z = p
        b = po.orientation
        b.x, b.y, b.z, b.w = q
    return msg


def pose_array_to_numpy(msg: PoseArray):
    """PoseArray -> (positions (n, 3), quaternions (n, 4) x, y, z, w)."""
    P = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
    Q = np.array([[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
                  for p in msg.poses])
    return P.reshape(-1, 3), Q.reshape(-1, 4)


def wrench_stamped(force, moment=(0.0, 0.0, 0.0), frame_id="", stamp=None) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    f = [float(v) for v in force]
    m = [float(v) for v in moment]
    msg.wrench = Wrench()
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = f
    msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = m
    return msg


def wrench_to_numpy(msg: WrenchStamped):
    w = msg.wrench
    return (np.array([w.force.x, w.force.y, w.force.z], float),
            np.array([w.torque.x, w.torque.y, w.torque.z], float))


def imu_message(specific_force, angular_velocity, orientation, frame_id, stamp) -> Imu:
    """A virtual IMU reading as sensor_msgs/Imu: specific force [m/s^2]
    and angular velocity [rad/s] in the IMU's frame; ``orientation`` (x, y,
    z, w) or None: then ``orientation_covariance[0] = -1`` (REP-145: no
    orientation estimate).  The other covariances are zero (unknown)."""
    msg = Imu()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    a = msg.linear_acceleration
    a.x, a.y, a.z = (float(v) for v in specific_force)
    w = msg.angular_velocity
    w.x, w.y, w.z = (float(v) for v in angular_velocity)
    if orientation is None:
        msg.orientation.w = 1.0
        msg.orientation_covariance[0] = -1.0
    else:
        o = msg.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in orientation)
    return msg


def imu_to_numpy(msg: Imu):
    """sensor_msgs/Imu -> (angular velocity (3,), linear acceleration (3,),
    orientation (4,) x, y, z, w or None when orientation_covariance[0] is
    -1)."""
    w, a, o = msg.angular_velocity, msg.linear_acceleration, msg.orientation
    q = None if msg.orientation_covariance[0] == -1.0 else np.array([o.x, o.y, o.z, o.w])
    return np.array([w.x, w.y, w.z], float), np.array([a.x, a.y, a.z], float), q


def inertia_stamped(props, frame_id, stamp) -> InertiaStamped:
    """Mass properties (``beam.mass_properties.MassProperties``) as
    geometry_msgs/InertiaStamped: m [kg], com [m, frame_id], the inertia
    tensor about the centre of mass [kg m^2, frame_id axes] (the message's
    convention, as URDF's: ixy = J_xy = -int x y dm)."""
    msg = InertiaStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    i = msg.inertia
    i.m = float(props.mass)
    i.com.x, i.com.y, i.com.z = (float(v) for v in props.center_of_mass)
    J = np.asarray(props.inertia_cm, float)
    i.ixx, i.ixy, i.ixz = float(J[0, 0]), float(J[0, 1]), float(J[0, 2])
    i.iyy, i.iyz, i.izz = float(J[1, 1]), float(J[1, 2]), float(J[2, 2])
    return msg


def inertia_to_numpy(msg: InertiaStamped):
    """Inverse of :func:`inertia_stamped`: (mass, com (3,), J (3, 3))."""
    i = msg.inertia
    J = np.array([[i.ixx, i.ixy, i.ixz], [i.ixy, i.iyy, i.iyz], [i.ixz, i.iyz, i.izz]])
    return float(i.m), np.array([i.com.x, i.com.y, i.com.z]), J


#: dim labels of an added-mass matrix message (rows, columns): the wrench
#: components and the body acceleration components, in order
ADDED_MASS_LABELS = ("wrench Fx Fy Fz Mx My Mz",
                     "acceleration ax ay az alpha_x alpha_y alpha_z")


def added_mass_message(A) -> Float64MultiArray:
    """A 6x6 added-mass matrix as a row-major Float64MultiArray, dims
    labelled :data:`ADDED_MASS_LABELS` (rows: F, M; columns: a, alpha)."""
    return multiarray(np.asarray(A, float).reshape(6, 6), ADDED_MASS_LABELS)


def stamp_seconds(stamp) -> float:
    """builtin_interfaces/Time -> seconds (0.0 for an unset stamp)."""
    return stamp.sec + 1e-9 * stamp.nanosec


def lift_markers(origins, forces, frame_id, stamp, extent, scale) -> list:
    """Markers ``lift`` (one ARROW per strip, id = strip): the air force per
    unit span [N/m] at each strip, ``scale`` [m per N/m] (fixed for a run)."""
    out = []
    width = 0.006 * extent
    for j, (o, f) in enumerate(zip(np.asarray(origins, float), np.asarray(forces, float))):
        mk = _marker(frame_id, stamp, "lift", j, Marker.ARROW)
        mk.points = _points([o, o + scale * f])
        mk.scale.x = width
        mk.scale.y = 2.0 * width
        mk.scale.z = 0.0
        mk.color = _color(0.2, 0.7, 1.0)
        out.append(mk)
    return out


def _points(xyz) -> list:
    out = []
    for x, y, z in np.asarray(xyz, float).reshape(-1, 3).tolist():
        p = Point()
        p.x, p.y, p.z = x, y, z
        out.append(p)
    return out


def _color(r, g, b, a=1.0) -> ColorRGBA:
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


_AXIS_COLORS = (_color(0.9, 0.15, 0.15), _color(0.15, 0.8, 0.15), _color(0.25, 0.35, 1.0))


def _marker(frame_id, stamp, ns, mid, mtype):
    """A Marker with header, namespace, id, type (None: left default),
    ADD action and identity orientation."""
    mk = Marker()
    mk.header.frame_id = frame_id
    mk.header.stamp = stamp
    mk.ns = ns
    mk.id = mid
    if mtype is not None:
        mk.type = mtype
    mk.action = Marker.ADD
    mk.pose.orientation.w = 1.0
    return mk


def beam_markers(H, member_nodes, frame_id, stamp, extent, load_origins=(),
                 load_vectors=(), load_kinds=(), n_previous_loads=0, load_scale=None) -> list:
    """Markers for RViz: ``beam`` (one LINE_STRIP per member), ``frames``
    (one LINE_LIST: w_x red, w_y green, w_z blue at every node) and
    ``loads`` (one ARROW per force, ids 0..k-1, ``load_scale`` [m/N] long
    per newton: the rerun mirror's rule,
    :func:`~strainbeam_ros.viz.geometry.default_load_scale`, fixed for the
    model; None: the longest arrow a quarter of ``extent``; arrows left
    over from the previous call are deleted)."""
    markers = []
    width = 0.006 * extent
    for i, nodes in enumerate(member_nodes):
        mk = _marker(frame_id, stamp, "beam", i, Marker.LINE_STRIP)
        mk.scale.x = width
        mk.color = _color(0.8, 0.8, 0.85)
        mk.points = _points(H[nodes, 0])
        markers.append(mk)
    mk = _marker(frame_id, stamp, "frames", 0, Marker.LINE_LIST)
    mk.scale.x = 0.4 * width
    L = 0.04 * extent
    pos = H[:, 0]
    seg = np.empty((len(pos), 3, 2, 3))
    seg[:, :, 0] = pos[:, None, :]
    seg[:, :, 1] = pos[:, None, :] + L * H[:, 1:4]
    mk.points = _points(seg)
    mk.colors = [c for _ in range(len(pos)) for c in _AXIS_COLORS for _k in (0, 1)]
    mk.color = _color(1, 1, 1)
    markers.append(mk)
    k = len(load_vectors)
    if k:
        if load_scale is not None:
            scale = float(load_scale)
        else:
            from ..viz.geometry import arrow_scale
            scale = arrow_scale(load_vectors, extent)
    for j in range(k):
        mk = _marker(frame_id, stamp, "loads", j, Marker.ARROW)
        o = np.asarray(load_origins[j], float)
        mk.points = _points([o, o + scale * np.asarray(load_vectors[j], float)])
        mk.scale.x = 1.5 * width     # shaft diameter
        mk.scale.y = 3.0 * width     # head diameter
        mk.scale.z = 0.0             # default head length
        if load_kinds and load_kinds[j] == "distributed":
            mk.color = _color(1.0, 0.4, 0.8)
        else:
            mk.color = _color(1.0, 0.65, 0.0)
        markers.append(mk)
    for j in range(k, n_previous_loads):
        mk = _marker(frame_id, stamp, "loads", j, None)
        mk.action = Marker.DELETE
        markers.append(mk)
    return markers


def odometry(flight, stamp, odom_frame="odom", child_frame="base_link"):
    """nav_msgs/Odometry of a free-flight state (a
    :class:`~strainbeam_ros.node.free_flight.FlightOutput`), REP-105: the
    pose of ``child_frame`` (B's origin, FLU) in ``odom_frame`` (ENU) [m],
    the twist (velocity of B's origin relative to the world [m/s], angular
    velocity [rad/s]) in ``child_frame``.  Covariances zero (exact)."""
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.frame_id = odom_frame
    msg.header.stamp = stamp
    msg.child_frame_id = child_frame
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = (float(v) for v in flight.position)
    o.x, o.y, o.z, o.w = (float(v) for v in flight.orientation)
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = (float(v) for v in flight.velocity)
    ang.x, ang.y, ang.z = (float(v) for v in flight.angular_velocity)
    return msg


def odometry_to_numpy(msg):
    """nav_msgs/Odometry -> (position (3,), orientation (4,) x, y, z, w,
    velocity (3,), angular velocity (3,))."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    return (np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w]),
            np.array([lin.x, lin.y, lin.z]), np.array([ang.x, ang.y, ang.z]))
