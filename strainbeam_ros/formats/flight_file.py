"""The ``body`` and ``free_flight`` blocks of a model file (docs/file-formats.md
Sec. 2.8; docs/theory/free-flight.md).

``body``: the rigid part of the aircraft, ``mass`` [kg], ``cg`` [m, B],
``inertia: {xx, yy, zz, xy, xz, yz}`` [kg m^2, about the cg, B axes],
``thrusters: [{name, position [m, B], direction (unit, B)}]``.
``free_flight``: ``world: ENU | NED``, ``initial: {position [m, world],
attitude: [qw, qx, qy, qz] (B to world) or {roll, pitch, yaw} [rad],
velocity [m/s, B], angular_velocity [rad/s, B]}``.  Every problem is a
``ModelError`` naming the key path.
"""

from __future__ import annotations

import numpy as np

from ..beam.free_flight import WORLDS, FreeFlightSpec, RigidPart, Thruster, quat_from_euler
from .checker import Checker, describe
from .model_file import check_rigid_inertia

__all__ = ["parse_body", "parse_free_flight"]

_INERTIA = ("xx", "yy", "zz")
_INERTIA_OPT = ("xy", "xz", "yz")
#: how far from unit a given quaternion or thrust direction may be
UNIT_TOL = 1e-6


def parse_body(raw, path, ck: Checker) -> RigidPart:
    ck.mapping(raw, path, (), ("mass", "cg", "inertia", "thrusters"), what="a body mapping")
    mass = ck.number(raw.get("mass", 0.0), path + ".mass", 0.0)
    cg = np.zeros(3)
    if raw.get("cg") is not None:
        cg = ck.vector(raw["cg"], path + ".cg", 3)
    inertia = np.zeros((3, 3))
    if raw.get("inertia") is not None:
        ip = path + ".inertia"
        ri = ck.mapping(raw["inertia"], ip, _INERTIA, _INERTIA_OPT,
                        what="a mapping {xx, yy, zz, xy, xz, yz}")
        v = {k: ck.number(ri.get(k, 0.0), f"{ip}.{k}") for k in _INERTIA + _INERTIA_OPT}
        for k in _INERTIA:
            if v[k] < 0:
                raise ck.error(f"{ip}.{k}", f"a moment of inertia cannot be negative, got {v[k]:g}")
        inertia = np.array([[v["xx"], v["xy"], v["xz"]], [v["xy"], v["yy"], v["yz"]],
                            [v["xz"], v["yz"], v["zz"]]])
        check_rigid_inertia(inertia, ip, ck)
    thrusters = []
    if raw.get("thrusters") is not None:
        seen: dict = {}
        for i, t in enumerate(ck.sequence(raw["thrusters"], path + ".thrusters")):
            tp = f"{path}.thrusters[{i}]"
            ck.mapping(t, tp, ("name", "position", "direction"), what="a thruster mapping")
            name = ck.unique_name(t["name"], tp + ".name", seen, "thruster name")
            pos = ck.vector(t["position"], tp + ".position", 3)
            d = ck.vector(t["direction"], tp + ".direction", 3)
            n = float(np.linalg.norm(d))
            if abs(n - 1.0) > UNIT_TOL:
                raise ck.error(tp + ".direction", f"direction must be a unit vector, its "
                                                  f"length is {n:.6g}")
            thrusters.append(Thruster(name, pos, d / n))
    return RigidPart(mass, cg, inertia, tuple(thrusters))


def parse_free_flight(raw, path, ck: Checker) -> FreeFlightSpec:
    if raw is True or raw == {}:
        raw = {}
    ck.mapping(raw, path, (), ("world", "initial"), what="a free_flight mapping")
    world = ck.string(raw.get("world", "ENU"), path + ".world", WORLDS)
    ip = path + ".initial"
    ini = raw.get("initial") or {}
    ck.mapping(ini, ip, (), ("position", "attitude", "velocity", "angular_velocity"),
               what="a mapping {position, attitude, velocity, angular_velocity}")
    pos = ck.vector(ini["position"], ip + ".position", 3) if "position" in ini else np.zeros(3)
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    if ini.get("attitude") is not None:
        ap = ip + ".attitude"
        att = ini["attitude"]
        if isinstance(att, dict):
            ck.mapping(att, ap, (), ("roll", "pitch", "yaw"),
                       what="a mapping {roll, pitch, yaw} [rad]")
            quat = quat_from_euler(*(ck.number(att.get(k, 0.0), f"{ap}.{k}")
                                     for k in ("roll", "pitch", "yaw")))
        elif isinstance(att, list) and len(att) == 4:
            quat = ck.vector(att, ap, 4)
            n = float(np.linalg.norm(quat))
            if abs(n - 1.0) > UNIT_TOL:
                raise ck.error(ap, f"attitude quaternion [qw, qx, qy, qz] must have unit "
                                   f"length, its length is {n:.6g}")
            quat = quat / n
        else:
            raise ck.error(ap, f"expected a quaternion [qw, qx, qy, qz] (B to world) or a "
                               f"mapping {{roll, pitch, yaw}} [rad], got {describe(att)}")
    vel = ck.vector(ini["velocity"], ip + ".velocity", 3) if "velocity" in ini else None
    om = (ck.vector(ini["angular_velocity"], ip + ".angular_velocity", 3)
          if "angular_velocity" in ini else np.zeros(3))
    return FreeFlightSpec(world, pos, quat, vel, om)
