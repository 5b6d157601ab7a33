"""Unit quaternions (x, y, z, w) of the node frames and the body attitude:
the one module for them (the ROS outputs, the flight inputs and the
viewer share it).

Convention: Hamilton product, scalar last (ROS ``geometry_msgs``); the
rotation matrix of a node's local frame has the COLUMNS w_x, w_y, w_z
resolved in the body frame (the solver stores them as the ROWS of
``H[n, 1:4]``), so a vector with local components v_l has body
components ``R @ v_l``.
"""

from __future__ import annotations

import numpy as np

from ._output_kernels import quaternions_kernel

__all__ = ["quaternions_from_axes", "quat_multiply", "quat_to_matrix", "quat_from_rotvec",
           "euler_from_matrix",
           "quat_from_euler"]


def quaternions_from_axes(axes: np.ndarray, out: np.ndarray = None) -> np.ndarray:
    """(n, 3, 3) axes (rows w_x, w_y, w_z, body frame) -> (n, 4) unit
    quaternions (x, y, z, w), w >= 0.  Shepperd's method (the largest of
    |w|, |x|, |y|, |z| from the diagonal, the other three from the
    off-diagonal sums and differences), one compiled loop
    (:func:`._output_kernels.quaternions_kernel`; numpy's many small
    operations cost 0.17 ms per 1 kHz tick of the flying wing's poses).

    out: a preallocated C-contiguous (n, 4) float array to write into (the
    node's poses wire reuses one); returned."""
    a = np.ascontiguousarray(axes, dtype=float).reshape(-1, 3, 3)
    if out is None:
        out = np.empty((a.shape[0], 4))
    quaternions_kernel(a, out)
    return out


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product a * b of (x, y, z, w) quaternions; shapes (4,) or
    (n, 4), broadcast."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix (3, 3) of the quaternion q (x, y, z, w), normalized
    first (a unit quaternion is taken as is up to round-off)."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quat_from_rotvec(theta) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of the rotation vector theta (3,) [rad]
    (axis times angle)."""
    th = np.asarray(theta, float)
    a = float(np.linalg.norm(th))
    if a < 1e-12:
        q = np.array([*(0.5 * th), 1.0])
        return q / np.linalg.norm(q)
    return np.array([*(np.sin(0.5 * a) / a * th), np.cos(0.5 * a)])


def quat_from_euler(roll, pitch, yaw) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of the Z-Y-X Euler angles [rad],
    R = Rz(yaw) Ry(pitch) Rx(roll) (the aerospace convention)."""
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return np.array([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy])


def euler_from_matrix(R) -> np.ndarray:
    """(roll, pitch, yaw) [rad] of the rotation matrix R = Rz(yaw) Ry(pitch)
    Rx(roll) (B -> world; the inverse of :func:`quat_from_euler`'s
    convention), pitch in [-pi/2, pi/2]."""
    R = np.asarray(R, float)
    return np.array([np.arctan2(R[2, 1], R[2, 2]), -np.arcsin(np.clip(R[2, 0], -1.0, 1.0)),
                     np.arctan2(R[1, 0], R[0, 0])])
