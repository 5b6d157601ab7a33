#!/usr/bin/env python3
"""Start-up of a freshly installed wing_node: printed figures only (no
pass/fail), the machine described as bench/bench_ros.py does.

Three installs, each ``pip install --no-deps --prefix <tmp>`` of a clean
copy of the package files (as test/test_colcon.py copies them), in this one
run:

* ``shipped cache``: this revision; its build compiles the numba kernels
  into the wheel (setup.py build_py -> python -m strainbeam_ros.node.precompile;
  the precompile time is the build's own printed figure);
* ``no cache``: this revision with ``STRAINBEAM_PRECOMPILE=0``;
* ``80c9aa2`` (``--base``): the previous revision (``git archive``), whose
  kernels compile at their first call.

Each install is made read-only (``chmod -R a-w``; a root user is not
stopped by it) and its ``wing_node`` launched ``--launches`` times (default
2: the first launch after the install, then a second one) on the default
wing (``config/hale_wing.yaml``, default parameters: 100 Hz, dt 2.5 ms) with
an empty user cache (``NUMBA_CACHE_DIR``, a new directory per install) and
``stop_after`` ``--seconds`` (default 60) simulated seconds.  Printed per
launch: launch -> first ``strain`` message received by this process, the
node's kernel line (``numba kernels: ...``, this revision), and from its
exit summary the tick time median and max and max/median (the issue's
target: first tick within 5 s, no tick over 3x the median).

Usage:  python3 bench/bench_startup.py [--seconds 60] [--launches 2]
            [--base 80c9aa2] [--only cache,nocache,base]
"""

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, ".."))
sys.path.insert(0, HERE)

from bench_ros import SUMMARY, Probe, machine  # noqa: E402

PACKAGE_FILES = ["package.xml", "setup.py", "setup.cfg", "LICENSE", "resource",
                 "strainbeam_ros", "config", "launch"]


def copy_checkout(dest):
    """The files a build needs from this checkout (no caches, no tests)."""
    os.makedirs(dest)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "*.rrd",
                                    "_numba_cache")
    for name in PACKAGE_FILES:
        src = os.path.join(REPO, name)
        if os.path.isdir(src):
            shutil.copytree(src, os.path.join(dest, name), ignore=ignore)
        else:
            shutil.copy2(src, os.path.join(dest, name))
    return dest


def archive(rev, dest):
    """``git archive rev`` of this repository, unpacked into dest."""
    os.makedirs(dest)
    tar = subprocess.run(["git", "-C", REPO, "archive", rev], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", dest], input=tar.stdout, check=True)
    return dest


def pip_install(src, prefix, extra_env=None):
    """Install src into prefix; (wall seconds, the build's precompile line)."""
    env = dict(os.environ)
    env.update(extra_env or {})
    t = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-I", "-v",
                        "--no-cache-dir", "--disable-pip-version-check", "--prefix", prefix,
                        src], capture_output=True, text=True, env=env, cwd=os.path.dirname(src))
    dt = time.monotonic() - t
    if r.returncode != 0:
        raise RuntimeError(f"pip install {src} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    line = [x.strip() for x in (r.stdout + "\n" + r.stderr).splitlines()
            if x.strip().startswith("precompile: ")]
    return dt, (line[-1] if line else "")


def make_read_only(root):
    for d, dirs, files in os.walk(root):
        for n in files + dirs:
            p = os.path.join(d, n)
            if not os.path.islink(p):
                os.chmod(p, os.stat(p).st_mode & ~0o222)
    os.chmod(root, os.stat(root).st_mode & ~0o222)


def make_writable(root):
    for d, dirs, files in os.walk(root):
        os.chmod(d, os.stat(d).st_mode | 0o200)
        for n in files:
            p = os.path.join(d, n)
            if not os.path.islink(p):
                os.chmod(p, os.stat(p).st_mode | 0o200)


def launch(probe, prefix, user_cache, seconds, log_path):
    """One wing_node from the install; returns a dict of figures."""
    site = next(os.path.join(prefix, "lib", d, "site-packages")
                for d in os.listdir(os.path.join(prefix, "lib")) if d.startswith("python"))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([site] + [
        p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and REPO not in p])
    env["NUMBA_CACHE_DIR"] = user_cache
    env["STRAINBEAM_ROS_SHARE"] = os.path.join(prefix, "share", "strainbeam_ros")
    env["PYTHONUNBUFFERED"] = "1"
    cmd = [sys.executable, "-m", "strainbeam_ros.node.wing_node", "--ros-args",
           "-p", f"stop_after:={float(seconds)!r}"]
    with open(log_path, "w") as fh:
        class P:                                  # what Probe.first_message reads
            pass
        p = P()
        p.t_launch = time.monotonic()
        p.proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env,
                                  cwd=tempfile.gettempdir())
        p.log = lambda: open(log_path).read()
        first = probe.first_message("strain", p, timeout=600.0)
        deadline = time.monotonic() + 10.0 * seconds + 600.0
        while p.proc.poll() is None and time.monotonic() < deadline:
            probe.spin_for(0.2)
        if p.proc.poll() is None:
            p.proc.send_signal(signal.SIGINT)
            p.proc.wait(30)
    log = open(log_path).read()
    m = SUMMARY.search(log)
    k = re.search(r"numba kernels: [^\n]*", log)
    out = {"first": first, "kernels": k.group(0) if k else "", "log": log_path}
    if m:
        out.update(ticks=int(m.group(1)), wall=float(m.group(3)), p50=float(m.group(7)),
                   p99=float(m.group(8)), max=float(m.group(9)))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per launch")
    ap.add_argument("--launches", type=int, default=2)
    ap.add_argument("--base", default="80c9aa2", help="the previous revision to compare with")
    ap.add_argument("--only", default="cache,nocache,base")
    a = ap.parse_args()
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(90 + os.getpid() % 10))
    if not os.environ.get("ROS_HOME"):
        os.environ["ROS_HOME"] = tempfile.mkdtemp(prefix="bench_startup_home_")
    work = tempfile.mkdtemp(prefix="bench_startup_")
    print(f"bench_startup: {machine()}; ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}; work in "
          f"{work}")
    variants = [("cache", "this revision, shipped cache", None, {}),
                ("nocache", "this revision, no cache (STRAINBEAM_PRECOMPILE=0)", None,
                 {"STRAINBEAM_PRECOMPILE": "0"}),
                ("base", f"previous revision {a.base}", a.base, {})]
    variants = [v for v in variants if v[0] in a.only.split(",")]
    installs, took = [], {}
    for key, label, rev, env in variants:
        src = os.path.join(work, key, "src")
        if rev:
            archive(rev, src)
        else:
            copy_checkout(src)
        prefix = os.path.join(work, key, "prefix")
        dt, pre = pip_install(src, prefix, env)
        took[key] = dt
        print(f"{label}: pip install {dt:.1f} s" + (f" (the build's {pre})" if pre else ""))
        make_read_only(prefix)
        installs.append((key, label, prefix))
    if "cache" in took and "nocache" in took:
        print(f"precompile at build time: {took['cache'] - took['nocache']:.1f} s "
              "(the two installs' difference)")
    probe = Probe()
    try:
        for key, label, prefix in installs:
            user = os.path.join(work, key, "user_cache")
            os.makedirs(user)
            print(f"{label}: wing_node, default wing, {a.seconds:g} s simulated, empty user cache "
                  "at the first launch")
            for i in range(a.launches):
                r = launch(probe, prefix, user, a.seconds,
                           os.path.join(work, key, f"wing_node_{i}.log"))
                fig = (f"tick median {r['p50']:.2f} ms, max {r['max']:.1f} ms "
                       f"({r['max'] / r['p50']:.1f}x the median), p99 {r['p99']:.2f} ms; "
                       f"{r['ticks']} ticks in {r['wall']:.1f} s wall" if "p50" in r
                       else f"no exit summary (see {r['log']})")
                print(f"  launch {i + 1}: first strain message {r['first']:.2f} s after launch; "
                      f"{fig}" + (f"; {r['kernels']}" if r["kernels"] else ""))
    finally:
        probe.close()
        for _, _, prefix in installs:
            make_writable(prefix)


if __name__ == "__main__":
    main()
