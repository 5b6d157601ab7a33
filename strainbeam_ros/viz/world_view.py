"""The world view of the rerun mirror in free flight (no ROS).

In ``flight_mode: free`` the aircraft moves through the world frame
``odom`` (ENU, REP-105): :class:`~strainbeam_ros.viz.rerun_mirror.RerunMirror`
logs its body-frame entities under ``/world/aircraft`` and this helper logs

* ``/world/aircraft``: a ``Transform3D`` per tick (translation = B's
  origin [m, odom], quaternion x, y, z, w = base_link -> odom), which
  moves the beam, surface, frames, loads and lift arrows with the aircraft;
* ``/world/trail``: ``LineStrips3D``, one strip of B's path [m, odom], a
  point every ``trail_step`` seconds of simulated time (at most
  ``MAX_TRAIL`` points: beyond, every second point is dropped), logged when
  a point is added;
* ``/world/ground``: a static square grid of ``LineStrips3D`` at
  ``ground_altitude`` [m] (up), centred under the start position, lines every
  ``spacing`` m (a round number about twice the model's extent), 2 x
  ``half_lines`` cells across.
"""

from __future__ import annotations

import numpy as np

from .geometry import nice_ceil

#: largest number of trail points kept
MAX_TRAIL = 4000


class WorldView:
    """Trail and ground grid of one recording.  ``extent`` [m]: the model's
    size; ``ground_altitude`` [m, odom z]; ``start_position`` (3,) [m, odom]
    or None (the origin); ``trail_step`` [s] of simulated time between
    trail points."""

    def __init__(self, extent: float, ground_altitude: float = 0.0, start_position=None,
                 trail_step: float = 0.1, half_lines: int = 20):
        self.extent = float(extent)
        self.ground = float(ground_altitude)
        self.start = (np.zeros(3) if start_position is None
                      else np.asarray(start_position, float).reshape(3).copy())
        self.trail_step = float(trail_step)
        self.spacing = nice_ceil(2.0 * self.extent) or 1.0
        self.half_lines = int(half_lines)
        self.trail = []
        self._trail_t = -np.inf

    def grid_lines(self) -> list:
        """The ground grid: a list of (2, 3) segments [m, odom]."""
        n, d = self.half_lines, self.spacing
        cx = round(self.start[0] / d) * d
        cy = round(self.start[1] / d) * d
        L = n * d
        lines = []
        for k in range(-n, n + 1):
            lines.append([[cx + k * d, cy - L, self.ground], [cx + k * d, cy + L, self.ground]])
            lines.append([[cx - L, cy + k * d, self.ground], [cx + L, cy + k * d, self.ground]])
        return [np.array(s) for s in lines]

    def log_static(self, rr, rec):
        rec.log("/world/ground", rr.LineStrips3D(
            self.grid_lines(), colors=[[120, 140, 110]], radii=[0.002 * self.spacing]),
            static=True)
        rec.log("/world/trail", rr.LineStrips3D.from_fields(
            colors=[[230, 120, 30]], radii=[0.004 * self.extent]), static=True)

    def _add(self, t: float, position) -> bool:
        """Append B's position at simulated time t when due; True if added."""
        if t < self._trail_t + self.trail_step - 1e-9 and t >= self._trail_t:
            return False
        if t < self._trail_t:             # time went back (reset): a new trail
            self.trail = []
        self._trail_t = t
        self.trail.append(np.asarray(position, float).copy())
        if len(self.trail) > MAX_TRAIL:
            self.trail = self.trail[::2]
        return True

    def _log_trail(self, rr, rec):
        if len(self.trail) >= 2:
            rec.log("/world/trail", rr.LineStrips3D.from_fields(strips=[np.array(self.trail)]))

    def log(self, rr, rec, frame):
        """One tick (the mirror's time is set to ``frame.t``)."""
        rec.log("/world/aircraft", rr.Transform3D(
            translation=np.asarray(frame.body_position, float),
            quaternion=rr.Quaternion(xyzw=np.asarray(frame.body_orientation, float))))
        if self._add(float(frame.t), frame.body_position):
            self._log_trail(rr, rec)

    def send(self, rr, rec, frames):
        """Several ticks: the transforms as columns, the trail once at the
        last tick that added a point."""
        fl = [fr for fr in frames if fr.body_position is not None]
        if not fl:
            return
        ts = np.array([float(fr.t) for fr in fl])
        idx = [rr.TimeColumn("sim_time", duration=np.round(ts * 1e9).astype("timedelta64[ns]"))]
        rec.send_columns("/world/aircraft", indexes=idx, columns=rr.Transform3D.columns(
            translation=np.stack([np.asarray(fr.body_position, float) for fr in fl]),
            quaternion=np.stack([np.asarray(fr.body_orientation, float) for fr in fl])))
        last = None
        for fr in fl:
            if self._add(float(fr.t), fr.body_position):
                last = fr
        if last is not None:
            rec.set_time("sim_time", duration=float(last.t))
            self._log_trail(rr, rec)
