"""Running one case: a pure function of (campaign, case).

:func:`run_case` builds the case's model and loads from the overridden
documents (cases.py), runs the analysis with the public library API and
returns a record: the extremes of every monitored quantity with their
times, and (``outputs.series``) the sampled time series.  Failures
(a value the file readers reject, a solver failure, NaN) are caught and
returned as ``status: failed`` with the one-line error; they never stop a
campaign.

All the solver imports of the campaign package are here (``_library``),
so that a move of the solver's modules touches one function.
"""

from __future__ import annotations

import math
import os
import socket
import time

import numpy as np

from ..errors import ModelError, SolverError
from .cases import build_case
from .quantities import Probe

__all__ = ["run_case", "run_case_safe", "worker_name"]


def _library():
    """The solver entry points a case uses (public API only)."""
    from ..beam.flutter import flutter_sweep
    from ..beam.static import solve_static
    from ..beam.transient import Transient
    from ..aero.trim import trim
    return solve_static, Transient, flutter_sweep, trim


def worker_name() -> str:
    """'host:pid' of the process running a case (the results' ``worker``)."""
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


class _Extremes:
    """Running max / min of every column with the time of each (the first
    time an extreme is reached)."""

    def __init__(self, n):
        self.mx = np.full(n, -np.inf)
        self.mn = np.full(n, np.inf)
        self.tmx = np.full(n, np.nan)
        self.tmn = np.full(n, np.nan)

    def add(self, t, v):
        if not np.all(np.isfinite(v)):
            raise SolverError(f"a monitored quantity became NaN or Inf at t = {t:.6g} s")
        up = v > self.mx
        self.mx[up], self.tmx[up] = v[up], t
        dn = v < self.mn
        self.mn[dn], self.tmn[dn] = v[dn], t

    def record(self, names) -> dict:
        out = {}
        for i, n in enumerate(names):
            out[f"{n}.max"] = float(self.mx[i])
            out[f"{n}.min"] = float(self.mn[i])
            out[f"{n}.t_max"] = float(self.tmx[i])
            out[f"{n}.t_min"] = float(self.tmn[i])
        return out


def run_case(camp, case) -> dict:
    """Run one case; returns {values: {column: float}, series: {column:
    array} or None}.  Raises ModelError / SolverError on failure (see
    :func:`run_case_safe`)."""
    solve_static, Transient, flutter_sweep, trim = _library()
    model, loads = build_case(camp, case)
    an = camp.analysis
    ty = an["type"]
    if ty == "flutter":
        res = flutter_sweep(model, an["speeds"], loads=loads, refine=an["refine"])
        vals = {}
        for name, v in (("flutter.speed", res.flutter_speed),
                        ("flutter.frequency_hz", res.flutter_frequency_hz),
                        ("divergence.speed", res.divergence_speed)):
            x = math.nan if v is None else float(v)
            vals.update({f"{name}.max": x, f"{name}.min": x,
                         f"{name}.t_max": 0.0, f"{name}.t_min": 0.0})
        return {"values": vals, "series": None}
    probe = Probe(model, camp.stations, camp.gauges, camp.source)
    ext = _Extremes(len(probe.names))
    if ty == "trim":
        return _run_trim(trim, model, an, probe, ext, camp.series)
    if ty == "static":
        res = solve_static(model, loads, method=an["method"])
        v = probe.read(res.H, res.eps, res.outputs.root_force, res.outputs.root_moment)
        ext.add(0.0, v)
        series = ({"t": np.zeros(1), **{n: v[i:i + 1] for i, n in enumerate(probe.names)}}
                  if camp.series else None)
        return {"values": ext.record(probe.names), "series": series}
    # transient
    sim = Transient(model, loads=loads, rho_inf=an["rho_inf"])
    if an["start"] == "static":
        sim.solve_static()
    dt, T = an["dt"], an["duration"]
    n_steps = max(1, int(math.ceil(T / dt - 1e-9)))
    keep = camp.series
    every = camp.series_every
    ts, rows = [], []

    def sample(k):
        rd = sim.outputs()
        v = probe.read(sim.H, sim.eps, rd.root_force, rd.root_moment)
        ext.add(sim.t, v)
        if keep and (k % every == 0 or k == n_steps):
            ts.append(sim.t)
            rows.append(v)

    sample(0)
    for k in range(1, n_steps + 1):
        target = min(k * dt, T)
        sim.step(target - sim.t)
        sample(k)
    series = None
    if keep:
        A = np.array(rows).reshape(len(rows), len(probe.names))
        series = {"t": np.array(ts), **{n: A[:, i].copy() for i, n in enumerate(probe.names)}}
    return {"values": ext.record(probe.names), "series": series}


def _trim_kwargs(an) -> dict:
    """The keyword arguments of ``aero.trim.trim`` for a trim analysis."""
    return dict(climb_angle=an["climb_angle"], bank=an["bank"], controls=an["controls"],
                thrusters=an["thrusters"])


def _run_trim(trim, model, an, probe, ext, keep):
    """A trim case: the trim's unknowns as plain columns (``trim.pitch``,
    ``trim.alpha``, ``trim.sideslip`` [rad], ``trim.control.<name>`` [rad],
    ``trim.thrust.<name>`` [N], ``trim.residual``: the relative balance
    residual) and the kept quantities at the trimmed state as a static
    case's (max = min, t = 0)."""
    try:
        res = trim(model, an["speed"], **_trim_kwargs(an))
    except ValueError as exc:            # e.g. a model without gravity or aero
        raise SolverError(f"trim: {exc}") from None
    if not res.converged:
        raise SolverError(f"trim: not converged after {res.iterations} iterations "
                          f"(relative residual {res.residual['relative']:.3g})")
    rw = res.root_wrench
    roots = [m.name for m in model.members if m.parent is None]
    F = np.array([rw[m]["force"] for m in roots], float).reshape(-1, 3)
    M = np.array([rw[m]["moment"] for m in roots], float).reshape(-1, 3)
    v = probe.read(res.H, res.eps, F, M)
    ext.add(0.0, v)
    vals = {"trim.pitch": float(res.pitch), "trim.alpha": float(res.alpha),
            "trim.sideslip": float(res.sideslip)}
    vals.update({f"trim.control.{k}": float(x) for k, x in res.controls.items()})
    vals.update({f"trim.thrust.{k}": float(x) for k, x in res.thrust.items()})
    vals["trim.residual"] = float(res.residual["relative"])
    if not all(math.isfinite(x) for x in vals.values()):
        raise SolverError("trim: a trim unknown is NaN or Inf")
    vals.update(ext.record(probe.names))
    series = ({"t": np.zeros(1), **{n: v[i:i + 1] for i, n in enumerate(probe.names)}}
              if keep else None)
    return {"values": vals, "series": series}


def run_case_safe(camp, case) -> dict:
    """:func:`run_case` as a record that never raises for a bad case:
    {case, index, status ('ok' | 'failed'), error, wall_s, worker, values,
    series}.  The function a Dask worker runs."""
    t0 = time.perf_counter()
    rec = {"case": case.id, "index": case.index, "status": "ok", "error": "",
           "worker": worker_name(), "values": {}, "series": None}
    try:
        with np.errstate(all="ignore"):
            out = run_case(camp, case)
        rec["values"], rec["series"] = out["values"], out["series"]
    except (ModelError, SolverError) as exc:
        rec["status"] = "failed"
        rec["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    except Exception as exc:          # a solver bug or numerical breakdown: still one case
        rec["status"] = "failed"
        rec["error"] = f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())}"
    rec["wall_s"] = time.perf_counter() - t0
    return rec
