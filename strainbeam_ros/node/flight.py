"""Flight-stack inputs of ``wing_node`` as plain numpy (no rclpy): body
axes conversion, quaternions, the angular-acceleration filter and the
checks of ``body_imu``, ``body_accel`` and ``nodal_loads``.

Frames
------
The model lives in its body frame ``frame_id`` with REP-103 axes (FLU: x
forward, y left, z up).  A flight stack in FRD (x forward, y right, z down;
PX4, ArduPilot) is turned into FLU by a rotation of pi about x: a vector
(x, y, z)_FRD is (x, -y, -z)_FLU (angular velocity, angular acceleration
and specific force alike: a rotation, not a reflection, so axial vectors
convert like polar ones).  An FRD attitude is taken as the rotation from
FRD body to a NED world (PX4's convention) and becomes the rotation from
FLU body to an ENU world, ``q_ENU_FLU = q_ENU_NED * q_NED_FRD * q_FRD_FLU``
(the conversion MAVROS applies).  FLU input passes through unchanged, its
attitude in whatever world frame the sender uses.

Quaternions are (x, y, z, w), as in geometry_msgs/Quaternion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..beam.quaternion import quat_multiply

#: FRD -> FLU for vectors: diag(1, -1, -1) (a rotation of pi about x)
FRD_TO_FLU = np.array([1.0, -1.0, -1.0])
#: q_FRD_FLU: rotation of pi about x
Q_FRD_FLU = np.array([1.0, 0.0, 0.0, 0.0])
#: q_ENU_NED: rotation of pi about (1, 1, 0)/sqrt(2) (swaps x, y; flips z)
Q_ENU_NED = np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0])


def to_flu(v, axes: str) -> np.ndarray:
    """A body-frame vector (3,) given in ``axes`` (FLU or FRD) in FLU."""
    v = np.asarray(v, float).reshape(3)
    return v * FRD_TO_FLU if axes == "FRD" else v.copy()


def attitude_to_flu(q, axes: str) -> np.ndarray:
    """A body attitude quaternion given in ``axes`` as the FLU one (see
    the module docstring), normalised."""
    q = np.asarray(q, float).reshape(4)
    q = q / np.linalg.norm(q)
    if axes == "FRD":
        q = quat_multiply(quat_multiply(Q_ENU_NED, q), Q_FRD_FLU)
    return q


@dataclass(frozen=True)
class BodySample:
    """One accepted body_imu message in FLU: angular velocity w [rad/s],
    specific force f [m/s^2] (IMU convention, +9.81 up at rest), attitude
    q (4,) or None, its time [s] (header stamp, else the receive clock)
    and the filtered angular acceleration alpha [rad/s^2] at that time."""

    w: np.ndarray
    f: np.ndarray
    q: Optional[np.ndarray]
    t: float
    alpha: np.ndarray


class RateDifferentiator:
    """Angular acceleration from a stream of angular velocities: the finite
    difference d_k = (w_k - w_{k-1}) / (t_k - t_{k-1}) through a first-order
    low-pass of time constant tau (backward Euler, exact for a constant
    input; tau = 0 passes d_k through):

        alpha_k = alpha_{k-1} + dt / (tau + dt) * (d_k - alpha_{k-1}).

    A sample less than ``MIN_DT`` after the previous one (a duplicate, or
    stamps too close for a derivative) leaves alpha unchanged; a sample
    stamped before the previous one (the sender restarted its clock) or a
    gap longer than ``max_gap`` [s] (or the first sample) restarts the
    filter at alpha = 0 (no derivative across it)."""

    #: smallest stamp difference [s] a derivative is taken over
    MIN_DT = 1e-4

    def __init__(self):
        self.reset()

    def reset(self):
        self.w = None
        self.t = None
        self.alpha = np.zeros(3)

    def update(self, w, t: float, tau: float, max_gap: float = math.inf) -> np.ndarray:
        w = np.asarray(w, float)
        if self.t is None or t - self.t > max_gap or t < self.t:
            self.alpha = np.zeros(3)
            self.w, self.t = w.copy(), t
            return self.alpha.copy()
        dt = t - self.t
        if dt < self.MIN_DT:
            return self.alpha.copy()
        d = (w - self.w) / dt
        self.alpha = self.alpha + dt / (tau + dt) * (d - self.alpha)
        self.w, self.t = w.copy(), t
        return self.alpha.copy()


def nodal_layout_problem(sizes, data_len: int, offset: int, n_nodes: int) -> Optional[str]:
    """Why a Float64MultiArray layout (dim sizes, data length, data_offset)
    is not ``node`` x 6 for a model of ``n_nodes`` nodes, or None."""
    sizes = list(sizes)
    if sizes != [n_nodes, 6]:
        return (f"layout {' x '.join(str(s) for s in sizes) or 'without dims'} is not "
                f"{n_nodes} (node) x 6 (fx fy fz mx my mz)")
    if data_len - offset != 6 * n_nodes:
        return (f"{data_len - offset} values after data_offset {offset}, expected "
                f"{6 * n_nodes}")
    return None
