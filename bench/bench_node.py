#!/usr/bin/env python3
"""Speed of wing_node as a ROS process: printed figures only (no pass/fail).

Starts ``wing_node`` (``python -m strainbeam_ros.node.wing_node``) for
``--ticks`` ticks (``stop_after = ticks / rate``) and reports:

* the rate at which a subscriber in this process received ``poses``
  (best effort, over the run after the first second);
* the node's own summary: ticks per wall second, simulated / wall time,
  mean solver time per tick, tick overruns and skipped ticks as a fraction
  of the ticks.

These are the figures the tests used to assert as wall-clock windows
(100 Hz +- 5 %); they depend on the machine and its load, so they are
measured here and written into docs/performance.md, not tested.  Usage:

    python3 bench/bench_node.py [--ticks 1000] [--rate 100] [--dt 0.0025]
                                [--model config/hale_wing.yaml] [--rerun save]
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, ".."))
sys.path.insert(0, REPO)

SUMMARY = re.compile(r"(\d+) ticks, simulated ([\d.]+) s in ([\d.]+) s of wall time, "
                     r"tick overruns (\d+), ticks skipped (\d+), .* step time mean "
                     r"([\d.]+) ms per tick")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=1000)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--dt", type=float, default=0.0025)
    ap.add_argument("--model", default="", help="model file (default: the shipped wing)")
    ap.add_argument("--rerun", default="off", help="rerun_mode (save writes a temporary .rrd)")
    a = ap.parse_args()

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(90 + os.getpid() % 10))
    import rclpy
    from geometry_msgs.msg import PoseArray
    from rclpy.qos import qos_profile_sensor_data

    tmp = tempfile.mkdtemp(prefix="bench_node_")
    params = {"rate_hz": repr(float(a.rate)), "dt": repr(float(a.dt)),
              "stop_after": repr(a.ticks / a.rate), "model_file": a.model,
              "rerun_mode": a.rerun, "rerun_path": os.path.join(tmp, "bench.rrd")}
    cmd = [sys.executable, "-m", "strainbeam_ros.node.wing_node", "--ros-args"]
    for k, v in params.items():
        if v:                 # empty: the default
            cmd += ["-p", f"{k}:={v}"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([REPO, os.environ.get("PYTHONPATH", "")]))

    rclpy.init()
    node = rclpy.create_node("bench_node_probe")
    recv = []
    node.create_subscription(PoseArray, "poses", lambda m: recv.append(time.monotonic()),
                             qos_profile_sensor_data)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)
    try:
        while proc.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.05)
        out = proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
        rclpy.try_shutdown()
    m = SUMMARY.search(out)
    if proc.returncode != 0 or not m:
        print(out)
        sys.exit(f"wing_node exited with {proc.returncode} (no summary)")
    ticks, sim, wall, over, skip, step = (int(m[1]), float(m[2]), float(m[3]), int(m[4]),
                                          int(m[5]), float(m[6]))
    print(f"wing_node: {a.model or 'config/hale_wing.yaml'}, rate_hz {a.rate:g}, dt {a.dt:g} s, "
          f"{a.ticks} ticks, rerun {a.rerun}; {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}")
    if len(recv) > 2:
        w = [t for t in recv if t >= recv[0] + 1.0] or recv
        rate = (len(w) - 1) / (w[-1] - w[0]) if len(w) > 2 else float("nan")
        print(f"  poses received: {len(recv)}, rate after the first second {rate:.1f} Hz")
    print(f"  node: {ticks / wall:.1f} ticks per wall second (start-up included), simulated / "
          f"wall {sim / wall:.3f}")
    print(f"  solver time per tick: mean {step:.2f} ms of a {1e3 / a.rate:.1f} ms period")
    print(f"  tick overruns {over} ({100.0 * over / max(ticks, 1):.1f} % of ticks), "
          f"ticks skipped {skip} ({100.0 * skip / max(ticks, 1):.1f} %)")


if __name__ == "__main__":
    main()
