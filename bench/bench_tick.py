#!/usr/bin/env python3
"""Cost of one wing_node tick in the simulation core (no ROS): printed
figures only (no pass/fail).

Drives :class:`strainbeam_ros.node.sim.WingSim` tick by tick in this
process (a fake clock for its timeouts, the wall clock for the timing) and
reports the mean and largest wall time per tick [ms] (solver substeps, the
root wrench and IMU readings, outputs) for:

* ``rest``: the default wing (config/hale_wing.yaml) from its static
  equilibrium, no inputs;
* ``manoeuvre``: the same wing fed config/manoeuvre.csv one row per tick
  on ``body_imu`` (the 2.5 g pull-up and roll; body motion terms on);
* ``aero``: the flying wing (config/hale_wing_flight.yaml, air loads with
  Peters inflow) trimmed, config/flight_demo.csv on gust and aileron;
* ``aero+manoeuvre``: both.

Each row also splits the mean tick into the solver's substeps
(``Transient.step``), the root wrench and IMU readings
(``Transient.outputs``, what ``wing_node`` evaluates only when a
``root_wrench/*`` or ``imu/*`` topic has a subscriber) and the rest of the
core (inputs, gauges, stamps, outputs).  ``--no-consumers`` runs the core
as ``wing_node`` does with no subscriber on those topics
(``WingSim.wants`` false: no readings, no lift arrows).

``--node`` times the real node instead (bench/_node_split.py: wing_node
in this process with rclpy, every flight topic, ``poses`` and ``gauges``
subscribed by a probe node here, ticks driven by hand), split into the
solver step, the flight outputs, the rest of the core, and per topic the
message and its publication, as CPU time of the ticking thread (median,
p99, mean per tick): the flying wing (config/hale_wing_flight.yaml) at
1 kHz, dt 1 ms and the one-node aircraft (config/hale_aircraft.yaml) at
250 Hz, dt 4 ms, each fed body_imu at 250 Hz.  ``--reference DIR`` runs
the same split with another checkout's package (a second process, DIR
first on its path) right after, for figures of both in the same run.

Usage:  python3 bench/bench_tick.py [--ticks 400] [--dt 0.0025] [--rate 100]
                                    [--no-consumers]
        python3 bench/bench_tick.py --node [--ticks 3000] [--reference DIR]
"""

import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")     # as wing_node does
HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, ".."))
# --repo DIR (what --reference runs): that checkout's package instead
PKG = (os.path.abspath(sys.argv[sys.argv.index("--repo") + 1]) if "--repo" in sys.argv
       else REPO)
sys.path.insert(0, PKG)

import numpy as np  # noqa: E402

from strainbeam_ros.node.motion_schedule import read_motion_csv  # noqa: E402
from strainbeam_ros.node.params import defaults  # noqa: E402
from strainbeam_ros.node.sim import WingSim  # noqa: E402


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class Timed:
    """Wraps a stepper method to add its wall time to ``acc[-1]``."""

    def __init__(self, fn, acc):
        self.fn, self.acc = fn, acc

    def __call__(self, *a, **k):
        t0 = time.perf_counter()
        try:
            return self.fn(*a, **k)
        finally:
            self.acc[-1] += time.perf_counter() - t0


def run(model_file, motion, air, ticks, dt, rate, consumers=True):
    clock = Clock()
    p = {**defaults(), "model_file": model_file, "start_static": True, "dt": dt,
         "rate_hz": rate}
    sim = WingSim.from_params(p, clock=clock, stamp_clock=lambda: int(clock.t * 1e9))
    if not consumers:
        sim.wants = lambda kind: False
    steps, outs = [], []
    sim.transient.step = Timed(sim.transient.step, steps)
    sim.transient.outputs = Timed(sim.transient.outputs, outs)
    costs = []
    for k in range(ticks):
        t = k / rate
        if motion is not None:
            w, f, _ = motion.at(t)
            sim.receive_body_imu(w, f, stamp=t + 1.0)
        if air is not None:
            g = air.gust_at(t)
            sim.receive_gust(g)
            for name, d in air.flaps_at(t).items():
                sim.receive_flap(name, d)
        steps.append(0.0)
        outs.append(0.0)
        t0 = time.perf_counter()
        sim.tick()
        costs.append(time.perf_counter() - t0)
        clock.t += 1.0 / rate
    c = 1e3 * np.array(costs[10:])
    st, ou = 1e3 * np.mean(steps[10:]), 1e3 * np.mean(outs[10:])
    return c.mean(), np.percentile(c, 95), c.max(), sim.solver_failures, (st, ou,
                                                                          c.mean() - st - ou)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=400)
    ap.add_argument("--dt", type=float, default=0.0025)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--no-consumers", action="store_true",
                    help="no subscriber on root_wrench / imu / markers (WingSim.wants false)")
    ap.add_argument("--node", action="store_true",
                    help="split the real node's tick (rclpy in this process) instead")
    ap.add_argument("--cases", default="wing,aircraft",
                    help="--node: 'wing' (flying wing, 1 kHz) and / or 'aircraft' (250 Hz)")
    ap.add_argument("--reference", default=None,
                    help="--node: also run the split with this checkout's package")
    ap.add_argument("--repo", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.node:
        return node_split(a)
    man = read_motion_csv(os.path.join(REPO, "config", "manoeuvre.csv"))
    air = read_motion_csv(os.path.join(REPO, "config", "flight_demo.csv"))
    flying = os.path.join(REPO, "config", "hale_wing_flight.yaml")
    period = 1e3 / a.rate
    print(f"{a.ticks} ticks at {a.rate:g} Hz (period {period:.1f} ms), dt {a.dt:g} s "
          f"({int(round(1 / (a.rate * a.dt)))} substeps), one BLAS thread, "
          f"{'no consumers of the flight outputs' if a.no_consumers else 'all outputs'}")
    for name, mf, m, ai in (("rest", "", None, None), ("manoeuvre", "", man, None),
                            ("aero", flying, None, air), ("aero+manoeuvre", flying, man, air)):
        mean, p95, mx, fails, (st, ou, rest) = run(mf, m, ai, a.ticks, a.dt, a.rate,
                                                   not a.no_consumers)
        print(f"  {name:15s} mean {mean:6.2f} ms  p95 {p95:6.2f} ms  max {mx:6.2f} ms  "
              f"({100 * mean / period:.0f} % of the period; solver failures {fails})")
        print(f"  {'':15s} of the mean: step {st:.3f}, flight outputs {ou:.3f}, rest of the "
              f"core {rest:.3f} ms")


def node_split(a):
    import subprocess

    import _node_split
    ticks = a.ticks if a.ticks != 400 else 3000
    cases = {"wing": (os.path.join(REPO, "config", "hale_wing_flight.yaml"), 1000.0, 0.001),
             "aircraft": (os.path.join(REPO, "config", "hale_aircraft.yaml"), 250.0, 0.004)}
    for name in a.cases.split(","):
        mf, rate, dt = cases[name]
        if a.repo is None:
            print(f"{name}: one BLAS thread, {os.cpu_count()} cores, load average "
                  f"{os.getloadavg()[0]:.2f}")
        _node_split.report("reference " + a.repo if a.repo else "this checkout", mf, rate,
                           dt, ticks)
        sys.stdout.flush()
        if a.reference and a.repo is None:
            subprocess.run([sys.executable, os.path.abspath(__file__), "--node", "--cases", name,
                            "--ticks", str(ticks), "--repo", a.reference], check=False)


if __name__ == "__main__":
    main()
