#!/usr/bin/env python3
"""Speed of the free-flying HALE aircraft: printed figures only (no pass/fail).

config/hale_aircraft_free.yaml (Patil, Hodges & Cesnik 2001 wing, tail,
fin, rigid fuselage; Peters inflow on every surface) trimmed in level flight at
25 m/s (strainbeam_ros/aero/trim.py), then flown at dt = 5 ms through a
world-fixed 1-cosine gust (1 m/s, 10 m) with the elevator held: the step
time (median and largest), the real-time factor and Newton residual
evaluations per step; against the same members with B's motion prescribed
(config/hale_aircraft.yaml: four surfaces, Peters inflow) at the same dt,
and the trim's and the flight-mode analysis' wall times.  Step times are
wall clock (median, 99th percentile, largest) and the thread's CPU time
(median: less sensitive to other processes on a shared machine).

``--reference DIR`` (a checkout of an earlier revision, e.g. ``git worktree
add /tmp/base <commit>``) runs the same measurement with DIR's package in a
second process, then this tree's, and prints both (the comparison in the
same run that docs/performance.md asks for).

Usage:
    python3 bench/bench_free_flight.py [--duration 2.0] [--dt 0.005] [--json]
                                       [--reference DIR] [--no-extras]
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
# the package under test: this tree's, or --root's (a --reference run)
_ROOT = (sys.argv[sys.argv.index("--root") + 1] if "--root" in sys.argv
         else os.path.join(HERE, ".."))
sys.path.insert(0, _ROOT)

from strainbeam_ros.aero.flight_modes import flight_modes  # noqa: E402
from strainbeam_ros.aero.gust import WorldOneMinusCosine  # noqa: E402
from strainbeam_ros.aero.trim import trim  # noqa: E402
from strainbeam_ros.beam.transient import Transient  # noqa: E402
from strainbeam_ros.formats.model_file import load_model  # noqa: E402

FREE = os.path.join(HERE, "..", "config", "hale_aircraft_free.yaml")
PRESCRIBED = os.path.join(HERE, "..", "config", "hale_aircraft.yaml")
KEYS = ("step_median_ms", "step_p99_ms", "step_max_ms", "cpu_median_ms", "cpu_p99_ms",
        "real_time_factor",
        "iterations_per_step", "factorizations_per_step")


def run(sim, dt, duration):
    times, cpu, its = [], [], []
    n = int(round(duration / dt))
    f0 = sim.stats.get("factorizations", 0)
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.thread_time()
        sim.step(dt)
        cpu.append(time.thread_time() - c0)
        times.append(time.perf_counter() - t0)
        its.append(sim.stats.get("iterations", 0))
    med = statistics.median(times)
    p99 = sorted(times)[min(n - 1, int(0.99 * n))]
    return dict(steps=n, step_median_ms=1e3 * med, step_p99_ms=1e3 * p99,
                step_max_ms=1e3 * max(times), cpu_median_ms=1e3 * statistics.median(cpu),
                cpu_p99_ms=1e3 * sorted(cpu)[min(n - 1, int(0.99 * n))],
                real_time_factor=dt / med, iterations_per_step=statistics.mean(its),
                factorizations_per_step=(sim.stats.get("factorizations", 0) - f0) / n)


def measure(a):
    """The figures of this process's package (module docstring)."""
    out = {}
    m = load_model(FREE)
    t0 = time.perf_counter()
    tr = trim(m, 25.0, controls=["elevator"])
    out["trim_s"] = time.perf_counter() - t0
    if not a.no_extras:
        t0 = time.perf_counter()
        fm = flight_modes(m, tr)
        out["flight_modes_s"] = time.perf_counter() - t0
        out["flight_modes"] = {x["name"]: x["eigenvalue"] for x in fm.flight_modes}
    sim = Transient(m)
    tr.apply(sim)
    sim.set_inputs(gust=WorldOneMinusCosine(10.0, 1.0, origin=(5.0, 0.0, 0.0)))
    sim.step(a.dt)                       # compile and first factorization
    out["free_flight"] = run(sim, a.dt, a.duration)
    if not a.no_extras:
        pm = load_model(PRESCRIBED)
        ps = Transient(pm)
        ps.solve_static()
        ps.set_inputs(gust=WorldOneMinusCosine(10.0, 1.0, origin=(5.0, 0.0, 0.0)))
        ps.step(a.dt)
        out["prescribed"] = run(ps, a.dt, a.duration)
    out["dt"] = a.dt
    out["threads"] = os.environ.get("OPENBLAS_NUM_THREADS")
    return out


def _subprocess(root, a):
    """measure() with the package of ``root`` in a new process (JSON)."""
    import subprocess
    args = [sys.executable, os.path.abspath(__file__), "--json", "--root", root,
            "--duration", str(a.duration), "--dt", str(a.dt)] + (["--no-extras"] if a.no_extras
                                                               else [])
    res = subprocess.run(args, capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--dt", type=float, default=0.005)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--reference", help="checkout of the revision to compare with")
    ap.add_argument("--no-extras", action="store_true",
                    help="free flight only (no flight modes, no prescribed case)")
    ap.add_argument("--root", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.reference:
        runs = [("reference " + a.reference, _subprocess(os.path.abspath(a.reference), a)),
                ("this tree", _subprocess(os.path.abspath(os.path.join(HERE, "..")), a))]
        if a.json:
            print(json.dumps(dict(runs), indent=2))
            return
        sys.path.insert(0, HERE)
        from _machine import machine
        mc = machine()
        print(f"machine: {mc['cpu']}, {mc['cores']} cores, {mc['blas']}, threads "
              f"{mc['threads']}, Python {mc['python']}, numpy {mc['numpy']}, numba "
              f"{mc['numba']}, load average {mc['load']}")
        print(f"free flight, dt {a.dt * 1e3:g} ms, {runs[0][1]['free_flight']['steps']} steps "
              f"(wall ms unless noted)")
        print(f"  {'':28s}" + "".join(f"{k:>12s}" for k in ("median", "p99", "max", "cpu median",
                                                             "cpu p99", "RTF", "evals/step",
                                                             "refresh/step")))
        for name, out in runs:
            r = out["free_flight"]
            print(f"  {name[:28]:28s}" + "".join(f"{r[k]:12.3f}" for k in KEYS))
        return
    out = measure(a)
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(f"trim: {out['trim_s']:.2f} s" + (f"; flight modes: {out['flight_modes_s']:.2f} s"
                                             if "flight_modes_s" in out else ""))
    for k, v in out.get("flight_modes", {}).items():
        print(f"  {k:14s} {v[0]: .5f} {v[1]:+.5f}i  1/s")
    for k in ("free_flight", "prescribed"):
        if k not in out:
            continue
        r = out[k]
        print(f"{k:12s} dt {a.dt * 1e3:g} ms: step median {r['step_median_ms']:.2f} ms, "
              f"p99 {r['step_p99_ms']:.2f} ms, max {r['step_max_ms']:.2f} ms, CPU median "
              f"{r['cpu_median_ms']:.2f} ms, real-time factor {r['real_time_factor']:.2f}, "
              f"{r['iterations_per_step']:.2f} residual evaluations/step, "
              f"{r['factorizations_per_step']:.3f} refreshes/step ({r['steps']} steps)")


if __name__ == "__main__":
    main()
