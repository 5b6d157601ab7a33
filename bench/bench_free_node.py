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

Every output is consumed (``WingSim.wants`` true for every kind: root
wrench and IMU readings, lift markers, the on-demand inertia and added
mass), as a node with everything subscribed computes them.  Printed: the
tick's wall-clock median, 99th percentile and largest, the ticks over the
period (overruns) and the CPU median.

With ``--ros`` each case also runs as a ``wing_node`` process for the same
number of ticks and its end-of-run summary (tick and step time median, p99,
overruns) is printed.  ``--reference DIR`` (a checkout of an earlier
revision) runs the core cases with DIR's package in a second process, then
this tree's, and prints both.  Usage:

    python3 bench/bench_free_node.py [--ticks 200] [--dt 0.005] [--ros]
                                     [--reference DIR] [--only free]
"""

import argparse
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, ".."))
# the package under test: this tree's, or --root's (a --reference run)
ROOT = (sys.argv[sys.argv.index("--root") + 1] if "--root" in sys.argv else REPO)
sys.path.insert(0, ROOT)


def core_ticks(params, ticks):
    import numpy as np
    from strainbeam_ros.node.params import defaults
    from strainbeam_ros.node.sim import WingSim
    p = defaults()
    p.update(params)
    t0 = time.perf_counter()
    sim = WingSim.from_params(p)
    sim.wants = lambda kind: True            # everything consumed
    setup = time.perf_counter() - t0
    times, cpu = [], []
    for _ in range(ticks):
        t, c = time.perf_counter(), time.thread_time()
        sim.tick()
        cpu.append(time.thread_time() - c)
        times.append(time.perf_counter() - t)
    skip = min(10, ticks // 10)                      # past the first (caches, factorization)
    times, cpu = np.array(times[skip:]), np.array(cpu[skip:])
    period = 1.0 / p["rate_hz"]
    return dict(setup_s=setup, median_ms=1e3 * float(np.median(times)),
                p99_ms=1e3 * float(np.quantile(times, 0.99)), max_ms=1e3 * float(times.max()),
                cpu_median_ms=1e3 * float(np.median(cpu)),
                cpu_p99_ms=1e3 * float(np.quantile(cpu, 0.99)),
                overruns=int((times > period).sum()), ticks=int(times.size),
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


def _cases(a):
    return [("prescribed", dict(model_file=a.wing, dt=a.dt, rate_hz=a.rate, start_static=True)),
            ("free", dict(model_file=a.aircraft, dt=a.dt, rate_hz=a.rate, flight_mode="free",
                          start_trimmed=not a.no_trim))]


def _line(name, params, r):
    return (f"  {name:10s} {os.path.basename(params['model_file'])}: tick median "
            f"{r['median_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms, max {r['max_ms']:.2f} ms, "
            f"overruns {r['overruns']}/{r['ticks']}, CPU median {r['cpu_median_ms']:.2f} ms "
            f"(p99 {r['cpu_p99_ms']:.2f}), {100 * r['budget_used']:.0f} % of the period, "
            f"{r['substeps']} substeps, start-up {r['setup_s']:.2f} s, simulated "
            f"{r['sim_t']:.2f} s" + (f"; solver error: {r['error']}" if r["error"] else ""))


def main():
    import json
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=200)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--dt", type=float, default=0.005)
    ap.add_argument("--wing", default=os.path.join(REPO, "config", "hale_wing_flight.yaml"))
    ap.add_argument("--aircraft", default=os.path.join(REPO, "config", "hale_aircraft_free.yaml"))
    ap.add_argument("--no-trim", action="store_true")
    ap.add_argument("--ros", action="store_true", help="also run each case as a wing_node process")
    ap.add_argument("--reference", help="checkout of the revision to compare with")
    ap.add_argument("--only", choices=("prescribed", "free"), help="one case only")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--root", help=argparse.SUPPRESS)
    a = ap.parse_args()
    cases = [c for c in _cases(a) if a.only in (None, c[0])]
    if a.json:
        print(json.dumps({name: core_ticks(params, a.ticks) for name, params in cases}))
        return
    print(f"node core tick at {a.rate:g} Hz, dt {a.dt:g} s ({a.ticks} ticks; budget "
          f"{1e3 / a.rate:.1f} ms)")
    if a.reference:
        import subprocess
        base = [sys.executable, os.path.abspath(__file__), "--json", "--ticks", str(a.ticks),
                "--rate", str(a.rate), "--dt", str(a.dt), "--wing", a.wing,
                "--aircraft", a.aircraft] + (["--no-trim"] if a.no_trim else []) + (
                ["--only", a.only] if a.only else [])
        for label, root in (("reference " + a.reference, os.path.abspath(a.reference)),
                            ("this tree", REPO)):
            res = subprocess.run(base + ["--root", root], capture_output=True, text=True,
                                 check=True)
            out = json.loads(res.stdout.strip().splitlines()[-1])
            print(f" {label}:")
            for name, params in cases:
                print(_line(name, params, out[name]))
        return
    for name, params in cases:
        if not os.path.exists(params["model_file"]):
            print(f"  {name:10s} skipped: {params['model_file']} not found")
            continue
        r = core_ticks(params, a.ticks)
        print(_line(name, params, r))
        if a.ros:
            print(f"  {'':10s} as a ROS process: {ros_run(params, a.ticks, a.rate)}")


if __name__ == "__main__":
    main()
