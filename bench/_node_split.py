"""bench/bench_tick.py ``--node``: one wing_node tick split into its parts,
with the real node in this process (rclpy, its publishers; a probe node in
a child process subscribed to the flight topics, as a flight stack would
be: a subscriber in the same process would have the middleware deliver
each message inside the publishing call) and the ticks driven by hand (no timer,
no executor), so that every part is timed on its own: the solver's
substeps (``Transient.step``), the flight outputs (``Transient.outputs``:
root wrench, IMU readings), the rest of the core (inputs, gauges, stamp,
whole-model outputs, counters), and per topic the message (built or
refilled) and its publication.  Times are CPU time of this thread
(``time.thread_time_ns``: what the tick itself costs, without the time
other processes take the core away, which wall time on a shared machine
mostly measures), per tick: median, p99, mean [ms]; plus the tick's wall
time, and the garbage collections during the ticks.

Works with the node of any checkout first on ``sys.path`` (``--reference``
re-runs this script with another checkout): parts that a checkout does
not have are left out.
"""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import time

import numpy as np

#: the child process that consumes the topics (argv: topic names)
PROBE = """
import sys, rclpy
from rclpy.qos import qos_profile_sensor_data
from geometry_msgs.msg import PoseArray, WrenchStamped
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray
rclpy.init()
node = rclpy.create_node("bench_tick_probe")
for t in sys.argv[1:]:
    typ = (PoseArray if t == "poses" else WrenchStamped if t.startswith("root_wrench")
           else Imu if t.startswith("imu/") else Float64MultiArray)
    node.create_subscription(typ, t, lambda m: None, qos_profile_sensor_data)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


class Split:
    """Per-tick CPU time of named parts [ns]."""

    def __init__(self):
        self.cur = {}
        self.rows = []

    def wrap(self, obj, name, label):
        fn = getattr(obj, name, None)
        if fn is None:
            return
        cur = self.cur

        def timed(*a, **k):
            c0 = time.thread_time_ns()
            try:
                return fn(*a, **k)
            finally:
                cur[label] = cur.get(label, 0) + time.thread_time_ns() - c0
        setattr(obj, name, timed)

    def end_tick(self, keep):
        if keep:
            self.rows.append(dict(self.cur))
        self.cur.clear()


def _topics(model_file):
    import yaml
    with open(model_file) as fh:
        data = yaml.safe_load(fh)
    return ([f"root_wrench/{m['name']}" for m in data["members"] if not m.get("parent")]
            + [f"imu/{u['name']}" for u in data.get("imus", [])] + ["poses", "gauges"])


def run(model_file, rate, dt, ticks, imu_rate=250.0, warm=200):
    """Split ``ticks`` ticks of wing_node on ``model_file`` at ``rate`` Hz,
    ``dt`` s, from its static equilibrium, with a body_imu sample every
    ``rate / imu_rate`` ticks and every flight topic, poses and gauges
    subscribed; returns (rows of per-part ms, tick CPU ms, tick wall ms,
    gc collections, topics)."""
    import rclpy
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Imu

    from strainbeam_ros.node import messages
    from strainbeam_ros.node import wing_node as wn

    rclpy.init()
    node = wn.WingNode(argv=["bench"], parameter_overrides=[
        Parameter("model_file", value=model_file), Parameter("start_static", value=True),
        Parameter("rate_hz", value=float(rate)), Parameter("dt", value=float(dt))])
    node.destroy_timer(node.timer)
    node.destroy_timer(node.diag_timer)
    topics = _topics(model_file)
    probe = subprocess.Popen([sys.executable, "-c", PROBE, *topics], env=dict(os.environ))
    pubs = {"poses": node.pub_poses, "gauges": node.pub_gauges,
            **{"root_wrench/" + k: p for k, p in node.pub_root.items()},
            **{"imu/" + k: p for k, p in node.pub_imu.items()}}
    t0 = time.monotonic()
    while time.monotonic() - t0 < 30.0 and not all(
            p.get_subscription_count() for p in pubs.values()):
        time.sleep(0.05)
    core, tr = node.core, node.core.transient
    every = max(1, int(round(rate / imu_rate))) if imu_rate > 0 else 0
    n_gc = [0]
    gc.callbacks.append(lambda phase, info: n_gc.__setitem__(0, n_gc[0] + (phase == "stop")))
    k0 = [0]

    def drive(n, sp=None):
        cpu, wall = [], []
        for _ in range(n):
            k = k0[0]
            k0[0] += 1
            if every and k % every == 0:
                m = Imu()
                m.header.stamp.sec, m.header.stamp.nanosec = 1 + k // 1000, (k % 1000) * 1000000
                m.angular_velocity.x, m.angular_velocity.y = 0.05, 0.02
                m.linear_acceleration.z = 9.81
                m.orientation_covariance[0] = -1.0
                node._on_body_imu(m)
            c0, w0 = time.thread_time_ns(), time.perf_counter_ns()
            core.tick(publish=node._publish)
            c1, w1 = time.thread_time_ns(), time.perf_counter_ns()
            if sp is not None:
                sp.end_tick(True)
            cpu.append((c1 - c0) / 1e6)
            wall.append((w1 - w0) / 1e6)
        return np.array(cpu), np.array(wall)
    drive(warm)
    # the tick as it is (two clock reads per tick), then split (two per part)
    gc_before = n_gc[0]
    cpu, wall = drive(ticks)
    gcs = n_gc[0] - gc_before
    sp = Split()
    sp.wrap(tr, "step", "solver step")
    sp.wrap(tr, "outputs", "flight outputs")
    sp.wrap(core, "outputs", "core outputs (with flight outputs)")
    sp.wrap(node, "_publish", "messages + publish (all topics)")
    for name in ("pose_array", "wrench_stamped", "imu_message", "multiarray"):
        sp.wrap(messages, name, f"  message build: {name}")
    wires = getattr(node, "wires", None)
    if wires is not None:
        for name in ("poses", "wrench", "imu", "multiarray"):
            sp.wrap(wires, name, f"  wire refill: {name}")
    for t, p in pubs.items():
        sp.wrap(p, "publish", f"  publish: {t}")
    drive(ticks, sp)
    node.destroy_node()
    rclpy.try_shutdown()
    probe.terminate()
    probe.wait(30)
    rows = [{k: v / 1e6 for k, v in r.items()} for r in sp.rows]
    return rows, np.array(cpu), np.array(wall), gcs, topics


def clock_cost() -> float:
    """Microseconds per time.thread_time_ns() call here."""
    t = time.perf_counter_ns()
    for _ in range(2000):
        time.thread_time_ns()
    return (time.perf_counter_ns() - t) / 2000 / 1e3


def report(label, model_file, rate, dt, ticks):
    rows, cpu, wall, gcs, topics = run(model_file, rate, dt, ticks)
    step = np.array([r.get("solver step", 0.0) for r in rows])
    period = 1e3 / rate
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    print(f" {label}: {os.path.basename(model_file)} at {rate:g} Hz, dt {dt:g} s, {ticks} ticks, "
          f"subscribed: {', '.join(topics)}; CPU time of this thread per tick [ms] "
          f"(period {period:.1f} ms)")
    print(f"   {'part':42s} {'median':>8s} {'p99':>8s} {'mean':>8s}")

    def line(name, x):
        print(f"   {name:42s} {np.median(x):8.3f} {np.percentile(x, 99):8.3f} {np.mean(x):8.3f}")
    line("tick, CPU (run without the split)", cpu)
    line("tick, wall (run without the split)", wall)
    tick_split = np.array([sum(v for k, v in r.items() if not k.startswith(" ")
                               and k != "flight outputs") for r in rows])
    line("solver step", step)
    line("core outputs + messages (split run)", tick_split - step)
    for k in keys:
        if k == "solver step":
            continue
        line(k, np.array([r.get(k, 0.0) for r in rows]))
    over = float(np.mean(cpu > period)) * 100
    print(f"   ticks whose CPU time exceeds the period: {over:.2f} % (run without the split); "
          f"garbage collections during the {ticks} ticks: {gcs}; the split's clock reads "
          f"cost about 2 x {clock_cost():.1f} us per part")
