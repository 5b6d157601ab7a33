"""Flutter of the free flexible aircraft (issue 17; docs/theory/flight-dynamics.md
Sec. 7): the speed sweep with the rigid-body states.

At every speed the aircraft is trimmed (aero/trim.py, wings level, the
given controls and thrusters) and linearized with its rigid-body states
(aero/flight_modes.py: strains, rates, B's velocities, attitude, Peters
inflow); the eigenvalues of ``E^-1 A`` are the roots.  The classic flight
modes (phugoid, Dutch roll, roll, spiral, heading, named by their
eigenvectors) are reported per speed but kept out of the flutter search:
their instability (the flexible HALE aircraft's phugoid) is a
flight-dynamic one.  Every other root counts, the short period and the
unnamed rigid-elastic modes included (body-freedom flutter couples them
with the wing's bending).  Flutter is then found as in beam/flutter.py:
the first speed interval where the largest damping measure sigma/|s| of
the oscillatory roots turns positive, refined by Brent's method on the
crossing root (re-trimmed and re-linearized at each trial speed), and
divergence the same for the real roots; the roots are tracked over the
speeds with beam/flutter_tracking.py ``track_modes`` (all roots)."""

from __future__ import annotations

import numpy as np

from ..beam.flutter import NEUTRAL, FlutterResult
from ..errors import SolverError

#: the flight modes left out of the flutter search (module docstring)
FLIGHT = ("phugoid", "dutch_roll", "roll", "spiral", "heading")
#: a root is oscillatory when |Im s| > OSC_TOL |s| (per root: the free
#: model's stiff axial roots reach 1e5-1e6 1/s, so beam/flutter.py's
#: REAL_TOL max|s| would call the 0.2 rad/s phugoid real)
OSC_TOL = 1e-6


def _growth(eig):
    """(largest sigma/|s| of the oscillatory roots minus NEUTRAL, its |Im s|
    [rad/s], largest real part [1/s] of the real roots): beam/flutter.py's
    measures with the per-root OSC_TOL."""
    eig = np.asarray(eig, complex)
    osc = np.abs(eig.imag) > OSC_TOL * np.abs(eig)
    go, wo, gr = -np.inf, 0.0, -np.inf
    if osc.any():
        rel = np.where(osc, eig.real / np.maximum(np.abs(eig), 1e-300), -np.inf)
        k = int(np.argmax(rel))
        go, wo = float(rel[k]) - NEUTRAL, float(abs(eig.imag[k]))
    if (~osc).any():
        gr = float(np.max(np.where(~osc, eig.real, -np.inf)))
    return go, wo, gr


def _cross(at, V0, V1, g0, g1, w0, w1, which, refine):
    """beam/flutter.py's crossing: the linear estimate, refined by Brent's
    method on the crossing root (the one unstable at V1, followed as the
    nearest root at each trial speed); which 0 oscillatory, 2 real."""
    from scipy.optimize import brentq
    Vl = V0 + (V1 - V0) * (-g0) / (g1 - g0)
    wl = w0 + (w1 - w0) * (Vl - V0) / (V1 - V0)
    if not refine:
        return float(Vl), float(wl)
    e1 = at(V1)[1]
    osc = np.abs(e1.imag) > OSC_TOL * np.abs(e1)
    pick = (np.where(osc, e1.real / np.maximum(np.abs(e1), 1e-300), -np.inf) if which == 0
            else np.where(~osc, e1.real, -np.inf))
    z1 = e1[int(np.argmax(pick))]
    z1 = complex(z1.real, abs(z1.imag))

    def root(V):
        e = at(V)[1]
        e = e[e.imag >= 0]
        return e[int(np.argmin(np.abs(e - z1)))]

    def fn(V):
        z = root(V)
        return z.real / abs(z) if which == 0 else z.real

    try:
        Vc = brentq(fn, V0, V1, xtol=1e-5 * V1)
    except (ValueError, SolverError):
        return float(Vl), float(wl)
    return float(Vc), float(abs(root(Vc).imag))


def aeroelastic_roots(fm, flight=FLIGHT) -> np.ndarray:
    """The eigenvalues of a :class:`~strainbeam_ros.aero.flight_modes.FlightModes`
    without the classic flight modes (both members of each pair) and the
    roots at the origin (|s| below flight_modes.ZERO_ROOT); ``flight``
    the names left out."""
    from .flight_modes import ZERO_ROOT
    eig = np.asarray(fm.eigenvalues, complex)
    keep = np.abs(eig) >= ZERO_ROOT
    for m in fm.flight_modes:
        if m.get("name") not in flight:
            continue
        lam = complex(*m["eigenvalue"])
        for z in (lam, lam.conjugate()):
            d = np.abs(eig - z) + np.where(keep, 0.0, np.inf)
            k = int(np.argmin(d))
            if d[k] <= 1e-9 * max(abs(z), 1.0):
                keep[k] = False
    return eig[keep]


def free_flutter_sweep(model, speeds, controls=(), thrusters=None, refine=True,
                       flight=FLIGHT):
    """(FlutterResult, per-speed list of dicts {speed, flight_modes, trim
    (pitch, alpha [rad], controls, thrust)}) of the free ``model`` (with
    ``free_flight`` and ``aero``) over ``speeds`` [m/s] (ascending):
    module docstring.  The FlutterResult's sweep holds every speed's
    eigenvalues (all roots) and its growth measures (the aeroelastic
    roots').  A speed whose trim does not converge ends the sweep there
    (each trim starts from the previous speed's).  ``flight``: the flight
    modes left out of the search (``()``: every root counts, a flight
    mode's instability too)."""
    from .flight_modes import flight_modes
    from .trim import trim
    if getattr(model, "free_flight", None) is None:
        raise ValueError("the free flutter sweep needs a model with a 'free_flight' block")
    speeds = np.asarray(speeds, float)
    res = FlutterResult()
    res.trim_failed_at = None                 # (speed [m/s], reason) where the sweep ended
    extra = []

    last = [None]                             # continuation: the previous speed's trim

    def at(V):
        tr = trim(model, float(V), controls=tuple(controls), thrusters=thrusters,
                  start=last[0])
        if not tr.converged:
            raise SolverError(f"trim at {float(V):g} m/s did not converge")
        fm = flight_modes(model, tr)
        return (tr, fm), aeroelastic_roots(fm, flight)

    prev = None
    for V in speeds:
        try:
            (tr, fm), roots = at(V)
        except SolverError as exc:             # no trim: the sweep ends here
            res.trim_failed_at = (float(V), str(exc))
            break
        last[0] = tr
        go, wo, gr = _growth(roots)
        res.sweep.append(dict(speed=float(V), eigenvalues=np.asarray(fm.eigenvalues),
                              growth_oscillatory=go, growth_real=gr, frequency=wo))
        extra.append(dict(speed=float(V), flight_modes=[dict(m) for m in fm.flight_modes],
                          trim=dict(pitch=float(tr.pitch), alpha=float(tr.alpha),
                                    controls={k: float(v) for k, v in tr.controls.items()},
                                    thrust={k: float(v) for k, v in tr.thrust.items()})))
        if prev is not None:
            V0, go0, wo0, gr0 = prev
            if res.flutter_speed is None and go0 < 0.0 <= go:
                Vf, wf = _cross(at, V0, V, go0, go, wo0, wo, 0, refine)
                res.flutter_speed, res.flutter_frequency_hz = Vf, wf / (2 * np.pi)
            if res.divergence_speed is None and gr0 < 0.0 <= gr:
                Vd, _ = _cross(at, V0, V, gr0, gr, 0.0, 0.0, 2, refine)
                res.divergence_speed = Vd
        prev = (float(V), go, wo, gr)
    return res, extra


def to_json(res, extra) -> dict:
    """The flutter JSON of beam/flutter.py (flutter_speed, flutter_frequency_hz,
    divergence_speed, sweep, modes) with ``flight_modes`` and ``trim`` in
    each sweep entry, and ``trim_failed_at`` ({speed, reason} where the
    sweep ended for want of a trim, or null)."""
    d = res.to_json()
    for p, e in zip(d["sweep"], extra):
        p["flight_modes"] = e["flight_modes"]
        p["trim"] = e["trim"]
    d["about"] = "trim"
    failed = getattr(res, "trim_failed_at", None)
    d["trim_failed_at"] = None if failed is None else {"speed": failed[0], "reason": failed[1]}
    return d
