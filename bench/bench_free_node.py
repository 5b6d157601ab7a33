#!/usr/bin/env python3
"""The node's tick at 100 Hz in free flight against the prescribed-motion
wing: printed figures only (no pass/fail).

Two cases, each ``--ticks`` ticks of the node core (``WingSim.tick``: the
inputs, ceil(period/dt) solver steps, the outputs; no DDS) at ``rate_hz``
100, timed with the wall clock:

* ``prescribed``: ``--wing`` (default config/hale_wing_flight.yaml, the
  flying default wing with its air loads, B at rest), from its static
  aeroelastic equilibrium;
* ``free``: ``--aircraft`` (default config/hale_aircraft_free.yaml, the
  HALE aircraft of Patil, Hodges & Cesnik 2001 in free flight),
  ``flight_mode: free``, trimmed (``start_trimmed``) unless ``--no-trim``.

With ``--ros`` each case also runs as a ``wing_node`` process for the same
number of ticks and its end-of-run summary (tick and step time median, p99,
overruns) is printed.  Usage:

    python3 bench/bench_free_node.py [--ticks 200] [--dt 0.005] [--ros]
"""

import argparse
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, ".."))
sys.path.insert(0, REPO)


def core_ticks(params, ticks):
    import numpy as np
    from strainbeam_ros.node.params import defaults
    from strainbeam_ros.node.sim import WingSim
    p = defaults()
    p.update(params)
    t0 = time.perf_counter()
    sim = WingSim.from_params(p)
    setup = time.perf_counter() - t0
    times = []
    for _ in range(ticks):
        t = time.perf_counter()
        sim.tick()
        times.append(time.perf_counter() - t)
    times = np.array(times[min(10, ticks // 10):])     # past the first (caches, factorization)
    return dict(setup_s=setup, median_ms=1e3 * float(np.median(times)),
                p99_ms=1e3 * float(np.quantile(times, 0.99)), max_ms=1e3 * float(times.max()),
                budget_used=float(np.median(times)) * p["rate_hz"], sim_t=sim.t,
                error=sim.solver_error, substeps=sim.last_substeps)


def ros_run(params, ticks, rate):
    args = [sys.executable, "-m", "strainbeam_ros.node.wing_node", "--ros-args"]
    params = dict(params, stop_after=ticks / rate, rate_hz=rate)
    for k, v in params.items():
        args += ["-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}"]
    env = dict(os.environ, PYTHONPATH=REPO + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(90 + os.getpid() % 10))
    out = subprocess.run(args, capture_output=True, text=True, env=env, timeout=600)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("wing_node: ")]
    return lines[-1] if lines else f"(no summary; rc {out.returncode}: {out.stderr[-300:]})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=200)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--dt", type=float, default=0.005)
    ap.add_argument("--wing", default=os.path.join(REPO, "config", "hale_wing_flight.yaml"))
    ap.add_argument("--aircraft", default=os.path.join(REPO, "config", "hale_aircraft_free.yaml"))
    ap.add_argument("--no-trim", action="store_true")
    ap.add_argument("--ros", action="store_true", help="also run each case as a wing_node process")
    a = ap.parse_args()
    cases = [("prescribed", dict(model_file=a.wing, dt=a.dt, rate_hz=a.rate, start_static=True)),
             ("free", dict(model_file=a.aircraft, dt=a.dt, rate_hz=a.rate, flight_mode="free",
                           start_trimmed=not a.no_trim))]
    print(f"node core tick at {a.rate:g} Hz, dt {a.dt:g} s ({a.ticks} ticks; budget "
          f"{1e3 / a.rate:.1f} ms)")
    for name, params in cases:
        if not os.path.exists(params["model_file"]):
            print(f"  {name:10s} skipped: {params['model_file']} not found")
            continue
        r = core_ticks(params, a.ticks)
        print(f"  {name:10s} {os.path.basename(params['model_file'])}: start-up "
              f"{r['setup_s']:.2f} s; tick median {r['median_ms']:.2f} ms, p99 "
              f"{r['p99_ms']:.2f} ms, max {r['max_ms']:.2f} ms ({100 * r['budget_used']:.0f} % "
              f"of the period), {r['substeps']} substeps, simulated {r['sim_t']:.2f} s"
              + (f"; solver error: {r['error']}" if r["error"] else ""))
        if a.ros:
            print(f"  {'':10s} as a ROS process: {ros_run(params, a.ticks, a.rate)}")


if __name__ == "__main__":
    main()
