"""Messages kept in their serialized (CDR) form and refilled in place: the
per-tick topics of ``wing_node`` (``poses``, ``root_wrench/*``,
``body_wrench``, ``imu/*``, ``gauges``, ``strain``).

Building a message in Python and publishing it costs rclpy a walk over
every field (a 33-pose PoseArray: about 60 us to publish and more to fill,
docs/node.md "Timing"), most of a 1 kHz tick's spare time.  The layout of
such a message never changes during a run (same frame, same sizes), so
:class:`Wire` serializes it once with rclpy's own serializer, finds where
its stamp and its double fields sit in the bytes (by writing sentinel
values into them), and from then on overwrites those bytes and publishes
the buffer as a serialized message (``Publisher.publish(bytes)``, rclpy's
``publish_raw``): the same bytes the message would serialize to
(test/node/test_wire.py compares them), at a few microseconds per topic.

Imports rclpy's serialization (part of the ROS adapter, like
:mod:`.messages`).
"""

from __future__ import annotations

import struct

import numpy as np
from geometry_msgs.msg import Pose, PoseArray, WrenchStamped
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ..beam.quaternion import quaternions_from_axes

__all__ = ["Wire", "WireError", "Wires", "pose_array_wire", "wrench_wire", "imu_wire",
           "multiarray_wire", "stamp_parts"]

_STAMP = struct.Struct("<iI")
#: stamp sentinels: an int32 second count and a nanosecond count no real
#: stamp of a test or a run coincides with in the other bytes
_SEC, _NSEC = 0x5EC0_5EC1, 987_654_321


class WireError(RuntimeError):
    """The serialized layout is not the one expected (e.g. a big-endian
    encoding or a field not found exactly once): use the message path."""


def stamp_parts(stamp_ns: int):
    """(sec, nanosec) of a stamp [ns] (negative clamped to 0), as
    :func:`~strainbeam_ros.node.messages.time_from_ns` splits it."""
    ns = max(int(stamp_ns), 0)
    return ns // 1_000_000_000, ns % 1_000_000_000


def _sentinels(start: int, count: int) -> np.ndarray:
    # distinct, exactly representable doubles far from any physical value
    return 1.0e300 * (1.0 + 1.0e-6 * np.arange(start + 1, start + count + 1))


class Wire:
    """One message's serialized bytes with writable views of its fields.

    ``make()`` returns the message with its constant content (frame_id,
    sizes, labels, covariances); ``blocks`` ``{name: (count, put)}``:
    ``put(msg, values)`` writes ``count`` doubles into the message's
    fields, which must serialize contiguously (one run of doubles; e.g.
    a Vector3, a Quaternion, a sequence<double>, the poses of a
    PoseArray).  ``stamped``: the message has ``header.stamp``.  After
    construction ``self[name]`` is a float64 view (count,) into the
    bytes, :meth:`set_stamp` writes the stamp, :meth:`bytes` is what to
    publish.  Raises :class:`WireError` if a field is not found exactly
    once in little-endian CDR."""

    def __init__(self, make, blocks: dict, stamped: bool = True):
        msg = make()
        k = 0
        want = {}
        for name, (count, put) in blocks.items():
            s = _sentinels(k, count)
            k += count
            put(msg, s.tolist())
            want[name] = s.astype("<f8").tobytes()
        if stamped:
            msg.header.stamp.sec, msg.header.stamp.nanosec = _SEC, _NSEC
        marked = serialize_message(msg)
        if len(marked) < 4 or marked[1] != 1:       # encapsulation: CDR little endian
            raise WireError("not little-endian CDR")
        self.buf = bytearray(serialize_message(make()))
        if len(self.buf) != len(marked):
            raise WireError("the sentinel values changed the message's size")
        self._views = {}
        for name, pattern in want.items():
            if not pattern:            # an empty block (e.g. no gauges)
                self._views[name] = np.zeros(0)
                continue
            at = self._find(marked, pattern, name)
            self._views[name] = np.frombuffer(self.buf, dtype="<f8",
                                              count=len(pattern) // 8, offset=at)
        self._stamp_at = self._find(marked, _STAMP.pack(_SEC, _NSEC), "stamp") \
            if stamped else None

    @staticmethod
    def _find(data: bytes, pattern: bytes, name: str) -> int:
        at = data.find(pattern)
        if at < 0 or data.find(pattern, at + 1) >= 0:
            raise WireError(f"field {name} not found exactly once in the serialized message")
        return at

    def __getitem__(self, name) -> np.ndarray:
        return self._views[name]

    def set_stamp(self, sec: int, nanosec: int):
        """header.stamp = (sec, nanosec)."""
        _STAMP.pack_into(self.buf, self._stamp_at, sec, nanosec)

    def bytes(self) -> bytes:
        """The serialized message now (a copy: the buffer may be refilled
        while the middleware still holds the published one)."""
        return bytes(self.buf)


def _put_vec(get):
    def put(msg, vals):
        v = get(msg)
        v.x, v.y, v.z = vals
    return put


def pose_array_wire(n: int, frame_id: str) -> Wire:
    """geometry_msgs/PoseArray of ``n`` poses: block ``poses`` (n * 7:
    per pose position x, y, z [m], orientation x, y, z, w), as
    :func:`~strainbeam_ros.node.messages.pose_array` fills them."""
    def make():
        m = PoseArray()
        m.header.frame_id = frame_id
        m.poses = [Pose() for _ in range(n)]
        return m

    def put(m, vals):
        for i, po in enumerate(m.poses):
            v = vals[7 * i:7 * i + 7]
            po.position.x, po.position.y, po.position.z = v[:3]
            o = po.orientation
            o.x, o.y, o.z, o.w = v[3:]
    return Wire(make, {"poses": (7 * n, put)})


def wrench_wire(frame_id: str) -> Wire:
    """geometry_msgs/WrenchStamped: blocks ``force`` [N] and ``torque``
    [N m] (3 each), as :func:`~strainbeam_ros.node.messages.wrench_stamped`."""
    def make():
        m = WrenchStamped()
        m.header.frame_id = frame_id
        return m
    return Wire(make, {"force": (3, _put_vec(lambda m: m.wrench.force)),
                       "torque": (3, _put_vec(lambda m: m.wrench.torque))})


def imu_wire(frame_id: str) -> Wire:
    """sensor_msgs/Imu: blocks ``orientation`` (x, y, z, w),
    ``orientation_covariance0`` (1: -1 for no orientation, REP-145),
    ``angular_velocity`` [rad/s] and ``linear_acceleration`` [m/s^2] (3
    each), the other covariances zero, as
    :func:`~strainbeam_ros.node.messages.imu_message`."""
    def make():
        m = Imu()
        m.header.frame_id = frame_id
        return m

    def put_q(m, vals):
        o = m.orientation
        o.x, o.y, o.z, o.w = vals

    def put_c(m, vals):
        m.orientation_covariance[0] = vals[0]
    return Wire(make, {"orientation": (4, put_q), "orientation_covariance0": (1, put_c),
                       "angular_velocity": (3, _put_vec(lambda m: m.angular_velocity)),
                       "linear_acceleration": (3, _put_vec(lambda m: m.linear_acceleration))})


def multiarray_wire(shape, labels) -> Wire:
    """std_msgs/Float64MultiArray of a row-major array of ``shape`` with
    labelled dimensions (no stamp): block ``data`` (prod(shape)), as
    :func:`~strainbeam_ros.node.messages.multiarray`."""
    shape = tuple(int(s) for s in shape)
    size = int(np.prod(shape)) if shape else 1

    def make():
        m = Float64MultiArray()
        m.layout.dim = [MultiArrayDimension(label=label, size=s,
                                            stride=int(np.prod(shape[i:])))
                        for i, (label, s) in enumerate(zip(labels, shape))]
        m.layout.data_offset = 0
        m.data = [0.0] * size
        return m

    def put(m, vals):
        m.data = vals
    return Wire(make, {"data": (size, put)}, stamped=False)


class Wires:
    """The per-tick messages of one node, each a :class:`Wire` made on its
    first use (``key``: the topic) and refilled on every later one.  Each
    method returns what to pass to ``Publisher.publish``: the serialized
    bytes, or, if the layout was not understood (:class:`WireError`), the
    message built by :mod:`.messages` (same content, slower)."""

    def __init__(self):
        self._w = {}
        self._q = {}        # n -> preallocated (n, 4) node quaternions of ``poses``

    def _get(self, key, make):
        w = self._w.get(key, False)
        if w is False:
            try:
                w = make()
            except WireError:
                w = None
            self._w[key] = w
        return w

    def poses(self, H, frame_id, sec, nanosec):
        """PoseArray of every node of H (n, 4, 3): position H[n, 0] [m],
        orientation the rotation with columns w_x, w_y, w_z."""
        n = H.shape[0]
        w = self._get(("poses", n), lambda: pose_array_wire(n, frame_id))
        if w is None:
            from . import messages
            return messages.pose_array(H, frame_id, messages.Time(sec=sec, nanosec=nanosec))
        v = w["poses"].reshape(n, 7)
        v[:, :3] = H[:, 0]
        q = self._q.get(n)
        if q is None:
            q = self._q[n] = np.empty((n, 4))
        v[:, 3:] = quaternions_from_axes(H[:, 1:4], out=q)     # compiled, into q
        w.set_stamp(sec, nanosec)
        return w.bytes()

    def wrench(self, key, frame_id, force, moment, sec, nanosec):
        """WrenchStamped: force [N], moment [N m] (3,) in frame_id."""
        w = self._get(("wrench", key), lambda: wrench_wire(frame_id))
        if w is None:
            from . import messages
            return messages.wrench_stamped(force, moment, frame_id,
                                           messages.Time(sec=sec, nanosec=nanosec))
        w["force"][:] = force
        w["torque"][:] = moment
        w.set_stamp(sec, nanosec)
        return w.bytes()

    def imu(self, key, frame_id, specific_force, angular_velocity, orientation, sec,
            nanosec):
        """Imu: specific force [m/s^2], angular velocity [rad/s] (3,), the
        orientation (x, y, z, w) or None (orientation_covariance[0] = -1)."""
        w = self._get(("imu", key), lambda: imu_wire(frame_id))
        if w is None:
            from . import messages
            return messages.imu_message(specific_force, angular_velocity, orientation,
                                        frame_id, messages.Time(sec=sec, nanosec=nanosec))
        if orientation is None:
            w["orientation"][:] = (0.0, 0.0, 0.0, 1.0)
            w["orientation_covariance0"][0] = -1.0
        else:
            w["orientation"][:] = orientation
            w["orientation_covariance0"][0] = 0.0
        w["angular_velocity"][:] = angular_velocity
        w["linear_acceleration"][:] = specific_force
        w.set_stamp(sec, nanosec)
        return w.bytes()

    def multiarray(self, key, values, labels):
        """Float64MultiArray of ``values`` (row-major, dims labelled)."""
        values = np.asarray(values, float)
        w = self._get(("multiarray", key, values.shape),
                      lambda: multiarray_wire(values.shape, labels))
        if w is None:
            from . import messages
            return messages.multiarray(values, labels)
        w["data"][:] = values.ravel()
        return w.bytes()


class SubscriberCounts:
    """Whether a publisher has a subscriber, from counts refreshed at most
    once every ``round(refresh_s * rate_hz)`` ticks (at least 1): about 20
    ``get_subscription_count`` calls (DDS match queries) per tick cost tens
    of microseconds at 1 kHz.  A subscriber that appears (or leaves) is
    noticed within that interval (docs/node.md, "What a tick costs")."""

    def __init__(self, refresh_s: float, rate_hz: float):
        self.every = max(1, int(round(refresh_s * rate_hz)))
        self._epoch = -1
        self._has = {}

    def __call__(self, pub, tick: int) -> bool:
        """``pub``'s count > 0 as of the refresh at or before tick ``tick``
        (the node's tick counter); each publisher queried lazily, once
        per interval."""
        epoch = tick // self.every
        if epoch != self._epoch:
            self._epoch = epoch
            self._has.clear()
        has = self._has.get(id(pub))
        if has is None:
            has = self._has[id(pub)] = pub.get_subscription_count() > 0
        return has
