"""Gusts and turbulence frozen in the air (docs/theory/gusts.md), and flap
deflection schedules, as given in a load file.

A gust is a velocity field ``v_gust = w_g(t - delay_i) n_g`` [m/s] along a
body-frame direction ``n_g`` (unit), convected with the air: its front
passes the reference point ``p_0`` at the time ``start`` and reaches strip i
at ``t_i = start + (p_i - p_0) . e_inf / |V_inf|`` (``e_inf`` the
freestream direction, downstream), with the strips' current positions.

* :class:`OneMinusCosine`: ``w_g = (w0/2) [1 - cos(2 pi V (t - t_i)/L_g)]``
  for ``0 <= V (t - t_i) <= L_g`` (``L_g`` the full gust length [m],
  ``w0`` the amplitude [m/s]), with its analytic rate for apparent mass.
* :class:`Turbulence`: Dryden or von Karman vertical turbulence (intensity
  ``sigma`` [m/s], scale ``length_scale`` [m]) by filtering seeded unit
  white noise (``np.random.default_rng(seed)``) through
  ``H(s) = sigma sqrt(T) (1 + sqrt(3) T s) / (1 + T s)^2`` (Dryden, exact
  PSD, T = L/V) or the common third-order von Karman fit
  ``sigma sqrt(T) (1 + 2.7478 T s + 0.3398 T^2 s^2) / (1 + 2.9958 T s +
  1.9754 T^2 s^2 + 0.1539 T^3 s^3)``; the record is generated once on
  ``[0, duration]`` at step ``dt`` (exact discretization of the filter for
  piecewise-constant noise samples ``N(0,1)/sqrt(dt)``) and interpolated
  at each strip's delayed time; its rate is not modelled (zero: the
  Dryden output's derivative contains the white noise itself).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


class _Convected:
    def __init__(self, direction, reference, start):
        self.n = _unit(direction)
        self.p0 = np.asarray(reference, float)
        self.start = float(start)

    def delays(self, p, V_inf):
        """Arrival time of the front at positions p (n, 3) [s]."""
        V = float(np.linalg.norm(V_inf))
        e = np.asarray(V_inf, float) / V
        return self.start + (np.asarray(p, float) - self.p0) @ e / V, V


class OneMinusCosine(_Convected):
    """Discrete 1-cosine gust: length L_g [m] (full), amplitude w0 [m/s]."""

    def in_world(self, p_B, R, v_air, t_now):
        """The same gust frozen in the air (:class:`WorldOneMinusCosine`)
        for an aircraft whose B origin is at air-frame position ``p_B`` (3,)
        [m] at time ``t_now`` [s], attitude R (B -> world) and velocity
        relative to the air ``v_air`` (3,) [m/s, world]: its front meets
        the reference point at ``start`` if the aircraft flies straight on
        (docs/theory/flight-dynamics.md Sec. 4)."""
        V = float(np.linalg.norm(v_air))
        e = np.asarray(v_air, float) / V
        origin = (np.asarray(p_B, float) + R @ self.p0
                  + np.asarray(v_air, float) * (self.start - t_now))
        return WorldOneMinusCosine(self.length, self.amplitude, origin, e, R @ self.n)

    def __init__(self, length, amplitude, start=0.0, direction=(0, 0, 1),
                 reference=(0, 0, 0)):
        super().__init__(direction, reference, start)
        self.length = float(length)
        self.amplitude = float(amplitude)

    def __call__(self, t, p, V_inf):
        """(v_gust, vdot_gust) (n, 3) at time t [s] for strips at p (n, 3)."""
        ti, V = self.delays(p, V_inf)
        x = V * (t - ti)
        inside = (x >= 0.0) & (x <= self.length)
        ph = 2 * np.pi * x / self.length
        w = np.where(inside, 0.5 * self.amplitude * (1 - np.cos(ph)), 0.0)
        wd = np.where(inside, 0.5 * self.amplitude * np.sin(ph) * 2 * np.pi * V
                      / self.length, 0.0)
        return w[:, None] * self.n, wd[:, None] * self.n


def turbulence_filter(kind, sigma, T):
    """(A, B, C) of the turbulence shaping filter, controllable canonical
    form: ``x' = A x + B n``, ``w = C x`` [m/s] for white noise n of unit
    intensity; ``kind`` 'dryden' or 'von_karman' (rational approximation),
    ``sigma`` the gust intensity [m/s], ``T = L / V`` [s] (length scale
    over airspeed).  Its stationary output variance is sigma^2 (Dryden;
    the von Karman approximation within 5 %), docs/theory/gusts.md Sec. 3."""
    if kind == "dryden":
        num = sigma * math.sqrt(T) * np.array([0.0, math.sqrt(3) * T, 1.0])
        den = np.array([T * T, 2 * T, 1.0])
    elif kind == "von_karman":
        num = sigma * math.sqrt(T) * np.array([0.0, 0.3398 * T * T, 2.7478 * T, 1.0])
        den = np.array([0.1539 * T ** 3, 1.9754 * T * T, 2.9958 * T, 1.0])
    else:
        raise ValueError(kind)
    num, den = num / den[0], den / den[0]
    n = len(den) - 1
    A = np.zeros((n, n))
    A[0] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros(n)
    B[0] = 1.0
    C = num[1:]
    return A, B, C


class Turbulence(_Convected):
    """Continuous turbulence record (see the module): kind 'dryden' |
    'von_karman', sigma [m/s], length_scale [m], seed, airspeed [m/s] (for
    T = L/V), duration and dt [s] of the record."""

    def __init__(self, kind, sigma, length_scale, seed, airspeed, duration, dt=0.01,
                 start=0.0, direction=(0, 0, 1), reference=(0, 0, 0)):
        super().__init__(direction, reference, start)
        self.kind = kind
        self.sigma, self.length_scale, self.seed = float(sigma), float(length_scale), int(seed)
        self.airspeed, self.duration, self.dt = float(airspeed), float(duration), float(dt)
        self.t, self.w = self._record(self.airspeed)

    def _record(self, airspeed):
        """(t, w) of the seeded record for T = L / airspeed (module docstring)."""
        from scipy.linalg import expm
        dt = self.dt
        T = self.length_scale / float(airspeed)
        A, B, C = turbulence_filter(self.kind, self.sigma, T)
        n = A.shape[0]
        Z = np.zeros((n + 1, n + 1))
        Z[:n, :n] = A * dt
        Z[:n, n] = B * dt
        E = expm(Z)
        Ad, Bd = E[:n, :n], E[:n, n]
        steps = int(math.ceil(self.duration / dt)) + 1
        noise = np.random.default_rng(self.seed).standard_normal(steps) / math.sqrt(dt)
        x = np.zeros(n)
        w = np.empty(steps)
        for k in range(steps):
            w[k] = C @ x
            x = Ad @ x + Bd * noise[k]
        return np.arange(steps) * dt, w

    def __call__(self, t, p, V_inf):
        ti, _ = self.delays(p, V_inf)
        w = np.interp(t - ti, self.t, self.w, left=0.0, right=0.0)
        return w[:, None] * self.n, np.zeros((len(w), 3))

    def in_world(self, p_B, R, v_air, t_now):
        """The same record frozen in the air, fixed in the world
        (:class:`WorldTurbulence`; Taylor's frozen turbulence, x = V t,
        docs/theory/gusts.md Sec. 4) for an aircraft whose B origin is at
        air-frame position ``p_B`` (3,) [m] at ``t_now`` [s], attitude R
        (B -> world) and air-relative velocity ``v_air`` (3,) [m/s,
        world]: on the straight path the reference point meets the record's
        sample of time tau at ``start + tau``, as in prescribed motion.  The
        record is the one of the airspeed |v_air| (regenerated with the same
        seed when it differs from the file's freestream, so that its spatial
        scale stays ``length_scale``)."""
        V = float(np.linalg.norm(v_air))
        if not V > 0:
            raise ValueError("turbulence frozen in the world needs a nonzero airspeed")
        e = np.asarray(v_air, float) / V
        origin = (np.asarray(p_B, float) + R @ self.p0
                  + np.asarray(v_air, float) * (self.start - t_now))
        # the record of this airspeed (T = L / V: same seed, same spatial scale L)
        t, w = ((self.t, self.w) if abs(V - self.airspeed) <= 1e-12 * V
                else self._record(V))
        return WorldTurbulence(t * V, w, origin, e, R @ self.n)


class WorldOneMinusCosine:
    """A 1-cosine gust frozen in the air, fixed in the world frame
    (docs/theory/flight-dynamics.md Sec. 4): the slab ``0 <= s <= length``
    of ``s = (p - origin) . axis`` [m] (p in the air frame, the world frame
    moved with the steady wind; ``axis`` unit) carries the velocity
    ``(amplitude / 2) [1 - cos(2 pi s / length)] direction`` [m/s, world].
    The aircraft's own motion convects it past the strips: a wing meets it
    before the tail behind it.  ``frame = "world"`` tells the stepper
    (beam/step_inputs.py) to call it with world positions."""

    frame = "world"

    def __init__(self, length, amplitude, origin=(0.0, 0.0, 0.0), axis=(1.0, 0.0, 0.0),
                 direction=(0.0, 0.0, 1.0)):
        self.length = float(length)
        if not self.length > 0:
            raise ValueError(f"gust length must be > 0 [m], got {length!r}")
        self.amplitude = float(amplitude)
        self.origin = np.asarray(origin, float)
        self.axis = _unit(axis)
        self.n = _unit(direction)

    def __call__(self, t, p, u=None):
        """(v_gust, vdot_gust) (n, 3) [m/s, m/s^2, world] at air-frame
        points p (n, 3) [m] moving at u (n, 3) [m/s] relative to the air
        (the rate a point feels, d/dt v(p(t)) = v'(s) u . axis; zero
        without u)."""
        s = (np.asarray(p, float) - self.origin) @ self.axis
        inside = (s >= 0.0) & (s <= self.length)
        ph = 2.0 * np.pi * s / self.length
        w = np.where(inside, 0.5 * self.amplitude * (1.0 - np.cos(ph)), 0.0)
        if u is None:
            wd = np.zeros_like(w)
        else:
            ds = np.asarray(u, float) @ self.axis
            wd = np.where(inside, 0.5 * self.amplitude * np.sin(ph) * 2.0 * np.pi
                          / self.length * ds, 0.0)
        return w[:, None] * self.n, wd[:, None] * self.n


class WorldTurbulence:
    """A turbulence record frozen in the air, fixed in the world frame
    (docs/theory/gusts.md Sec. 4): the spatial series ``w(s)`` sampled at
    ``x`` [m] (the record's times times the airspeed, x = V t) along
    ``s = (p - origin) . axis`` [m] (p in the air frame; ``axis`` unit,
    along the flight direction) carries the velocity ``w(s) direction``
    [m/s, world]; zero outside the record.  Its rate is not modelled (zero,
    as the convected record's: module docstring).  ``frame = "world"``
    (beam/step_inputs.py)."""

    frame = "world"

    def __init__(self, x, w, origin, axis, direction):
        self.x = np.asarray(x, float)
        self.w = np.asarray(w, float)
        self.origin = np.asarray(origin, float)
        self.axis = _unit(axis)
        self.n = _unit(direction)

    def __call__(self, t, p, u=None):
        """(v_gust, vdot_gust) (n, 3) [m/s, m/s^2, world] at air-frame
        points p (n, 3) [m] (u unused: the rate is zero)."""
        s = (np.asarray(p, float) - self.origin) @ self.axis
        w = np.interp(s, self.x, self.w, left=0.0, right=0.0)
        return w[:, None] * self.n, np.zeros((len(w), 3))


@dataclass
class FlapInput:
    """Deflection [rad] of the flap ``name`` scaled by ``signal``."""

    name: str
    deflection: float
    signal: object


def flap_deflections(loads, names, t) -> np.ndarray:
    """(n_flaps,) deflections [rad] at time t of the flaps ``names`` from a
    LoadSet's ``flaps`` (summed when a flap is listed more than once)."""
    d = np.zeros(len(names))
    for fl in getattr(loads, "flaps", None) or ():
        d[names.index(fl.name)] += fl.deflection * fl.signal(t)
    return d


def gust_field(loads, V_inf):
    """A callable (t, p) -> (v_gust, vdot_gust) summing the LoadSet's gusts,
    or None when it has none."""
    gusts = list(getattr(loads, "gusts", None) or ())
    if not gusts:
        return None

    def field(t, p):
        v = np.zeros((len(p), 3))
        vd = np.zeros((len(p), 3))
        for g in gusts:
            a, b = g(t, p, V_inf)
            v += a
            vd += b
        return v, vd

    return field


def world_gust_field(loads, p_B, R, v_air, t_now):
    """The LoadSet's gusts frozen in the air, one field with ``frame =
    "world"`` ``(t, p_air, u) -> (v, v')`` (world), or None without gusts
    (free flight; arguments as :meth:`OneMinusCosine.in_world`)."""
    gusts = list(getattr(loads, "gusts", None) or ())
    if not gusts:
        return None
    world = []
    for g in gusts:
        conv = getattr(g, "in_world", None)
        if conv is None:
            raise ValueError(f"a {type(g).__name__} gust has no world-fixed form in free "
                             f"flight (use a 1-cosine gust, turbulence or a gust input)")
        world.append(conv(p_B, R, v_air, t_now))

    class _Sum:
        frame = "world"

        def __call__(self, t, p, u=None):
            v = np.zeros((len(p), 3))
            vd = np.zeros((len(p), 3))
            for g in world:
                a, b = g(t, p, u)
                v += a
                vd += b
            return v, vd

    return _Sum()
