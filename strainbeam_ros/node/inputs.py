"""The inputs of :class:`~strainbeam_ros.node.sim.WingSim`: held-input
tables and the pure checks of every received message (no rclpy, no
solver state).

Held inputs
-----------
:class:`HeldInputs` is one named table of inputs with the time each was
last renewed; the core keeps one per kind (``loads`` keyed by station,
``distributed_loads`` keyed by member, ``nodal_loads``, ``body_motion``,
``air``, ``flaps``) in ``WingSim.inputs``, and any change bumps the
table's ``version``, which the core's retry policy keys on.

Checks
------
Each ``check_*`` function takes a received message's values and the node
parameters it needs, and returns the checked values or raises
:class:`Rejected` (``kind`` one of :data:`REJECT_KINDS`, the text the
reason for the log).  Vectors are returned in the axes they were received
in unless the docstring says FLU; the core converts and holds them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Dict, List, Mapping, Optional

import numpy as np

from .flight import nodal_layout_problem, to_flu


@dataclass(frozen=True)
class Wrench:
    """A checked wrench: force [N or N/m] and moment [N m or N m/m], shape
    (3,); ``follower``: components in the node's (or member's) local frame,
    else body-frame components (a dead load)."""

    force: np.ndarray
    moment: np.ndarray
    follower: bool

    def is_zero(self) -> bool:
        return not np.any(self.force) and not np.any(self.moment)

    def same_as(self, other) -> bool:
        return (other is not None and other.follower == self.follower
                and np.array_equal(other.force, self.force)
                and np.array_equal(other.moment, self.moment))


@dataclass
class Held:
    """One held input: its value and the clock time it was last renewed [s]."""

    value: object
    received: float


class HeldInputs:
    """Inputs by key (a station, a member, ...) held until replaced,
    removed, or not renewed within a timeout.

    ``timeout``: seconds after which an input not renewed is dropped; None
    uses the core's ``load_timeout`` parameter, 0 holds forever.
    ``version`` counts the changes (a renewal with the same value is not one).
    """

    def __init__(self, name: str, timeout: Optional[float] = None,
                 timeout_param: Optional[str] = None):
        self.name = name
        self.timeout = timeout
        #: the parameter that holds the timeout (read on every tick), if any
        self.timeout_param = timeout_param
        self.version = 0
        self._held: Dict[str, Held] = {}

    def put(self, key, value, now: float, same: Callable = None) -> bool:
        """Hold ``value`` under ``key`` (renewed at ``now``).  ``same(old,
        new)`` says whether the value is unchanged (default ``==``).  Returns
        True when that changed the inputs."""
        old = self._held.get(key)
        unchanged = old is not None and (same(old.value, value) if same
                                         else old.value == value)
        self._held[key] = Held(value, now)
        if not unchanged:
            self.version += 1
        return not unchanged

    def remove(self, key) -> bool:
        """Drop ``key``; True if it was held."""
        if self._held.pop(key, None) is None:
            return False
        self.version += 1
        return True

    def expire(self, now: float, timeout: float) -> List[str]:
        """Drop every input not renewed for more than ``timeout`` seconds
        (``timeout <= 0``: none); returns their keys."""
        if timeout is None or timeout <= 0.0:
            return []
        gone = [k for k, h in self._held.items() if now - h.received > timeout]
        for k in gone:
            del self._held[k]
        if gone:
            self.version += 1
        return gone

    def clear(self):
        if self._held:
            self._held.clear()
            self.version += 1

    def __contains__(self, key):
        return key in self._held

    def __len__(self):
        return len(self._held)

    def __getitem__(self, key):
        return self._held[key].value

    def get(self, key, default=None):
        h = self._held.get(key)
        return default if h is None else h.value

    def received(self, key) -> float:
        return self._held[key].received

    def keys(self):
        return list(self._held)

    def items(self):
        """``[(key, value), ...]`` in the order the keys were first held."""
        return [(k, h.value) for k, h in self._held.items()]


class Rejected(ValueError):
    """An input refused before it reaches the solver.  ``kind``: one of
    :data:`REJECT_KINDS`; ``str(exc)``: the reason for the log."""

    def __init__(self, kind: str, reason: str):
        super().__init__(reason)
        self.kind = kind


#: rejection reasons counted separately (WingSim.rejected_by_kind): a frame
#: rule, NaN/Inf, force or moment magnitude, an unknown station/member or a
#: model without that input, a range (absurd magnitudes, a non-unit
#: quaternion, no flow), a nodal_loads layout, and ``undecodable`` (a
#: message the middleware could not hand over, counted by the adapter)
REJECT_KINDS = ("frame", "non_finite", "force", "moment", "unknown_target", "range", "layout",
                "undecodable")


def wrench_is_follower(frame: str, body_frame: str, own_frame: str) -> bool:
    """The load frame rule of docs/node.md for a ``header.frame_id``: empty
    or ``body_frame``: a dead load (False); ``own_frame`` (e.g.
    ``base_link/tip``): a follower load (True); a leading '/' is ignored;
    anything else raises :class:`Rejected`."""
    frame = frame.lstrip("/")
    if frame in ("", body_frame):
        return False
    if frame == own_frame:
        return True
    raise Rejected("frame", f"frame '{frame}' is neither '{body_frame}' (dead, body frame), "
                            f"empty, nor '{own_frame}' (follower)")


def check_wrench(force, moment, frame: str, *, body_frame: str, own_frame: str,
                 max_force: float, max_moment: float, per_length: bool = False) -> Wrench:
    """A received wrench as a :class:`Wrench`, or :class:`Rejected`: the
    frame rule (:func:`wrench_is_follower`), then finite components, then
    ``|force| <= max_force`` [N; N/m with ``per_length``] and ``|moment| <=
    max_moment`` [N m; N m/m]."""
    follower = wrench_is_follower(frame, body_frame, own_frame)
    f = np.array(force, float).reshape(3)
    m = np.array(moment, float).reshape(3)
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(m))):
        raise Rejected("non_finite", "NaN or Inf in the wrench")
    unit = "/m" if per_length else ""
    fn, mn = float(np.linalg.norm(f)), float(np.linalg.norm(m))
    if fn > max_force:
        raise Rejected("force", f"|force| = {fn:.4g} N{unit} exceeds max_force {max_force:.4g}")
    if mn > max_moment:
        raise Rejected("moment", f"|moment| = {mn:.4g} N m{unit} exceeds max_moment "
                                 f"{max_moment:.4g}")
    return Wrench(f, m, follower)



def check_body_frame(frame: str, frame_id: str, body_axes: str):
    """The body frame rule of docs/node.md for body_imu, body_accel,
    air_velocity and gust: ``header.frame_id`` empty or ``frame_id`` (with
    ``body_axes`` FRD also ``<frame_id>_frd``); a leading '/' is ignored;
    else :class:`Rejected` (kind ``frame``)."""
    frame = frame.lstrip("/")
    ok = ("", frame_id)
    if body_axes == "FRD":
        ok += (frame_id + "_frd",)
    if frame not in ok:
        raise Rejected("frame", f"frame '{frame}' is not the body frame "
                                f"{' or '.join(repr(x) for x in ok[1:])} (or empty)")


def check_body_imu(angular_velocity, specific_force, orientation, frame: str, p: Mapping):
    """A ``body_imu`` message checked: ``(w (3,) [rad/s], f (3,) [m/s^2], q
    (4,) x, y, z, w or None)`` in the ``body_axes`` axes as received.  An
    all-zero orientation (drivers without an attitude send that) is None.
    ``p``: the node parameters ``frame_id``, ``body_axes``,
    ``max_angular_velocity``, ``max_specific_force``.  Raises
    :class:`Rejected`: frame, non-finite values, magnitudes above the
    limits, an orientation more than 0.1 from unit length."""
    check_body_frame(frame, p["frame_id"], p["body_axes"])
    w = np.array(angular_velocity, float).reshape(3)
    f = np.array(specific_force, float).reshape(3)
    q = None if orientation is None else np.array(orientation, float).reshape(4)
    if q is not None and np.all(np.isfinite(q)) and not np.any(q):
        q = None                # all zeros: drivers without an attitude send that
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(f))
            and (q is None or np.all(np.isfinite(q)))):
        raise Rejected("non_finite", "NaN or Inf in body_imu")
    wn, fn = float(np.linalg.norm(w)), float(np.linalg.norm(f))
    if wn > p["max_angular_velocity"]:
        raise Rejected("range", f"|angular velocity| = {wn:.4g} rad/s exceeds "
                                "max_angular_velocity "
                                f"{p['max_angular_velocity']:.4g}")
    if fn > p["max_specific_force"]:
        raise Rejected("range", f"|specific force| = {fn:.4g} m/s^2 exceeds "
                                "max_specific_force "
                                f"{p['max_specific_force']:.4g}")
    if q is not None and abs(float(np.linalg.norm(q)) - 1.0) > 0.1:
        raise Rejected("range", f"orientation |q| = {np.linalg.norm(q):.4g} is not "
                                "a unit quaternion")
    return w, f, q


def check_body_accel(angular_acceleration, frame: str, p: Mapping) -> np.ndarray:
    """A ``body_accel`` message's angular part checked: (3,) [rad/s^2] in
    the ``body_axes`` axes as received.  ``p``: ``frame_id``,
    ``body_axes``, ``max_angular_acceleration``.  Raises :class:`Rejected`."""
    check_body_frame(frame, p["frame_id"], p["body_axes"])
    a = np.array(angular_acceleration, float).reshape(3)
    if not np.all(np.isfinite(a)):
        raise Rejected("non_finite", "NaN or Inf in body_accel")
    an = float(np.linalg.norm(a))
    if an > p["max_angular_acceleration"]:
        raise Rejected("range", f"|angular acceleration| = {an:.4g} rad/s^2 exceeds "
                                "max_angular_acceleration "
                                f"{p['max_angular_acceleration']:.4g}")
    return a


def check_nodal_loads(data, sizes, offset: int, n_nodes: int, max_force: float,
                      max_moment: float) -> np.ndarray:
    """A ``nodal_loads`` Float64MultiArray checked: ``data``, its layout dim
    ``sizes`` and ``data_offset`` as an (n_nodes, 6) array (fx fy fz [N],
    mx my mz [N m] per node, body frame).  Raises :class:`Rejected`: the
    layout, non-finite values, a node's |force| above ``max_force`` [N] or
    |moment| above ``max_moment`` [N m]."""
    data = np.asarray(data, float)
    why = nodal_layout_problem(sizes, data.size, int(offset), n_nodes)
    if why:
        raise Rejected("layout", why)
    a = data[int(offset):].reshape(n_nodes, 6)
    if not np.all(np.isfinite(a)):
        raise Rejected("non_finite", "NaN or Inf in nodal_loads")
    fn = np.linalg.norm(a[:, :3], axis=1)
    mn = np.linalg.norm(a[:, 3:], axis=1)
    if fn.max() > max_force:
        raise Rejected("force", f"node {int(fn.argmax())}: |force| = {fn.max():.4g} N "
                                f"exceeds max_force {max_force:.4g}")
    if mn.max() > max_moment:
        raise Rejected("moment", f"node {int(mn.argmax())}: |moment| = "
                                 f"{mn.max():.4g} N m exceeds max_moment "
                                 f"{max_moment:.4g}")
    return a


def check_air_vector(v, frame: str, what: str, p: Mapping) -> np.ndarray:
    """An air velocity or gust vector [m/s] checked and turned to FLU body
    axes (3,).  ``what`` names it in the reason; ``p``: ``frame_id``,
    ``body_axes``, ``max_airspeed``.  Raises :class:`Rejected`."""
    check_body_frame(frame, p["frame_id"], p["body_axes"])
    v = np.array(v, float).reshape(3)
    if not np.all(np.isfinite(v)):
        raise Rejected("non_finite", f"NaN or Inf in {what}")
    vn = float(np.linalg.norm(v))
    if vn > p["max_airspeed"]:
        raise Rejected("range", f"|{what}| = {vn:.4g} m/s exceeds max_airspeed "
                                f"{p['max_airspeed']:.4g}")
    return to_flu(v, p["body_axes"])


def check_airspeed(v_flu, min_airspeed: float, gust: bool = False):
    """Rejected (kind ``range``) when the airspeed |v_flu| [m/s] is below
    ``min_airspeed`` (strip theory needs flow); ``gust``: the airspeed is
    what a gust leaves of the freestream."""
    vn = float(np.linalg.norm(v_flu))
    if vn >= min_airspeed:
        return
    if gust:
        raise Rejected("range", f"the gust leaves an airspeed of {vn:.4g} m/s, below "
                                f"min_airspeed {min_airspeed:.4g}")
    raise Rejected("range", f"airspeed {vn:.4g} m/s is below min_airspeed "
                            f"{min_airspeed:.4g} (strip theory needs flow)")


def check_flap(name: str, delta, flap_names, max_flap_deflection: float) -> float:
    """A ``flaps/<name>`` deflection [rad] checked: a known flap of
    ``flap_names``, finite, ``|delta| <= max_flap_deflection``.  Raises
    :class:`Rejected`."""
    if name not in flap_names:
        raise Rejected("unknown_target", f"no flap '{name}'")
    d = float(delta)
    if not math.isfinite(d):
        raise Rejected("non_finite", f"NaN or Inf on flaps/{name}")
    if abs(d) > max_flap_deflection:
        raise Rejected("range", f"|deflection| = {abs(d):.4g} rad exceeds "
                                "max_flap_deflection "
                                f"{max_flap_deflection:.4g}")
    return d
