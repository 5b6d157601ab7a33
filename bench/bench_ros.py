#!/usr/bin/env python3
"""Real-time headroom of wing_node as ROS processes: printed figures only
(no pass/fail), the machine described as bench/bench.py does.

Four parts (``--only startup,one,three,aircraft`` picks some):

* ``startup``: launch -> first ``strain`` message received here, for
  ``--launches`` launches of ``wing_node`` each on the default wing
  (``config/hale_wing.yaml``, default parameters) and on the flying wing
  (``config/hale_wing_flight.yaml``); median and range.  One launch before
  them runs with ``NUMBA_DEBUG_CACHE=1`` and counts the compiled kernels
  loaded from numba's cache against those compiled (and saved) anew.
* ``one``: one ``wing_node`` at ``rate_hz`` 1000, ``dt`` 1 ms for
  ``--seconds`` seconds of simulated time on the flying default wing
  (``config/hale_wing_flight.yaml``: the default wing with its air loads
  and Peters inflow, trimmed; ``start_static`` from its static aeroelastic
  equilibrium) with body motion on: this process publishes a ``body_imu``
  sample at ``--imu-rate`` Hz (level 1 g flight, specific force (0, 0,
  9.81) m/s^2, a slow roll and pitch rate (0.05, 0.02, 0) rad/s, no
  attitude), as a flight stack's IMU driver would.  Reported from the
  node's own counters (its exit summary): ticks, overruns (fraction),
  skipped periods, tick time and solver (step) time median / p99 / max.
* ``three``: three ``wing_node`` processes side by side at 250 Hz (``dt``
  ``--three-dt``, default 4 ms: one solver step per tick), namespaces
  ``/left_wing`` (``config/hale_wing_flight_left.yaml``, the mirror image),
  ``/right_wing`` (``config/hale_wing_flight.yaml``) and ``/tail``
  (``config/tail.yaml``), each from its static equilibrium and fed
  ``body_imu`` as above; overruns per node.

* ``aircraft``: the whole aircraft in ONE ``wing_node``
  (``config/hale_aircraft.yaml``: both flying wings and the tail, four
  root members) against the deprecated recipe of three nodes (the left
  and right flying wing and ``config/tail.yaml``), each at ``rate_hz`` 100
  and 250 (``--aircraft-rates``), ``dt`` ``--aircraft-dt`` (default 4 ms),
  ``--aircraft-seconds`` simulated, from the static equilibrium, fed
  ``body_imu``, with every ``root_wrench/<member>``, every ``imu/<name>``
  and ``poses`` of every node consumed by this process: tick median /
  p99 and overrun fraction per node.

``--reference DIR`` runs the ``one``, ``three`` and ``aircraft`` parts
also with the ``wing_node`` of another checkout (e.g. ``git worktree add
/tmp/node-base 80c9aa2``; its package first on PYTHONPATH, this
checkout's model files), each run right after the same run of this
checkout, so both figures come from the same machine state.  ``--busy``
repeats every run with one busy process beside the nodes (a CPU loop in
a child process, at the same priority), after the quiet ones.
``--realtime-priority N`` adds runs of this checkout with the nodes'
``realtime_priority`` parameter N (SCHED_FIFO).

``--executor`` (default ``events``) sets the nodes' ``executor`` parameter
for those runs (``single`` is the node's default).  ``--consume``
subscribes this process to topics of every node (e.g.
``strain,root_wrench/wing``; ``flight``: every ``root_wrench/*``, every
``imu/*``, ``poses`` and ``gauges`` of each node's model): a node builds and publishes only topics with
a subscriber and evaluates the root wrench / IMU readings only when one of
those topics has one (docs/node.md "Timing"), so the figures without
consumers are the solver's; with ``root_wrench/...`` or ``imu/...``
consumed they include the flight outputs (about one more residual
evaluation per tick).  ROS traffic stays on this host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, ``ROS_DOMAIN_ID`` from the
environment or ``--domain``).

Usage:  python3 bench/bench_ros.py [--seconds 60] [--three-seconds 60]
            [--launches 3] [--imu-rate 250] [--consume TOPICS] [--only PARTS]
            [--aircraft-rates 100,250] [--aircraft-dt 0.004] [--aircraft-seconds 20]
            [--aircraft-recipes one,three] [--reference DIR] [--busy]
            [--realtime-priority N]
"""

import argparse
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, ".."))
CONFIG = os.path.join(REPO, "config")

SUMMARY = re.compile(
    r"(\d+) ticks, simulated ([\d.]+) s in ([\d.]+) s of wall time, tick overruns (\d+), "
    r"ticks skipped (\d+), .*step time mean ([\d.]+) ms per tick; tick time median "
    r"([\d.]+) p99 ([\d.]+) max ([\d.]+) ms, step time median ([\d.]+) p99 ([\d.]+) "
    r"max ([\d.]+) ms")


def machine() -> str:
    """bench/_machine.py's description as one line (the nodes' BLAS threads
    are wing_node's OPENBLAS_NUM_THREADS, default 1)."""
    from _machine import machine as describe
    m = describe()
    load = float("nan") if m["load"] is None else m["load"]
    return (f"{m['cpu']}, {m['cores']} cores (load average {load:.2f}), BLAS {m['blas']} "
            f"(wing_node: OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '1')}), "
            f"python {m['python']}, numpy {m['numpy']}, numba {m['numba']}")


def child_env(extra=None, repo=REPO) -> dict:
    """The parent's environment (the ROS wheels need its LD_LIBRARY_PATH)
    with ``repo`` (default this checkout) first on PYTHONPATH."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [repo] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra or {})
    return env


def ros_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


class NodeProc:
    """One ``wing_node`` process (stdout and stderr to a log file)."""

    def __init__(self, params: dict, ns: str = "", env=None, log_dir=None, repo=REPO,
                 tag=""):
        cmd = [sys.executable, "-m", "strainbeam_ros.node.wing_node", "--ros-args"]
        for k, v in params.items():
            cmd += ["-p", f"{k}:={ros_value(v)}"]
        if ns:
            cmd += ["-r", f"__ns:={ns}"]
        self.ns = ns
        self.log_path = os.path.join(log_dir or tempfile.mkdtemp(prefix="bench_ros_"),
                                     f"wing_node{ns.replace('/', '_') or ''}{tag}.log")
        self._fh = open(self.log_path, "w")
        self.t_launch = time.monotonic()
        self.proc = subprocess.Popen(cmd, stdout=self._fh, stderr=subprocess.STDOUT,
                                     env=child_env(env, repo), cwd=repo)

    def stop(self, timeout=20.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._fh.close()
        return self.proc.returncode

    def log(self) -> str:
        with open(self.log_path) as fh:
            return fh.read()

    def summary(self):
        m = SUMMARY.search(self.log())
        if not m:
            return None
        keys = ("ticks", "sim", "wall", "overruns", "skipped", "step_mean", "tick_p50",
                "tick_p99", "tick_max", "step_p50", "step_p99", "step_max")
        return {k: (int(v) if k in ("ticks", "overruns", "skipped") else float(v))
                for k, v in zip(keys, m.groups())}


class Probe:
    """This process's ROS node: receipt of ``strain``, body_imu publishers."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node("bench_ros_probe")
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.subs, self.pubs, self.timers = [], [], []

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=min(0.05, max(end - time.monotonic(), 0.0)))

    def first_message(self, topic, proc: NodeProc, timeout=60.0):
        """Seconds from the process launch to the first message on topic."""
        from rclpy.qos import qos_profile_sensor_data
        from std_msgs.msg import Float64MultiArray
        got = []
        sub = self.node.create_subscription(Float64MultiArray, topic,
                                            lambda m: got.append(time.monotonic()),
                                            qos_profile_sensor_data)
        try:
            while not got and time.monotonic() - proc.t_launch < timeout:
                if proc.proc.poll() is not None:
                    raise RuntimeError(f"wing_node exited with {proc.proc.returncode}:\n"
                                       + proc.log())
                self.ex.spin_once(timeout_sec=0.005)
        finally:
            self.node.destroy_subscription(sub)
        return got[0] - proc.t_launch if got else float("nan")

    def consume(self, ns, topics):
        """Subscribe (best effort) to ``topics`` under namespace ``ns``."""
        from geometry_msgs.msg import PoseArray, WrenchStamped
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Imu
        from std_msgs.msg import Float64MultiArray
        for t in topics:
            typ = (PoseArray if t == "poses"
                   else WrenchStamped if t.startswith(("root_wrench", "body_wrench"))
                   else Imu if t.startswith("imu/") else Float64MultiArray)
            self.subs.append(self.node.create_subscription(
                typ, f"{ns}/{t}", lambda m: None, qos_profile_sensor_data))

    def release(self):
        """Drop the subscriptions, publishers and timers of a run."""
        for s in self.subs:
            self.node.destroy_subscription(s)
        for p in self.pubs:
            self.node.destroy_publisher(p)
        for t in self.timers:
            self.node.destroy_timer(t)
        self.subs, self.pubs, self.timers = [], [], []

    def imu_feed(self, namespaces, rate):
        """A timer publishing one body_imu sample per namespace at ``rate``."""
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Imu
        if rate <= 0:
            return
        pubs = [self.node.create_publisher(Imu, f"{ns}/body_imu", qos_profile_sensor_data)
                for ns in namespaces]
        self.pubs += pubs

        def send():
            m = Imu()
            m.header.stamp = self.node.get_clock().now().to_msg()
            m.header.frame_id = "base_link"
            m.angular_velocity.x, m.angular_velocity.y = 0.05, 0.02
            m.linear_acceleration.z = 9.81
            m.orientation_covariance[0] = -1.0     # no attitude
            for p in pubs:
                p.publish(m)
        self.timers.append(self.node.create_timer(1.0 / rate, send))

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()


_RUNS = [0]


def _tag() -> str:
    _RUNS[0] += 1
    return f"_run{_RUNS[0]}"


def revision(repo) -> str:
    """``repo``'s commit (short), ``+changes`` when its work tree differs."""
    try:
        rev = subprocess.run(["git", "-C", repo, "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", repo, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "?"
    return (rev or "?") + ("+changes" if dirty else "")


class Busy:
    """While active (``on``): one busy process beside the nodes, a CPU loop
    in a child process at the default priority (ended by its pid)."""

    def __init__(self, on: bool):
        self.on, self.proc = on, None

    def __enter__(self):
        if self.on:
            self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        return self

    def __exit__(self, *exc):
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


def conditions(a):
    """[(label, repo, busy, extra parameters)]: this checkout, then
    ``--reference`` if given, then (``--realtime-priority``) this checkout
    with that ``realtime_priority``; quiet, then (``--busy``) the same with
    one busy process beside."""
    revs = [(f"this checkout {revision(REPO)}", REPO, {})]
    if a.reference:
        revs.append((f"reference {a.reference} {revision(a.reference)}",
                     os.path.abspath(a.reference), {}))
    if a.realtime_priority:
        revs.append((f"this checkout {revision(REPO)} with realtime_priority "
                     f"{a.realtime_priority}", REPO,
                     {"realtime_priority": a.realtime_priority}))
    return [(f"{name}, {'one busy process beside' if busy else 'quiet'}", repo, busy, extra)
            for busy in ((False, True) if a.busy else (False,)) for name, repo, extra in revs]


def run_nodes(probe, specs, seconds, imu_rate, consume, log_dir, repo=REPO, busy=False):
    """Start ``specs`` [(namespace, params)] (the wing_node of ``repo``;
    ``busy``: with one busy process beside), feed and consume, wait until
    every node has simulated ``seconds`` (stop_after) or three times that
    in wall time, stop them; returns [(namespace, summary or None, log path)]."""
    with Busy(busy):
        return _run_nodes(probe, specs, seconds, imu_rate, consume, log_dir, repo)


def _run_nodes(probe, specs, seconds, imu_rate, consume, log_dir, repo):
    tag = _tag()
    procs = [NodeProc({**p, "stop_after": float(seconds)}, ns, log_dir=log_dir, repo=repo,
                      tag=tag) for ns, p in specs]
    for ns, p in specs:
        probe.consume(ns, expand_consume(consume, p["model_file"]))
    probe.imu_feed([ns for ns, _ in specs], imu_rate)
    deadline = time.monotonic() + 3.0 * seconds + 60.0
    try:
        while any(p.proc.poll() is None for p in procs) and time.monotonic() < deadline:
            probe.spin_for(0.2)
    finally:
        for p in procs:
            p.stop()
        probe.release()
    return [(p.ns, p.summary(), p.log_path) for p in procs]


def print_run(name, results, rate):
    for ns, s, log in results:
        if s is None:
            print(f"  {ns or name}: no summary (see {log})")
            continue
        print(f"  {ns or name}: {s['ticks']} ticks, simulated {s['sim']:.2f} s in "
              f"{s['wall']:.2f} s wall (start-up included); overruns {s['overruns']} "
              f"({100.0 * s['overruns'] / max(s['ticks'], 1):.2f} % of ticks), skipped periods "
              f"{s['skipped']}")
        print(f"      tick time median {s['tick_p50']:.3f} p99 {s['tick_p99']:.3f} max "
              f"{s['tick_max']:.2f} ms; solver per tick median {s['step_p50']:.3f} p99 "
              f"{s['step_p99']:.3f} max {s['step_max']:.2f} ms (period {1e3 / rate:.1f} ms)")


def startup(probe, launches, log_dir):
    """First strain message after launch, and the numba cache check."""
    print("start-up: launch -> first 'strain' message received by this process")
    p = NodeProc({}, env={"NUMBA_DEBUG_CACHE": "1"}, log_dir=log_dir)
    t = probe.first_message("strain", p)
    p.stop()
    log = p.log()
    loaded = len(re.findall(r"data loaded from '([^']+)'", log))
    saved = len(re.findall(r"data saved to '([^']+)'", log))
    where = sorted({os.path.dirname(x) for x in re.findall(r"(?:loaded from|saved to) '([^']+)'",
                                                           log)})
    print(f"  numba cache (NUMBA_DEBUG_CACHE launch, {t:.2f} s to the first message): "
          f"{loaded} kernel(s) loaded from the cache, {saved} compiled and saved; cache in "
          f"{', '.join(where) or '?'}")
    for label, params in (("default wing (hale_wing.yaml, defaults)", {}),
                          ("flying wing (hale_wing_flight.yaml, start_static)",
                           {"model_file": os.path.join(CONFIG, "hale_wing_flight.yaml"),
                            "start_static": True})):
        times = []
        for _ in range(launches):
            p = NodeProc(params, log_dir=log_dir)
            times.append(probe.first_message("strain", p))
            p.stop()
        print(f"  {label}: median {statistics.median(times):.2f} s "
              f"(min {min(times):.2f}, max {max(times):.2f}; {launches} launches)")


def expand_consume(topics, model_path) -> list:
    """``topics`` with ``flight`` replaced by :func:`flight_topics` of the
    model and ``gauges``."""
    out = []
    for t in topics:
        out += flight_topics(model_path) + ["gauges"] if t == "flight" else [t]
    return out


def flight_topics(model_path) -> list:
    """``root_wrench/<member>`` of every root member, ``imu/<name>`` of
    every IMU of a model file, and ``poses``."""
    import yaml
    with open(model_path) as fh:
        data = yaml.safe_load(fh)
    return ([f"root_wrench/{m['name']}" for m in data["members"] if not m.get("parent")]
            + [f"imu/{u['name']}" for u in data.get("imus", [])] + ["poses"])


def aircraft(probe, a, log_dir):
    """One node with the whole aircraft against three nodes, flight outputs
    and poses consumed."""
    flying = os.path.join(CONFIG, "hale_wing_flight.yaml")
    one = [("/aircraft", os.path.join(CONFIG, "hale_aircraft.yaml"))]
    three = [("/left_wing", os.path.join(CONFIG, "hale_wing_flight_left.yaml")),
             ("/right_wing", flying), ("/tail", os.path.join(CONFIG, "tail.yaml"))]
    recipes = set(a.aircraft_recipes.split(","))
    for rate in (float(r) for r in a.aircraft_rates.split(",")):
        for label, specs in (("one node, hale_aircraft.yaml", one),
                             ("three nodes (deprecated recipe)", three)):
            if label.split()[0] not in recipes:
                continue
            print(f"{label}: rate_hz {rate:g}, dt {a.aircraft_dt:g} s, "
                  f"{a.aircraft_seconds:g} s simulated, start_static, body_imu at "
                  f"{a.imu_rate:g} Hz each, executor {a.executor}; consumed: root_wrench/*, "
                  "imu/*, poses of every node")
            for cond, repo, busy, extra in conditions(a):
                print(f" {cond}:")
                with Busy(busy):
                    procs = _aircraft_run(probe, a, specs, rate, repo, log_dir, extra)
                print_run("", [(p.ns, p.summary(), p.log_path) for p in procs], rate)


def _aircraft_run(probe, a, specs, rate, repo, log_dir, extra):
    tag = _tag()
    procs = [NodeProc({"model_file": mf, "rate_hz": rate, "dt": a.aircraft_dt,
                       "start_static": True, "executor": a.executor,
                       "stop_after": float(a.aircraft_seconds), **extra}, ns, log_dir=log_dir,
                      repo=repo, tag=tag)
             for ns, mf in specs]
    for (ns, mf) in specs:
        probe.consume(ns, flight_topics(mf))
    probe.imu_feed([ns for ns, _ in specs], a.imu_rate)
    deadline = time.monotonic() + 6.0 * a.aircraft_seconds + 90.0
    try:
        while any(p.proc.poll() is None for p in procs) and time.monotonic() < deadline:
            probe.spin_for(0.2)
    finally:
        for p in procs:
            p.stop()
        probe.release()
    return procs


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0,
                    help="simulated seconds of the 1 kHz run")
    ap.add_argument("--three-seconds", type=float, default=60.0,
                    help="simulated seconds of the three-node run")
    ap.add_argument("--dt", type=float, default=0.001, help="dt of the 1 kHz run")
    ap.add_argument("--one-model", default=os.path.join(CONFIG, "hale_wing_flight.yaml"),
                    help="model of the 1 kHz run (default: the flying wing)")
    ap.add_argument("--three-dt", type=float, default=0.004, help="dt of the 250 Hz nodes")
    ap.add_argument("--launches", type=int, default=3)
    ap.add_argument("--imu-rate", type=float, default=250.0,
                    help="body_imu rate [Hz] to every node; 0: no body motion")
    ap.add_argument("--consume", default="",
                    help="comma-separated topics to subscribe to on every node")
    ap.add_argument("--aircraft-rates", default="100,250",
                    help="rate_hz values of the aircraft part")
    ap.add_argument("--aircraft-dt", type=float, default=0.004,
                    help="dt of the aircraft part's nodes")
    ap.add_argument("--aircraft-seconds", type=float, default=20.0,
                    help="simulated seconds of each aircraft run")
    ap.add_argument("--aircraft-recipes", default="one,three",
                    help="aircraft part: 'one' (one node) and / or 'three' (three nodes)")
    ap.add_argument("--only", default="startup,one,three,aircraft")
    ap.add_argument("--reference", default=None,
                    help="another checkout whose wing_node runs the same runs (e.g. a "
                         "'git worktree add' of the previous revision)")
    ap.add_argument("--realtime-priority", type=int, default=0,
                    help="also run this checkout's nodes with this realtime_priority "
                         "(SCHED_FIFO)")
    ap.add_argument("--busy", action="store_true",
                    help="repeat every run with one busy process (a CPU loop) beside")
    ap.add_argument("--executor", default="events", choices=("single", "events"),
                    help="the nodes' executor parameter for the 1 kHz and 250 Hz runs")
    ap.add_argument("--domain", default=None, help="ROS_DOMAIN_ID (default: environment)")
    a = ap.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if a.domain is not None:
        os.environ["ROS_DOMAIN_ID"] = str(a.domain)
    os.environ.setdefault("ROS_DOMAIN_ID", str(90 + os.getpid() % 10))
    if not os.environ.get("ROS_HOME"):
        os.environ["ROS_HOME"] = tempfile.mkdtemp(prefix="bench_ros_home_")
    parts = set(a.only.split(","))
    consume = [t for t in a.consume.split(",") if t]
    log_dir = tempfile.mkdtemp(prefix="bench_ros_")
    print(f"bench_ros: {machine()}; ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}, logs in "
          f"{log_dir}")
    probe = Probe()
    try:
        if "startup" in parts:
            startup(probe, a.launches, log_dir)
        flying = os.path.join(CONFIG, "hale_wing_flight.yaml")
        if "one" in parts:
            what = ("hale_wing_flight.yaml (air loads, Peters inflow, trimmed, start_static)"
                    if os.path.samefile(a.one_model, flying)
                    else os.path.basename(a.one_model) + " (start_static)")
            print(f"one wing_node: {what}, rate_hz 1000, dt {a.dt:g} s, "
                  f"{a.seconds:g} s simulated, "
                  f"body_imu at {a.imu_rate:g} Hz, executor {a.executor}, consumed: "
                  f"{', '.join(consume) or 'none'}")
            for cond, repo, busy, extra in conditions(a):
                print(f" {cond}:")
                res = run_nodes(probe, [("", {"model_file": a.one_model, "rate_hz": 1000.0,
                                              "dt": a.dt, "start_static": True,
                                              "executor": a.executor, **extra})],
                                a.seconds, a.imu_rate, consume, log_dir, repo, busy)
                print_run("wing_node", res, 1000.0)
        if "three" in parts:
            print(f"three wing_nodes side by side, one process each: rate_hz 250, dt "
                  f"{a.three_dt:g} s, {a.three_seconds:g} s simulated, start_static, body_imu "
                  f"at {a.imu_rate:g} Hz each, executor {a.executor}, consumed: "
                  f"{', '.join(consume) or 'none'}")
            specs = [("/left_wing", os.path.join(CONFIG, "hale_wing_flight_left.yaml")),
                     ("/right_wing", flying), ("/tail", os.path.join(CONFIG, "tail.yaml"))]
            for cond, repo, busy, extra in conditions(a):
                print(f" {cond}:")
                res = run_nodes(probe, [(ns, {"model_file": mf, "rate_hz": 250.0,
                                              "dt": a.three_dt, "start_static": True,
                                              "executor": a.executor, **extra})
                                        for ns, mf in specs],
                                a.three_seconds, a.imu_rate, consume, log_dir, repo, busy)
                print_run("", res, 250.0)
        if "aircraft" in parts:
            aircraft(probe, a, log_dir)
    finally:
        probe.close()


if __name__ == "__main__":
    main()
