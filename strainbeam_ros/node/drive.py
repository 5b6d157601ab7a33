"""How :class:`~strainbeam_ros.node.sim.WingSim` hands its held inputs to
the stepper: loads as a LoadSet, the body motion as a sample-and-hold
BodyMotion, air data, gust and flaps into the stepper's AeroModel, and the
strips' air loads read back for the lift markers.

This is the one place that knows how inputs reach the solver (assigning
``loads``, ``body_motion``, ``gust`` and the AeroModel's ``V_inf``,
``delta``, ``rho``), kept apart so that it can follow the solver's input
API alone.  :class:`StepperDrive` is a mixin of ``WingSim``: it uses the
core's ``inputs`` tables, ``transient``, ``aero``, ``p``, ``model`` and
``log``.
"""

from __future__ import annotations

import numpy as np

from ..beam.loads import DistributedLoad, LoadSet, PointLoad
from .stepper import SOLVER_ERRORS


class StepperDrive:
    """The held inputs into the stepper (a mixin of WingSim; see the module
    docstring)."""

    def _apply_air(self):
        """Held air data, gust and flaps into the stepper's AeroModel (only
        when they changed), and the air_density parameter (every tick)."""
        ae = self.aero
        V0, d0, rho0 = self._aero_model
        rho = self.p["air_density"]
        ae.rho = rho0 if rho < 0 else float(rho)
        ver = (self.inputs["air"].version, self.inputs["flaps"].version)
        if ver == self._air_version:
            return
        self._air_version = ver
        air = self.inputs["air"]
        ae.V_inf = np.array(air.get("freestream", V0), float)
        delta = d0.copy()
        for name, d in self.inputs["flaps"].items():
            delta[ae.flap_names.index(name)] = d
        ae.delta = delta
        g = air.get("gust")
        if g is None:
            self.transient.gust = None
        else:
            g = np.array(g, float)

            def uniform(t, p, g=g):
                # the same gust velocity at every strip, constant in time
                return np.broadcast_to(g, p.shape).copy(), np.zeros(p.shape)
            self.transient.gust = uniform

    def lift_distribution(self, H):
        """(positions (n, 3) [m], air force per unit span (n, 3) [N/m]) of
        every strip at the current state, body frame: the stepper's air
        loads with its inflow states and the strips' elastic velocity (the
        apparent-mass term of their acceleration left out), or None
        without aero."""
        ae, tr = self.aero, self.transient
        if ae is None:
            return None
        try:
            st = tr.sys.kin.evaluate(tr.q.reshape(-1, 4), order=1,
                                     direction=tr.v.reshape(-1, 4))
            Hd = st.forward(tr.v)
            nd = ae.nodes
            vg = None
            if tr.gust is not None:
                vg = tr.gust(tr.t, st.H[nd, 0])[0]
            # the body's rotation as the strips see it (as in the stepper)
            body = ae.air_motion(tr.body_state(tr.t))
            f = ae.strip_loads(st.H[nd], Hd[nd], None, tr.mu, v_gust=vg, body=body)[0]
        except SOLVER_ERRORS:
            return None
        pos, lift = H[nd, 0].copy(), f[:, 0] / ae.width[:, None]
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(lift))):
            return None                 # never publish NaN (e.g. a failed step)
        return pos, lift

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
            self.transient.loads = self.current_loadset()
            self._applied_version = version
        if self.aero is not None:
            self._apply_air()
        bv = self.body_motion.version
        if bv != self._body_version:
            # sample and hold: the stepper reads this BodyMotion at any time
            self.transient.body_motion = self.current_body_motion()
            self._body_version = bv
