"""Roots of the flutter sweep tracked across speeds (``strainbeam flutter
--json`` key ``modes``; docs/theory/linearization.md).

The eigenvalues of consecutive speeds are matched by nearest eigenvalue
with a continuation: each track's next value is predicted by linear
extrapolation in speed of its last two (a constant for a track of one point), and
the new roots are assigned to the predictions by the minimum-cost
assignment (Hungarian method, ``scipy.optimize.linear_sum_assignment``)
of the relative distance ``|s - s_pred| / max(|s_pred|, s_min)``.  Roots
farther than ``MAX_JUMP`` from every prediction start new tracks; tracks
left without a root end.  Only roots with Im s >= 0 are tracked (the
conjugates carry the same information); a complex pair that splits into
two real roots (divergence) continues in one of them and the other starts
a new track.  On a sweep fine enough that a root moves by much less than
its distance to its neighbours between two speeds the tracks do not swap.

Round-off-neutral roots: a root is *neutral* at a speed when ``|Re s| <=
NEUTRAL_TRACK * max(|s|, s_min)`` with ``s_min = SCALE_MIN * max |s|`` of
that speed: undamped stiff modes (``sigma/|s|`` at +-1e-12 from
round-off, the same threshold NEUTRAL as the flutter search) and the
roots at the origin (rigid-body-like or inflow roots whose real part is
round-off of the matrix norm).  A track is ``neutral`` when it is neutral
at every speed: its sign changes are round-off, not flutter.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: relative |Re s| / |s| at or below which a root is neutral to round-off
#: (the flutter search's NEUTRAL, beam/flutter.py)
NEUTRAL_TRACK = 1e-8
#: roots of |s| below SCALE_MIN * max|s| count as at the origin: their
#: neutrality is measured against s_min = SCALE_MIN * max|s|
SCALE_MIN = 1e-6
#: largest relative jump between a prediction and its matched root
MAX_JUMP = 0.5


@dataclass
class ModeTrack:
    """One tracked root: id, speeds [m/s], eigenvalues (complex) [1/s],
    neutral (True when round-off-neutral at every speed), crosses_at [m/s]
    (first speed where the damping ratio turns from positive to negative,
    linear interpolation between the last damped and the first growing
    speed of the sweep, speeds where the root is neutral skipped; None if
    none, and None for neutral tracks)."""

    id: int
    speeds: list = field(default_factory=list)
    eigenvalues: list = field(default_factory=list)
    neutral_at: list = field(default_factory=list)

    @property
    def neutral(self) -> bool:
        return bool(self.neutral_at) and all(self.neutral_at)

    @property
    def frequency_hz(self) -> np.ndarray:
        """|Im s| / 2 pi [Hz] per speed."""
        return np.abs(np.imag(self.eigenvalues)) / (2 * np.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        """-Re s / |s| [-] per speed (0 at s = 0)."""
        z = np.asarray(self.eigenvalues, complex)
        a = np.abs(z)
        return np.where(a > 0, -z.real / np.where(a > 0, a, 1.0), 0.0)

    @property
    def crosses_at(self):
        if self.neutral:
            return None
        # between the last damped and the first growing speed, skipping
        # speeds where the root is neutral (zeta = 0 to round-off)
        zeta = self.damping_ratio
        last = None
        for k, z in enumerate(zeta):
            if self.neutral_at[k]:
                continue
            if z > 0.0:
                last = k
            elif z < 0.0 and last is not None:
                V0, V1 = self.speeds[last], self.speeds[k]
                return float(V0 + (V1 - V0) * zeta[last] / (zeta[last] - z))
        return None

    def to_json(self) -> dict:
        return dict(id=self.id, speeds=[float(v) for v in self.speeds],
                    eigenvalues=[[float(z.real), float(z.imag)] for z in self.eigenvalues],
                    frequency_hz=[float(f) for f in self.frequency_hz],
                    damping_ratio=[float(d) for d in self.damping_ratio],
                    neutral=self.neutral, crosses_at=self.crosses_at)


def _neutral(z, s_min):
    return abs(z.real) <= NEUTRAL_TRACK * max(abs(z), s_min)


def track_modes(speeds, eigenvalues) -> list:
    """Tracks (list of :class:`ModeTrack`, by id) of the roots with Im s >=
    0 over ``speeds`` [m/s] (ascending) and their ``eigenvalues`` (one
    complex array per speed), as in the module docstring."""
    from scipy.optimize import linear_sum_assignment
    tracks, live = [], []
    for V, eig in zip(speeds, eigenvalues):
        eig = np.asarray(eig, complex)
        scale = float(np.abs(eig).max()) if eig.size else 1.0
        s_min = SCALE_MIN * max(scale, 1e-300)
        # a real root's imaginary part may be -0 or -1e-17 (round-off)
        tol = 1e-12 * max(scale, 1.0)
        z = eig[eig.imag >= -tol]
        z = z.real + 1j * np.abs(z.imag)
        assigned = np.full(z.size, -1)
        if live and z.size:
            pred = []
            for t in live:
                e, v = t.eigenvalues, t.speeds
                pred.append(e[-1] + (e[-1] - e[-2]) * (V - v[-1]) / (v[-1] - v[-2])
                            if len(e) > 1 else e[-1])
            pred = np.array(pred)
            cost = np.abs(z[None, :] - pred[:, None]) / np.maximum(np.abs(pred), s_min)[:, None]
            rows, cols = linear_sum_assignment(cost)
            for r, c in zip(rows, cols):
                if cost[r, c] <= MAX_JUMP:
                    assigned[c] = r
        nxt = []
        for c in range(z.size):
            if assigned[c] >= 0:
                t = live[assigned[c]]
            else:
                t = ModeTrack(len(tracks))
                tracks.append(t)
            t.speeds.append(float(V))
            t.eigenvalues.append(complex(z[c]))
            t.neutral_at.append(bool(_neutral(z[c], s_min)))
            nxt.append(t)
        live = nxt
    return tracks
