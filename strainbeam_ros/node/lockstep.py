"""Lockstep with a flight stack, tentative steps and honest lag: a mixin of
:class:`~strainbeam_ros.node.sim.WingSim` (plain Python, no rclpy).

Lockstep (``lockstep_topic: body_imu``)
---------------------------------------
Every accepted ``body_imu`` sample is the body state of the next tick: the
core holds it (as any body_imu sample, :meth:`WingSim.receive_body_imu`),
advances exactly one tick (1/rate_hz of simulated time, the substeps of
:meth:`substeps`) and publishes that tick's outputs, stamped ``stamp +
period_ns()`` (integer nanoseconds: the time the outputs belong to, the end
of the tick whose body motion the sample held).  Nothing here reads a
wall clock or /clock to decide anything, so identical samples give
bit-identical outputs whatever their pace.  A sample must carry a stamp
later than the last committed one (rejected, kind ``range``, else); one
whose stamp is not the last one plus one tick is taken but counted
(``lockstep_stamp_gaps``).  No tick timer runs; the adapter calls
:meth:`lockstep_sample` from the subscription callback, which never waits.

Tentative steps (strong coupling)
---------------------------------
:meth:`tentative_sample` steps the next tick from the committed state with
a given body sample and returns its root wrench and IMU readings without
committing anything (:class:`~strainbeam_ros.beam.coupling.TentativeStep`:
the stepper's state, factorization included, is put back at once; the
held body sample and the rate filter of the core too).  The commit is the
lockstep sample itself: the flight stack sends its converged body state
on ``body_imu`` and the tick is stepped with it, bit for bit what the last
try with the same sample gave (docs/node.md "Tentative steps").

Lag
---
:meth:`note_lag` records, per tick, how far the outputs' stamp is behind
the stamp clock (the clock that drives the node: the wall clock, or
/clock under ``use_sim_time``) when they are made, and the stamp of the
body sample the tick held (echoed to the adapter as
``TickOutput.input_stamp_ns``); diagnostics report them (``lag_s``,
``input_age_s``) and go WARN above one tick, ERROR above ``lag_error_s``.
"""

from __future__ import annotations

import copy
import math
from typing import Optional

import numpy as np

from ..errors import SolverError
from .inputs import Rejected, check_body_accel, check_body_imu
from .stepper import SOLVER_ERRORS, FlightStepper

#: stamps of successive lockstep samples may differ from one tick by this
#: much [ns] before the sample counts as a gap (a flight stack's float time)
STAMP_SLACK_NS = 1000


def stamp_seconds_ns(ns: int) -> float:
    """Integer nanoseconds as seconds, computed as the adapter computes a
    message stamp (sec + 1e-9 nanosec), so both paths give the same float."""
    ns = int(ns)
    return ns // 1_000_000_000 + 1e-9 * (ns % 1_000_000_000)


class LockstepCore:
    """Lockstep ticks, tentative steps and lag bookkeeping (a mixin of
    WingSim; it uses the core's ``p``, ``clock``, ``transient``, ``inputs``,
    ``tick``, ``receive_body_imu``, ``apply_inputs`` and ``log``)."""

    def _init_lockstep(self):
        #: lockstep samples taken, their stamps off the one-tick spacing,
        #: tentative steps made
        self.lockstep_samples = 0
        self.lockstep_stamp_gaps = 0
        self.tentative_steps = 0
        self.tentative_failures = 0
        self._ls_last_stamp_ns = None     # stamp of the last committed sample [ns]
        self._ls_out_ns = None            # stamp of that tick's outputs [ns]
        self._ls_last_at = self.clock()   # core clock of the last sample (or start)
        #: stamp [ns] of the held body_imu sample (None: none, or no stamp)
        self.body_stamp_ns = None
        #: stamp [ns] of the body sample the last tick held (None: none)
        self.tick_input_ns = None
        #: the last tick's outputs behind the stamp clock [s], and the age of
        #: its body sample at the outputs' time [s] (None: no sample held)
        self.lag_s = 0.0
        self.input_age_s = None
        self._lag_ns = 0
        # a tick held (paused or after a failure): the next advancing tick
        # starts the stamps' epoch afresh (see WingSim._stamp_ns)
        self._held_stamps = False
        self._tent = None
        self._ls_parts = {}               # stamp -> the parts of a tick received
        self._try_parts = {}              # kind -> (stamp, args) of the try in flight

    # ------------------------------------------------------------ state
    @property
    def lockstep(self) -> bool:
        """The ticks follow the flight stack's samples (``lockstep_topic`` set)."""
        return bool(self.p.get("lockstep_topic"))

    def period_ns(self) -> int:
        """One tick [ns] (1/rate_hz rounded to the nanosecond)."""
        return int(round(1e9 / self.p["rate_hz"]))

    def substeps(self):
        """``(n, h)``: the tick's ceil(period/dt) equal substeps of h [s]."""
        period = 1.0 / self.p["rate_hz"]
        n = max(1, math.ceil(period / self.p["dt"] - 1e-9))
        return n, period / n

    def lockstep_silence(self, now: float) -> Optional[float]:
        """Seconds of the core's clock since the last lockstep sample (since
        the start before the first), or None when not in lockstep."""
        return (now - self._ls_last_at) if self.lockstep else None

    def _check_lockstep_stamp(self, stamp_ns: int, topic: str):
        if not self.lockstep:
            raise Rejected("unknown_target", f"{topic}: lockstep is off (lockstep_topic '')")
        if stamp_ns <= 0:
            raise Rejected("range", f"{topic}: lockstep needs the sample's time: "
                                    "header.stamp is zero")
        last = self._ls_last_stamp_ns
        if last is not None and stamp_ns <= last:
            raise Rejected("range", f"{topic}: stamp {stamp_ns * 1e-9:.9f} s is not after "
                                    f"the last committed sample's {last * 1e-9:.9f} s")

    # ------------------------------------------------------------ lockstep
    @property
    def lockstep_parts(self) -> tuple:
        """The messages one lockstep tick takes: ``("imu",)``, or with
        ``lockstep_topic: body_imu+body_accel`` ``("imu", "accel")`` (paired
        by their stamps)."""
        return ("imu", "accel") if self.p.get("lockstep_topic") == "body_imu+body_accel" \
            else ("imu",)

    def _check_part(self, kind, args, stamp_ns, topic):
        """Reject (raise) a lockstep part that cannot be taken: stamp, and
        the message checks of its kind (so a bad part is refused at once)."""
        self._check_lockstep_stamp(stamp_ns, topic)
        if kind == "accel":
            if "accel" not in self.lockstep_parts:
                raise Rejected("unknown_target", f"{topic}: lockstep_topic is "
                                                 f"'{self.p['lockstep_topic']}'")
            check_body_accel(args[0], args[1], self.p)
        else:
            check_body_imu(args[0], args[1], args[3], args[2], self.p)

    def lockstep_sample(self, angular_velocity, specific_force, frame: str = "",
                        orientation=None, stamp_ns: int = 0, publish=None,
                        now: float = None) -> Optional[str]:
        """A lockstep ``body_imu`` sample (as :meth:`receive_body_imu`;
        ``stamp_ns``: its header stamp [ns], required): held, then one tick
        is run and its outputs handed to ``publish`` (a TickOutput, stamp
        ``stamp_ns + period_ns()``).  With ``body_imu+body_accel`` the tick
        runs once the ``body_accel`` of the same stamp is there too
        (:meth:`lockstep_accel`; ticks in stamp order, whichever part
        arrives first).  Returns None, or the reason the sample was
        rejected (counted; no tick)."""
        return self._lockstep_part("imu", (angular_velocity, specific_force, frame,
                                           orientation), stamp_ns, publish, now, "body_imu")

    def lockstep_accel(self, angular_acceleration, frame: str = "", stamp_ns: int = 0,
                       publish=None, now: float = None) -> Optional[str]:
        """The ``body_accel`` part of a lockstep tick (``lockstep_topic:
        body_imu+body_accel``): angular acceleration [rad/s^2], ``body_axes``
        axes, held for the tick of the same stamp instead of the
        differentiated rate.  Returns None or the reason it was rejected."""
        return self._lockstep_part("accel", (angular_acceleration, frame), stamp_ns, publish,
                                   now, "body_accel")

    def _lockstep_part(self, kind, args, stamp_ns, publish, now, topic):
        now = self.clock() if now is None else now
        stamp_ns = int(stamp_ns)
        try:
            self._check_part(kind, args, stamp_ns, topic)
            parts = self._ls_parts.setdefault(stamp_ns, {})
            if kind in parts:
                raise Rejected("range", f"{topic}: a second sample stamped "
                                        f"{stamp_ns * 1e-9:.9f} s")
        except Rejected as exc:
            return self._reject(exc)
        parts[kind] = args
        self._ls_last_at = now
        while self._ls_parts:
            first = min(self._ls_parts)
            got = self._ls_parts[first]
            if not all(k in got for k in self.lockstep_parts):
                break
            del self._ls_parts[first]
            self._lockstep_tick(first, got, publish, now)
        return None

    def _lockstep_tick(self, stamp_ns, parts, publish, now):
        if "accel" in parts:
            a, frame = parts["accel"]
            self.receive_body_accel(a, frame, now=now)
        w, f, frame, q = parts["imu"]
        self.receive_body_imu(w, f, frame, orientation=q, stamp=stamp_seconds_ns(stamp_ns),
                              stamp_ns=stamp_ns, now=now)
        last, period = self._ls_last_stamp_ns, self.period_ns()
        if last is not None and abs(stamp_ns - last - period) > STAMP_SLACK_NS:
            self.lockstep_stamp_gaps += 1
            self.log("warning", f"lockstep: body_imu stamp {(stamp_ns - last) * 1e-9:.6g} s "
                                f"after the last, not one tick ({period * 1e-9:g} s): the "
                                "node advances one tick per sample", throttle=True)
        self._ls_last_stamp_ns = stamp_ns
        self.lockstep_samples += 1
        self._ls_out_ns = stamp_ns + period
        self.tick(now=now, publish=publish)

    @property
    def lockstep_waiting(self) -> int:
        """Stamps with parts received whose tick has not run yet (a part
        missing, or an earlier stamp's)."""
        return len(self._ls_parts)

    def tentative_sample(self, angular_velocity, specific_force, frame: str = "",
                         orientation=None, stamp_ns: int = 0, now: float = None):
        """Step the next tick from the committed state with this body sample
        (stamp ``stamp_ns`` [ns], after the last committed one) without
        committing.  Returns ``(readings, out_stamp_ns, reason)``: the root
        wrench and IMU readings at the end of the tried tick
        (``beam.outputs.Readings``) and their stamp (``stamp_ns +
        period_ns()``), or ``(None, None, reason)`` when the sample was
        rejected (counted) or the step failed (counted in
        ``tentative_failures``, logged; the committed state is untouched
        either way).  With ``body_imu+body_accel`` the try waits for its
        :meth:`tentative_accel` of the same stamp: ``(None, None, None)``
        until both are there."""
        return self._tentative_part("imu", (angular_velocity, specific_force, frame,
                                            orientation), stamp_ns, now,
                                    "tentative/body_imu")

    def tentative_accel(self, angular_acceleration, frame: str = "", stamp_ns: int = 0,
                        now: float = None):
        """The ``body_accel`` part of a try (``body_imu+body_accel``); as
        :meth:`tentative_sample`."""
        return self._tentative_part("accel", (angular_acceleration, frame), stamp_ns, now,
                                    "tentative/body_accel")

    def _tentative_part(self, kind, args, stamp_ns, now, topic):
        now = self.clock() if now is None else now
        stamp_ns = int(stamp_ns)
        try:
            self._check_part(kind, args, stamp_ns, topic)
            if not isinstance(self.transient, FlightStepper):
                raise Rejected("unknown_target", "the stepper gives no root wrench")
            if self.paused:
                raise Rejected("range", f"{topic}: the node is paused")
        except Rejected as exc:
            return None, None, self._reject(exc)
        # one try in flight: a part of another stamp replaces the waiting one
        self._try_parts = {k: v for k, v in self._try_parts.items() if v[0] == stamp_ns}
        self._try_parts[kind] = (stamp_ns, args)
        if not all(k in self._try_parts for k in self.lockstep_parts):
            return None, None, None
        parts, self._try_parts = self._try_parts, {}
        return self._try(stamp_ns, {k: v[1] for k, v in parts.items()}, now)

    def _try(self, stamp_ns, parts, now):
        from ..beam.coupling import TentativeStep

        saved = (copy.deepcopy(self.inputs["body_motion"]), copy.deepcopy(self._rate_filter),
                 self.body_stamp_ns)
        tr = self.transient
        if self._tent is None or self._tent.sim is not tr:
            self._tent = TentativeStep(tr)
        readings, reason = None, None
        try:
            if "accel" in parts:
                a, frame = parts["accel"]
                self.receive_body_accel(a, frame, now=now)
            w, f, frame, q = parts["imu"]
            self.receive_body_imu(w, f, frame, orientation=q,
                                  stamp=stamp_seconds_ns(stamp_ns), stamp_ns=stamp_ns, now=now)
            self.apply_inputs(now)
            n, h = self.substeps()
            readings = self._tent.try_step(h)
            for _ in range(n - 1):
                tr.step(h)
            if n > 1:
                readings = tr.outputs()
            if not all(np.all(np.isfinite(x)) for x in (
                    readings.root_force, readings.root_moment,
                    readings.imu_specific_force, readings.imu_angular_velocity)):
                raise SolverError("the tried state is not finite")
        except SOLVER_ERRORS as exc:
            self.tentative_failures += 1
            reason = f"tentative step failed: {type(exc).__name__}: {exc}"
            self.log("error", f"lockstep: {reason}", throttle=True)
        finally:
            # the committed state back: the stepper's, the held sample's,
            # the rate filter's; the held body motion is handed to the
            # stepper again on the next tick
            self._tent.discard()
            self.inputs["body_motion"], self._rate_filter, self.body_stamp_ns = saved
            self._body_version = None
        if reason is not None:
            return None, None, reason
        self.tentative_steps += 1
        return readings, stamp_ns + self.period_ns(), None

    # ------------------------------------------------------------ lag
    def note_lag(self, out):
        """After a tick's outputs were made: its lag and input age."""
        self.lag_s = self._lag_ns * 1e-9
        w = self._window
        w.lag_max = max(w.lag_max, self.lag_s)
        ins = self.tick_input_ns
        self.input_age_s = None if ins is None else (out.stamp_ns - ins) * 1e-9
