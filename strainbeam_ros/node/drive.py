"""How :class:`~strainbeam_ros.node.sim.WingSim` hands its held inputs to
the stepper: loads as a LoadSet, the body motion as a sample-and-hold
BodyMotion, air data, gust and flaps into the stepper's AeroModel, and the
strips' air loads read back for the lift markers.

This is the one place that knows how inputs reach the solver: everything
goes through ``Transient.set_inputs`` (beam/step_inputs.py), which applies
it at the start of the next step.  :class:`StepperDrive` is a mixin of ``WingSim``: it uses the
core's ``inputs`` tables, ``transient``, ``aero``, ``p``, ``model`` and
``log``.
"""

from __future__ import annotations

import numpy as np

from ..aero.strips import AirData
from ..beam.loads import DistributedLoad, LoadSet, PointLoad
from .stepper import SOLVER_ERRORS


class StepperDrive:
    """The held inputs into the stepper (a mixin of WingSim; see the module
    docstring)."""

    def _apply_air(self):
        """Held air data, gust and flaps, and the air_density parameter, into
        the stepper (``set_inputs``; only when one of them changed)."""
        rho = self.p["air_density"]
        ver = (self.inputs["air"].version, self.inputs["flaps"].version, rho,
               self._trim_version)
        if ver == self._air_version:
            return
        self._air_version = ver
        air0 = self._air0                 # the model file's air (AirData)
        held = self.inputs["air"]
        air = AirData(held.get("freestream", air0.velocity),
                      air0.density if rho < 0 else float(rho))
        # a held gust is uniform over the span and constant between messages;
        # in free flight the gust is a world vector added to the wind
        # (node/free_flight.py) and the trim's flaps are the baseline
        self.transient.set_inputs(air=air, gust=None if self.free else held.get("gust"),
                                  flaps=self.current_flaps())

    def lift_distribution(self, H):
        """(positions (n, 3) [m], air force per unit span (n, 3) [N/m]) of
        every strip at the current state, body frame (the stepper's own air
        evaluation, ``Transient.lift_distribution``), or None without aero
        or when it is not finite."""
        if self.aero is None:
            return None
        try:
            return self.transient.lift_distribution()
        except SOLVER_ERRORS:
            return None

    def current_body_motion(self):
        """The held body motion as a sample-and-hold ``BodyMotion`` (or None:
        the model's gravity, no motion)."""
        s = self.body_motion.get("imu")
        if s is None:
            return None
        from ..beam.body_motion import BodyMotion
        alpha = self.body_motion.get("accel")
        return BodyMotion.hold(s.w, s.alpha if alpha is None else alpha, s.f)

    def _nodal_point_loads(self):
        a = self.nodal_loads.get("nodes")
        if a is None:
            return []
        rows = np.flatnonzero(np.any(a != 0.0, axis=1))
        return [PointLoad(node=int(n), force=a[n, :3].copy(), moment=a[n, 3:].copy(),
                          follower=False, name=f"nodal_loads[{n}]") for n in rows]

    def current_loadset(self) -> LoadSet:
        """The held loads as a LoadSet (copies); ``nodal_loads`` rows are
        dead point loads at their nodes."""
        st = self.model.stations
        point = [PointLoad(node=st[k].node, force=w.force.copy(), moment=w.moment.copy(),
                           follower=w.follower, name=k) for k, w in self.point_loads.items()]
        point += self._nodal_point_loads()
        dist = [DistributedLoad(member=k, force=w.force.copy(), moment=w.moment.copy(),
                                follower=w.follower)
                for k, w in self.distributed_loads.items()]
        return LoadSet(point=point, distributed=dist)

    def apply_inputs(self, now: float = None):
        """Drop inputs past their timeout and hand changed loads to the
        solver (every tick does this first)."""
        now = self.clock() if now is None else now
        for held in self.inputs.values():
            if held.timeout_param is not None:
                timeout = self.p[held.timeout_param]
            else:
                timeout = self.p["load_timeout"] if held.timeout is None else held.timeout
            gone = held.expire(now, timeout)
            if held.name == "wind":
                for key in gone:
                    self.log("warning", f"{key}: no message for {timeout:g} s: "
                                        f"back to no {key}", throttle=True)
                continue
            if held is self.inputs["air"]:
                for key in gone:
                    self.log("warning", f"{'air_velocity' if key == 'freestream' else key}: "
                                        f"no message for {timeout:g} s: back to the model's "
                                        f"{'freestream' if key == 'freestream' else 'still air'}",
                                        throttle=True)
                continue
            if held is self.body_motion:
                if "imu" in gone:
                    self.body_motion_timeouts += 1
                    self._rate_filter.reset()
                    self.log("warning", f"body_imu: no message for {timeout:g} s: back to "
                                        "the model's gravity and no body motion",
                                        throttle=True)
                if "accel" in gone:
                    self.log("info", f"body_accel: no message for {timeout:g} s: angular "
                                     "acceleration from the body_imu rate", throttle=True)
                continue
            for key in gone:
                self.log("info", f"{held.name}/{key}: no message for {timeout:g} s, "
                                 "load removed", throttle=True)
        version = self._loads_version
        if version != self._applied_version:
            self.transient.set_inputs(loads=self.current_loadset())
            self._applied_version = version
        if self.aero is not None:
            self._apply_air()
        if self.free:
            self._apply_free()
        bv = self.body_motion.version
        if bv != self._body_version:
            # sample and hold: the stepper reads this BodyMotion at any time
            self.transient.set_inputs(body_motion=self.current_body_motion())
            self._body_version = bv
