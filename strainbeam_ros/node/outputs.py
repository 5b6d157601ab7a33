"""What one tick of :class:`~strainbeam_ros.node.sim.WingSim` publishes
(:class:`TickOutput`); ``wing_node`` turns it into messages and the rerun
mirror's frames."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass
class TickOutput:
    """What one tick publishes.

    t: simulated time [s]; H: (N, 4, 3) node positions and local axes in
    the body frame (last good state); eps: (n_e, 4) strains; gauges: (n_g,)
    readings with bias and noise [strain]; stamp_ns: the stamp [ns] on the
    stamp clock (simulated time from 0 with ``publish_clock``);
    markers_due: markers are to be published on this tick; point_loads:
    ``[(node, force, follower)]`` and distributed_loads: ``[(member, force,
    follower)]`` of the held loads (for load arrows); advanced: simulated
    seconds this tick advanced (0 paused or held); tick: its number from 0.
    Flight outputs of the last good state (body frame ``frame_id``):
    root_members (names), root_force / root_moment (n_roots, 3) [N, N m]
    (the wing on the body at each root, moment about the root point);
    imus (names), imu_specific_force [m/s^2] / imu_angular_velocity [rad/s]
    (n_imus, 3) in each IMU's local frame, imu_orientation (n_imus, 4) x, y,
    z, w (IMU frame in the world of the held body attitude) or None when no
    attitude is held.  lift: on marker ticks of a model with ``aero``, the
    strips' positions (n, 3) [m] and air force per unit span (n, 3) [N/m],
    body frame; else None.
    Whole model (node.aircraft): body_force / body_moment (3,) [N, N m]:
    the sum of the root wrenches on the body, moment about the
    ``wrench_reference`` point (None without root wrench);
    mass_properties: on ticks that computed them, ``{"members": {root
    member: MassProperties}, "total": MassProperties}`` (kg, m, kg m^2,
    body frame) else None; added_mass: on ticks that computed it,
    ``{"members": {root member: (6, 6)}, "total": (6, 6)}`` else None.
    input_stamp_ns: the stamp [ns] of the body_imu
    sample the tick held (its motion gave these outputs), None when none
    was held (docs/node.md "Output stamps").
    flight: in ``flight_mode: free`` B's motion of the last good state
    (:class:`~strainbeam_ros.node.free_flight.FlightOutput`: odom pose,
    base_link twist and specific force), else None."""

    t: float
    H: np.ndarray
    eps: np.ndarray
    gauges: np.ndarray
    stamp_ns: int
    markers_due: bool
    point_loads: list
    distributed_loads: list
    advanced: float
    tick: int
    root_members: list = ()
    root_force: np.ndarray = None
    root_moment: np.ndarray = None
    imus: list = ()
    imu_specific_force: np.ndarray = None
    imu_angular_velocity: np.ndarray = None
    imu_orientation: Optional[np.ndarray] = None
    lift: Optional[tuple] = None
    body_force: Optional[np.ndarray] = None
    body_moment: Optional[np.ndarray] = None
    mass_properties: Optional[dict] = None
    added_mass: Optional[dict] = None
    input_stamp_ns: Optional[int] = None
    flight: Optional[object] = None
