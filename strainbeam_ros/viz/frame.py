"""One tick of the simulation as the rerun mirror logs it (no rerun, no ROS)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np


@dataclass
class MirrorFrame:
    """One tick for :class:`~strainbeam_ros.viz.rerun_mirror.RerunMirror`.

    ``t`` simulated time [s]; ``H`` (n_nodes, 4, 3) positions [m] and
    frames in the body frame; ``eps`` (n_e, 4) strains (eps_x [-], k_x,
    k_y, k_z [1/m]); ``gauges`` (n_g,) [strain] or None; ``point_loads``
    ``[(node, force (3,) [N], follower)]`` and ``distributed_loads``
    ``[(member, force per length (3,) [N/m], follower)]`` as for
    :func:`~strainbeam_ros.viz.geometry.load_arrows`.  Flight outputs
    (None: not logged this tick), in the order of the mirror's
    ``root_members`` and ``imu_names``: ``root_force`` / ``root_moment``
    (n_roots, 3) [N, N m] body frame, ``imu_specific_force`` [m/s^2] /
    ``imu_angular_velocity`` [rad/s] (n_imus, 3) in each IMU's frame.
    ``lift``: None or (strip positions (n, 3) [m], air force per unit span
    (n, 3) [N/m]), body frame.  Free flight (a mirror with ``world_view``):
    ``body_position`` (3,) [m] and ``body_orientation`` (4,) (x, y, z, w) of
    the body frame in the world frame ``odom`` (ENU, REP-105), None
    otherwise.  The arrays must not be modified once the frame is
    submitted to a mirror's worker."""

    t: float
    H: np.ndarray
    eps: np.ndarray
    gauges: Optional[np.ndarray] = None
    point_loads: Sequence = ()
    distributed_loads: Sequence = ()
    root_force: Optional[np.ndarray] = None
    root_moment: Optional[np.ndarray] = None
    imu_specific_force: Optional[np.ndarray] = None
    imu_angular_velocity: Optional[np.ndarray] = None
    lift: Optional[tuple] = None
    body_position: Optional[np.ndarray] = None
    body_orientation: Optional[np.ndarray] = None

    @property
    def has_flight(self) -> bool:
        """Flight outputs are logged with this frame."""
        return self.root_force is not None

    @property
    def has_loads(self) -> bool:
        return bool(len(self.point_loads) or len(self.distributed_loads))
