"""Compile every numba kernel ahead of time into the package's kernel cache
(docs/performance.md, "Start-up after installing").

``python -m strainbeam_ros.node.precompile`` runs a short warm-up of the
real code paths, so that every kernel is compiled with every signature
they use and saved where :mod:`strainbeam_ros.beam._kernel_cache` finds it:

* the node's core (:class:`~strainbeam_ros.node.sim.WingSim`, ticks with a
  fake clock, every output wanted) on the default wing with body motion and
  loads, the flying wing from its static equilibrium with air data, gust
  and flaps, the one-node aircraft (``hale_aircraft.yaml``, air loads on,
  mass properties and added mass), the free-flying aircraft
  (``hale_aircraft_free.yaml``, from its trim) and lockstep;
* the command line (``strainbeam static / modes / transient / linearize /
  flutter / trim``, short runs, in one subprocess: the node layer does
  not import the CLI).

Run by ``setup.py``'s build (so ``pip install .`` wheels and ``colcon
build`` ship the cache) and by ``scripts/venv.sh``; run it by hand after
changing a kernel, or where the shipped cache does not match (another CPU
or numba version: the kernels then land in the user cache).  Kernels are
saved in the package directory when it is writable, else in the user cache
directory.  Prints one line per part and a summary; exit status 1 if any
part failed, and with ``--check`` also if anything had to be compiled
(after a complete precompile: nothing).  No ROS needed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..beam import _kernel_cache as kc
from ..resources import find_config
from .params import defaults
from .sim import WingSim


class _Clock:
    """A clock the warm-up advances by hand (no waiting for real time)."""

    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t

    def ns(self):
        return int(round(self.t * 1e9))


def _quiet(level, text, throttle=False):
    pass


def _ticks(sim, clock, n, feed=None):
    period = 1.0 / sim.p["rate_hz"]
    for k in range(n):
        if feed is not None:
            feed(sim, k, clock)
        sim.tick(now=clock())
        clock.t += period


def _imu(sim, k, clock):
    """Body motion as a flight stack's IMU: a slow roll and pitch rate in
    level 1 g flight (as bench/bench_ros.py feeds it)."""
    sim.receive_body_imu([0.05, 0.02 + 0.001 * k, 0.0], [0.0, 0.0, 9.81], now=clock())


def _sim(clock, **params):
    p = {**defaults(), **params}
    sim = WingSim.from_params(p, clock=clock, stamp_clock=clock.ns, log=_quiet)
    sim.wants = lambda kind: True          # every output, the on-demand ones too
    return sim


def _wing(n):
    clock = _Clock()
    sim = _sim(clock)
    stations = list(sim.model.stations)

    def feed(sim, k, clock):
        _imu(sim, k, clock)
        if stations and k == 1:
            sim.receive_point_load(stations[-1], [0.0, 0.0, 10.0], [0.0, 1.0, 0.0], now=clock())
            sim.receive_distributed_load(sim.model.members[0].name, [0.0, 0.0, 1.0],
                                         [0.0, 0.0, 0.0], now=clock())
    _ticks(sim, clock, n, feed)


def _flying_wing(n):
    clock = _Clock()
    sim = _sim(clock, model_file=str(find_config("hale_wing_flight.yaml")), start_static=True,
               rate_hz=1000.0, dt=0.001)
    flaps = list(sim.aero.flap_names) if getattr(sim, "aero", None) is not None else []

    def feed(sim, k, clock):
        _imu(sim, k, clock)
        if k == 2:
            sim.receive_air_velocity([-25.0, 0.0, 0.5], now=clock())
            sim.receive_gust([0.0, 0.0, 0.3], now=clock())
            for f in flaps:
                sim.receive_flap(f, 0.01, now=clock())
    _ticks(sim, clock, n, feed)


def _aircraft(n):
    clock = _Clock()
    sim = _sim(clock, model_file=str(find_config("hale_aircraft.yaml")), start_static=True,
               rate_hz=250.0, dt=0.004)
    flaps = list(sim.aero.flap_names) if getattr(sim, "aero", None) is not None else []

    def feed(sim, k, clock):
        _imu(sim, k, clock)
        if k == 1:
            for f in flaps:
                sim.receive_flap(f, 0.01, now=clock())
    _ticks(sim, clock, n, feed)


def _free_aircraft(n):
    clock = _Clock()
    sim = _sim(clock, model_file=str(find_config("hale_aircraft_free.yaml")),
               flight_mode="free", rate_hz=100.0, dt=0.005, start_trimmed=True,
               trim_speed=25.0, trim_controls=["elevator"])
    _ticks(sim, clock, n)


def _lockstep(n):
    clock = _Clock()
    sim = _sim(clock, model_file=str(find_config("hale_wing_flight.yaml")), start_static=True,
               rate_hz=250.0, dt=0.004, lockstep_topic="body_imu")
    for k in range(n):
        sim.lockstep_sample([0.05, 0.02, 0.0], [0.0, 0.0, 9.81 + 0.1 * np.sin(k)],
                            stamp_ns=clock.ns(), now=clock())
        clock.t += 0.004


def _cli_runs(tmp):
    """``strainbeam`` calls (argument lists) covering each command's solver."""
    c = {n: str(find_config(n)) for n in (
        "hale_wing.yaml", "hale_wing_aero.yaml", "paper_table1.yaml", "paper_table1_sine.yaml",
        "manoeuvre_loads.yaml", "hale_aircraft_free.yaml")}
    return [
        ["static", c["hale_wing.yaml"]],
        ["modes", c["paper_table1.yaml"], "--count", "4"],
        ["transient", c["paper_table1.yaml"], "--loads", c["paper_table1_sine.yaml"],
         "--duration", "0.02", "--dt", "0.01", "--quiet"],
        ["transient", c["hale_wing.yaml"], "--loads", c["manoeuvre_loads.yaml"],
         "--duration", "0.02", "--dt", "0.01", "--quiet"],
        ["linearize", c["hale_wing_aero.yaml"], "--out", os.path.join(tmp, "ss.npz")],
        ["flutter", c["hale_wing_aero.yaml"], "--speeds", "31.5:32.0:0.5"],
        ["trim", c["hale_aircraft_free.yaml"], "--speed", "25"],
    ]


#: the ``strainbeam`` runs, in one subprocess (the node layer does not
#: import the CLI): each command's time and exit status, then the process's
#: kernel-cache counts, as JSON lines on stderr
_CLI_CODE = """
import json, sys, time
from strainbeam_ros.cli import main
from strainbeam_ros.beam import _kernel_cache as kc
for args in json.loads(sys.argv[1]):
    t = time.perf_counter()
    try:
        code = main(args)
    except SystemExit as exc:
        code = exc.code
    print('CLI_RUN ' + json.dumps([args[0], code, time.perf_counter() - t]), file=sys.stderr)
print('KERNEL_STATS ' + json.dumps(kc.stats()), file=sys.stderr)
"""


def _cli(runs, tmp):
    """The ``strainbeam`` runs: ([(command, exit code, seconds)], kernel-cache
    stats, stderr of the subprocess)."""
    env = dict(os.environ)
    # this very copy of the package first (an editable install elsewhere
    # may sit on the interpreter's own path)
    env["PYTHONPATH"] = os.pathsep.join([os.path.dirname(kc.PACKAGE_ROOT)] + [
        p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    r = subprocess.run([sys.executable, "-c", _CLI_CODE, json.dumps(runs)], capture_output=True,
                       text=True, cwd=tmp, env=env, timeout=3600)
    done, stats = [], {}
    for line in r.stderr.splitlines():
        if line.startswith("CLI_RUN "):
            done.append(tuple(json.loads(line.split(" ", 1)[1])))
        elif line.startswith("KERNEL_STATS "):
            stats = json.loads(line.split(" ", 1)[1])
    return done, stats, r.stderr


PARTS = {
    "wing": lambda: _wing(6),
    "flying_wing": lambda: _flying_wing(6),
    "aircraft": lambda: _aircraft(4),
    "free_aircraft": lambda: _free_aircraft(4),
    "lockstep": lambda: _lockstep(4),
}


def precompile(parts=None, cli=True, out=print) -> dict:
    """Run the warm-up (``parts``: names of :data:`PARTS`, default all;
    ``cli``: also the command-line runs).  Returns {"failed": [...],
    "seconds": wall time, **kernel cache stats of this process}."""
    t0 = time.perf_counter()
    failed = []
    for name in (parts or list(PARTS)):
        t = time.perf_counter()
        try:
            PARTS[name]()
        except Exception as exc:          # report every part, then fail
            failed.append(f"{name}: {type(exc).__name__}: {exc}")
            out(f"  {name}: FAILED {type(exc).__name__}: {exc}")
            continue
        out(f"  {name}: {time.perf_counter() - t:.1f} s")
    total = kc.stats()
    if cli:
        with tempfile.TemporaryDirectory(prefix="strainbeam_precompile_") as tmp:
            runs = _cli_runs(tmp)
            done, stats, err = _cli(runs, tmp)
            for k, v in stats.items():
                total[k] = total[k] + v
            for cmd, code, secs in done:
                out(f"  strainbeam {cmd}: {secs:.1f} s"
                    + (f", FAILED (exit {code})" if code else ""))
                if code:
                    failed.append(f"strainbeam {cmd}: exit {code}")
            if len(done) < len(runs) or not stats:
                tail = err.strip().splitlines()[-3:]
                failed.append(f"strainbeam {runs[len(done)][0] if len(done) < len(runs) else ''}: "
                              f"the CLI process stopped: {tail}")
                out(f"  strainbeam: FAILED {tail}")
    return {**total, "failed": failed, "seconds": time.perf_counter() - t0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m strainbeam_ros.node.precompile",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default=",".join(PARTS),
                    help=f"comma-separated warm-up parts (default all: {','.join(PARTS)})")
    ap.add_argument("--no-cli", action="store_true", help="skip the command-line runs")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 if any kernel had to be compiled (none after a complete "
                         "precompile)")
    a = ap.parse_args(argv)
    os.environ.setdefault("STRAINBEAM_PRECOMPILING", "1")   # compiling is the point: no log line
    parts = [p for p in a.parts.split(",") if p]
    bad = sorted(set(parts) - set(PARTS))
    if bad:
        ap.error(f"unknown part(s) {bad}; known: {list(PARTS)}")
    writable = os.access(os.path.dirname(kc.CACHE_DIR), os.W_OK)
    print(f"precompiling the numba kernels into "
          f"{kc.CACHE_DIR if writable else kc.user_cache_dir()}")
    r = precompile(parts, cli=not a.no_cli)
    print(f"precompile: {r['seconds']:.1f} s; {r['compiled']} kernel "
          f"signature(s) compiled, {r['package']} loaded from the package cache, "
          f"{r['user']} from the user cache; saved {r['saved_package']} to the package "
          f"cache, {r['saved_user']} to the user cache")
    if r["failed"]:
        print("precompile: failed parts:\n  " + "\n  ".join(r["failed"]), file=sys.stderr)
        return 1
    if a.check and r["compiled"]:
        print(f"precompile --check: compiled {r['compiled_names']}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
