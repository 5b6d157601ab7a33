#!/usr/bin/env python3
"""Speed of the free-flying HALE aircraft: printed figures only (no pass/fail).

config/hale_aircraft_free.yaml (Patil, Hodges & Cesnik 2001 wing, tail,
fin, rigid fuselage; quasi-steady strips) trimmed in level flight at
25 m/s (strainbeam_ros/aero/trim.py), then flown at dt = 5 ms through a
world-fixed 1-cosine gust (1 m/s, 10 m) with the elevator held: the step
time (median and largest), the real-time factor and Newton residual
evaluations per step; against the same members with B's motion prescribed
(config/hale_aircraft.yaml: four surfaces, Peters inflow) at the same dt,
and the trim's and the flight-mode analysis' wall times.

Usage:
    python3 bench/bench_free_flight.py [--duration 2.0] [--dt 0.005] [--json]
"""

import argparse
import os

# one BLAS thread, as wing_node runs (see bench/bench.py)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))

from strainbeam_ros.aero.flight_modes import flight_modes  # noqa: E402
from strainbeam_ros.aero.gust import WorldOneMinusCosine  # noqa: E402
from strainbeam_ros.aero.trim import trim  # noqa: E402
from strainbeam_ros.beam.transient import Transient  # noqa: E402
from strainbeam_ros.formats.model_file import load_model  # noqa: E402

FREE = os.path.join(HERE, "..", "config", "hale_aircraft_free.yaml")
PRESCRIBED = os.path.join(HERE, "..", "config", "hale_aircraft.yaml")


def run(sim, dt, duration):
    times, its = [], []
    n = int(round(duration / dt))
    for _ in range(n):
        t0 = time.perf_counter()
        sim.step(dt)
        times.append(time.perf_counter() - t0)
        its.append(sim.stats.get("iterations", 0))
    med = statistics.median(times)
    return dict(steps=n, step_median_ms=1e3 * med, step_max_ms=1e3 * max(times),
                real_time_factor=dt / med, iterations_per_step=statistics.mean(its))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--dt", type=float, default=0.005)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    out = {}
    m = load_model(FREE)
    t0 = time.perf_counter()
    tr = trim(m, 25.0, controls=["elevator"])
    out["trim_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    fm = flight_modes(m, tr)
    out["flight_modes_s"] = time.perf_counter() - t0
    out["flight_modes"] = {x["name"]: x["eigenvalue"] for x in fm.flight_modes}
    sim = Transient(m)
    tr.apply(sim)
    sim.set_inputs(gust=WorldOneMinusCosine(10.0, 1.0, origin=(5.0, 0.0, 0.0)))
    sim.step(a.dt)                       # compile and first factorization
    out["free_flight"] = run(sim, a.dt, a.duration)
    pm = load_model(PRESCRIBED)
    ps = Transient(pm)
    ps.solve_static()
    ps.set_inputs(gust=WorldOneMinusCosine(10.0, 1.0, origin=(5.0, 0.0, 0.0)))
    ps.step(a.dt)
    out["prescribed"] = run(ps, a.dt, a.duration)
    out["dt"] = a.dt
    out["threads"] = os.environ.get("OPENBLAS_NUM_THREADS")
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(f"trim: {out['trim_s']:.2f} s; flight modes: {out['flight_modes_s']:.2f} s")
    for k, v in out["flight_modes"].items():
        print(f"  {k:14s} {v[0]: .5f} {v[1]:+.5f}i  1/s")
    for k in ("free_flight", "prescribed"):
        r = out[k]
        print(f"{k:12s} dt {a.dt * 1e3:g} ms: step median {r['step_median_ms']:.2f} ms, "
              f"max {r['step_max_ms']:.2f} ms, real-time factor {r['real_time_factor']:.2f}, "
              f"{r['iterations_per_step']:.2f} residual evaluations/step ({r['steps']} steps)")


if __name__ == "__main__":
    main()
