#!/usr/bin/env python3
"""Every issue-18 target in one run: this checkout against a reference.

One command that measures each real-time target of issue 18 for this
checkout and for a reference checkout in the same run (so both figures come
from the same machine state) and prints one table: target | this checkout |
reference | target value | met?, with the machine described
(bench/_machine.py).  It measures nothing itself: every figure comes from
the per-topic bench script that owns it, run as a subprocess with its JSON
output (``--json``) and ``--root DIR`` (the package imported from DIR) or
the script's own ``--reference DIR``; this file only picks the figures out
of those JSON documents and compares them with the targets.

Figures (``--only`` takes these names, comma-separated):

* ``table1``: the Table 1 beam, 20 elements, dt 1 ms, time per step
  (bench.py ``rows[n=20].step1``); target <= 0.05 ms.
* ``sharpy``: SHARPy 2.4 per step / ours per step on the same beam
  (bench_sharpy.py, the xbeam call alone against our dead-load step:
  ``sharpy[elements=20].ratio_xbeam_dead``); target >= 150.  Needs SHARPy
  (``--sharpy DIR`` or ``SHARPY_DIR``), else "not measured".
* ``wing1k``: wing_node on the flying wing at 1 kHz, dt 1 ms, with poses,
  root_wrench/*, imu/* and gauges subscribed (bench_ros.py ``--only one
  --consume flight``): ticks overrun [%], quiet (target <= 0.1 %) and with
  one busy process beside (``wing1k_busy``, reported, no target).
* ``aircraft250``: the one-node aircraft (hale_aircraft.yaml) at 250 Hz, its
  flight outputs subscribed (bench_ros.py ``--only aircraft``): overruns
  (target <= 0.1 %) and tick p99 (target <= 2 ms, half the period).
* ``free100``: the free-flying aircraft at 100 Hz, every output consumed
  (bench_free_node.py ``--only free``, the node core): overruns (<= 0.1 %)
  and tick p99 (<= 5 ms).
* ``growth``: Table 1 beam at 50..400 elements (bench.py growth rows): the
  200-element real-time factor at dt 2.5 ms (target >= 3) and the cost
  exponent over 50..400 (the larger of dt 1 ms and dt 2.5 ms; <= 1.2).
* ``airtangent``: one tangent refresh of the flying wing
  (bench_aero.py ``parts.tangent``; target <= 0.5 ms).
* ``startup``: a fresh ``pip install`` and its first ``wing_node``
  (bench_startup.py): launch to the first message (target <= 5 s) and the
  largest tick of the run over the median (target <= 3).

The reference is ``--reference DIR`` or, by default, a temporary ``git
worktree add`` of ``--reference-rev`` (default 80c9aa2, the revision before
issue 18), removed afterwards.  ``--quick`` shortens every run (a smoke run:
the figures are then not the targets' conditions), ``--repeat`` is passed
to the scripts that take medians.  ``--write docs/performance.md``
regenerates the section between ``<!-- targets:begin -->`` and
``<!-- targets:end -->`` of that page from the measured figures (date,
machine, load average, commit hashes, the command).  A script that is
missing, fails or lacks a figure gives "n/a: <why>" in its rows; the run
goes on.

What is read from each script (its last stdout line that is a JSON object;
times in seconds unless named _ms):

* bench.py ``--json --table1-only --root DIR --elements ...``:
  ``rows[*].n, step1, step25, rtf25``;
* bench_sharpy.py ``--json --sharpy DIR --root DIR``:
  ``sharpy[elements=20].ratio_xbeam_dead`` (``ratio_xbeam_dead_cpu`` with
  ``--cpu-time``; and ``ratio_dead``, ``ours_dead_ms``);
* bench_aero.py ``--json --root DIR``: ``parts.tangent`` (and
  ``parts.iteration_blocks`` or ``parts.linear_blocks``);
* bench_free_node.py ``--json --root DIR --only free --ticks N``:
  ``free.overruns, free.ticks, free.p99_ms`` (and ``free.error``);
* bench_ros.py ``--only one,aircraft --consume flight --reference DIR
  --busy --aircraft-rates 250 --aircraft-recipes one``, with ``--json``
  when it has one: ``{"runs": [{"part": "one" | "aircraft", "rate",
  "checkout": "this" | "reference", "busy", "nodes": [{"ns", "ticks",
  "overruns", "tick_p99" [ms], ...}]}]}``; without ``--json`` its printed
  runs are read into that document (parse_ros_text);
* bench_startup.py ``--only cache,base --base REV``, with ``--json`` when it
  has one: ``{"installs": [{"key": "cache" | "base", "launches":
  [{"first", "p50" [ms], "max" [ms], ...}]}]}``; without, its printed
  launches are read into that document (parse_startup_text).

Usage:

    python3 bench/targets.py [--only table1,growth,...] [--quick] [--repeat 3]
                             [--reference DIR | --reference-rev REV]
                             [--sharpy DIR] [--write docs/performance.md]
                             [--json-out FILE]
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, ".."))
BEGIN, END = "<!-- targets:begin -->", "<!-- targets:end -->"
ALL = ("table1", "sharpy", "wing1k", "aircraft250", "free100", "growth", "airtangent",
       "startup")
GROWTH_N = (50, 100, 200, 400)


class NA(Exception):
    """A figure that could not be had: its message says why."""


# ------------------------------------------------------------ the targets
#: (key, figure group, label, unit, comparison, target value): one table row each
ROWS = [
    ("table1_step", "table1", "Table 1 beam, 20 elements, dt 1 ms: time per step", "ms",
     "<=", 0.05),
    ("sharpy_ratio", "sharpy", "SHARPy 2.4 per step / ours (Table 1 beam, 20 elements)",
     "x", ">=", 150.0),
    ("wing1k_overruns", "wing1k", "wing_node flying wing 1 kHz, flight topics subscribed: "
     "ticks overrun, quiet", "%", "<=", 0.1),
    ("wing1k_busy_overruns", "wing1k", "the same, one busy process beside", "%", None, None),
    ("aircraft250_overruns", "aircraft250", "one-node aircraft 250 Hz, flight outputs "
     "subscribed: ticks overrun", "%", "<=", 0.1),
    ("aircraft250_p99", "aircraft250", "one-node aircraft 250 Hz: tick p99", "ms", "<=", 2.0),
    ("free100_overruns", "free100", "free-flying aircraft 100 Hz, everything consumed: "
     "ticks overrun", "%", "<=", 0.1),
    ("free100_p99", "free100", "free-flying aircraft 100 Hz: tick p99", "ms", "<=", 5.0),
    ("growth_rtf200", "growth", "200 elements, dt 2.5 ms: real-time factor", "", ">=", 3.0),
    ("growth_exponent", "growth", "cost exponent over 50-400 elements", "", "<=", 1.2),
    ("airtangent_ms", "airtangent", "flying wing: one tangent refresh", "ms", "<=", 0.5),
    ("startup_first", "startup", "fresh install: launch to first wing_node message", "s",
     "<=", 5.0),
    ("startup_maxratio", "startup", "fresh install: largest tick / median tick", "", "<=", 3.0),
]


def na(groups, why):
    """{key: "n/a: why"} for every row of the figure groups ``groups``."""
    return {k: f"n/a: {why}" for k, g, *_ in ROWS if g in groups}


def met(value, op, target):
    """'yes' / 'no' / '' (no target or no figure)."""
    if op is None or not isinstance(value, (int, float)) or math.isnan(value):
        return ""
    return "yes" if (value <= target if op == "<=" else value >= target) else "no"


# ------------------------------------------------------------ subprocesses
def run_json(cmd, env=None, timeout=3600.0, cwd=None):
    """Run a bench script; its last stdout line that parses as a JSON object.
    Raises NA with the reason when it fails or prints none."""
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout,
                             cwd=cwd)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise NA(f"{os.path.basename(cmd[1])}: {type(e).__name__}") from None
    if res.returncode != 0:
        tail = (res.stderr.strip().splitlines() or res.stdout.strip().splitlines() or ["?"])[-1]
        raise NA(f"{os.path.basename(cmd[1])} exited {res.returncode}: {tail[:160]}")
    for line in reversed(res.stdout.strip().splitlines()):
        line = line.strip()
        if line.startswith("JSON "):
            line = line[5:]
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                continue
    raise NA(f"{os.path.basename(cmd[1])} printed no JSON"
             + (f" ({res.stdout.strip().splitlines()[-1][:160]})" if res.stdout.strip() else ""))


def run_text(cmd, env=None, timeout=7200.0):
    """Run a bench script that prints text only; its stdout."""
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise NA(f"{os.path.basename(cmd[1])}: {type(e).__name__}") from None
    if res.returncode != 0:
        tail = (res.stderr.strip().splitlines() or ["?"])[-1]
        raise NA(f"{os.path.basename(cmd[1])} exited {res.returncode}: {tail[:160]}")
    return res.stdout


def script(name):
    """Path of bench/<name> in this checkout; NA when absent."""
    path = os.path.join(HERE, name)
    if not os.path.isfile(path):
        raise NA(f"bench/{name} not in this checkout")
    return path


def takes(path, option):
    """Whether the script at path parses ``option`` (read from its source)."""
    with open(path) as fh:
        return f'"{option}"' in fh.read()


def env_for(root):
    """This environment with one BLAS thread and ``root`` first on PYTHONPATH."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               PYTHONUNBUFFERED="1")
    env["PYTHONPATH"] = os.pathsep.join(
        [root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


# ------------------------------------------------------------ text fallbacks
# bench_ros.py and bench_startup.py print text only (no --json yet): their
# lines are read here into the JSON documents those scripts are expected to
# print with --json (see ros_figures / startup_figures), so one extractor
# serves both.
_ROS_COND = re.compile(r"^ (this checkout|reference)\b.*, (quiet|one busy process beside):\s*$")
_ROS_NODE = re.compile(r"^  (\S*): (\d+) ticks, simulated ([\d.]+) s in ([\d.]+) s wall.*?"
                       r"overruns (\d+) \(([\d.]+) % of ticks\), skipped periods (\d+)")
_ROS_TICK = re.compile(r"^\s+tick time median ([\d.]+) p99 ([\d.]+) max ([\d.]+) ms")
_ROS_PART = re.compile(r"^(one wing_node|three wing_nodes|one node, hale_aircraft\.yaml|"
                       r"three nodes \(deprecated recipe\)):(?: rate_hz ([\d.]+))?")


def parse_ros_text(text):
    """bench_ros.py's printed runs as {"runs": [{"part", "rate", "checkout",
    "busy", "nodes": [{"ns", "ticks", "overruns", "tick_p50", "tick_p99",
    "tick_max", ...}]}]} (times in ms)."""
    runs, part, rate, cur = [], None, None, None
    for line in text.splitlines():
        m = _ROS_PART.match(line)
        if m:
            part = {"one wing_node": "one", "three wing_nodes": "three"}.get(
                m.group(1), "aircraft" if m.group(1).startswith("one node") else "aircraft3")
            rate = float(m.group(2)) if m.group(2) else (1000.0 if part == "one" else 250.0)
            continue
        m = _ROS_COND.match(line)
        if m:
            cur = dict(part=part, rate=rate, checkout="this" if m.group(1) == "this checkout"
                       else "reference", busy=m.group(2) != "quiet", nodes=[])
            runs.append(cur)
            continue
        m = _ROS_NODE.match(line)
        if m and cur is not None:
            cur["nodes"].append(dict(ns=m.group(1), ticks=int(m.group(2)),
                                     sim=float(m.group(3)), wall=float(m.group(4)),
                                     overruns=int(m.group(5)), skipped=int(m.group(7))))
            continue
        m = _ROS_TICK.match(line)
        if m and cur is not None and cur["nodes"]:
            cur["nodes"][-1].update(tick_p50=float(m.group(1)), tick_p99=float(m.group(2)),
                                    tick_max=float(m.group(3)))
    return {"runs": runs}


_SU_HEAD = re.compile(r"^(this revision, shipped cache|this revision, no cache.*|"
                      r"previous revision \S+): wing_node")
_SU_LAUNCH = re.compile(r"^  launch (\d+): first strain message ([\d.nai]+) s after launch; "
                        r"(?:tick median ([\d.]+) ms, max ([\d.]+) ms .*?p99 ([\d.]+) ms; "
                        r"(\d+) ticks)?")


def parse_startup_text(text):
    """bench_startup.py's printed launches as {"installs": [{"key": "cache" |
    "nocache" | "base", "launches": [{"first" [s], "p50", "max", "p99" [ms],
    "ticks"}]}]}."""
    installs, cur = [], None
    for line in text.splitlines():
        m = _SU_HEAD.match(line)
        if m:
            head = m.group(1)
            key = ("cache" if "shipped" in head else "nocache" if "no cache" in head
                   else "base")
            cur = dict(key=key, launches=[])
            installs.append(cur)
            continue
        m = _SU_LAUNCH.match(line)
        if m and cur is not None:
            r = dict(first=float(m.group(2)))
            if m.group(3):
                r.update(p50=float(m.group(3)), max=float(m.group(4)), p99=float(m.group(5)),
                         ticks=int(m.group(6)))
            cur["launches"].append(r)
    return {"installs": installs}


# ------------------------------------------------------------ the figures
# Each *_figures function returns {"this": {key: value}, "ref": {key: value}}
# for the keys of its rows; a key it cannot fill is left out (then "n/a")
# and the reason goes to the notes.

def bench_py_figures(a, ref, groups, notes):
    """table1 and growth from one bench.py --json --table1-only run per checkout."""
    path = script("bench.py")
    elements = sorted(({20} if "table1" in groups else set())
                      | (set(GROWTH_N) if "growth" in groups else set()))
    out = {}
    for side, root in (("this", REPO), ("ref", ref)):
        cmd = [sys.executable, path, "--json", "--table1-only", "--root", root,
               "--elements", *map(str, elements), "--repeat", str(a.repeat),
               "--duration", "0.1" if a.quick else "0.5"]
        if a.cpu_time:
            cmd.append("--cpu-time")
        try:
            doc = run_json(cmd, env_for(root))
        except NA as e:
            out[side] = na(groups, e)
            continue
        out[side] = growth_from_rows(doc.get("rows", []), notes, side)
    return out


def fit_exponent(ns, ts):
    """Least-squares slope of log t against log n (bench.py's fit_exponent)."""
    xs, ys = [math.log(n) for n in ns], [math.log(t) for t in ts]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return (sum((x - mx) * (y - my) for x, y in zip(xs, ys))
            / sum((x - mx) ** 2 for x in xs))


def growth_from_rows(rows, notes, side):
    """The table1 and growth figures from bench.py's JSON rows."""
    by_n = {r.get("n"): r for r in rows}
    fig = {}
    if 20 in by_n and "step1" in by_n[20]:
        fig["table1_step"] = by_n[20]["step1"] * 1e3
    if 200 in by_n and "rtf25" in by_n[200]:
        fig["growth_rtf200"] = by_n[200]["rtf25"]
    g = [by_n[n] for n in GROWTH_N if n in by_n]
    if len(g) >= 2 and all("step1" in r and "step25" in r for r in g):
        ns = [r["n"] for r in g]
        p1 = fit_exponent(ns, [r["step1"] for r in g])
        p25 = fit_exponent(ns, [r["step25"] for r in g])
        fig["growth_exponent"] = max(p1, p25)
        notes.append(f"growth exponent ({side}): dt 1 ms {p1:.2f}, dt 2.5 ms {p25:.2f}; "
                     "the larger is the row's figure")
    return fig


def sharpy_figures(a, ref, notes):
    """bench_sharpy.py --json --root, per checkout."""
    path = script("bench_sharpy.py")
    sharpy = a.sharpy or os.environ.get("SHARPY_DIR")
    if not sharpy or not os.path.isfile(os.path.join(sharpy, "lib", "xbeam", "lib",
                                                     "libxbeam.so")):
        raise NA("not measured (SHARPy absent: --sharpy DIR or SHARPY_DIR)")
    out = {}
    for side, root in (("this", REPO), ("ref", ref)):
        cmd = [sys.executable, path, "--json", "--sharpy", sharpy, "--root", root,
               "--repeat", str(a.repeat), "--duration", "0.1" if a.quick else "0.5"]
        try:
            doc = run_json(cmd, env_for(root))
        except NA as e:
            out[side] = na({"sharpy"}, e)
            continue
        cases = [c for c in doc.get("sharpy", []) if c.get("elements") == 20]
        key = "ratio_xbeam_dead_cpu" if a.cpu_time else "ratio_xbeam_dead"
        other = "ratio_xbeam_dead" if a.cpu_time else "ratio_xbeam_dead_cpu"
        if cases and key in cases[0]:
            c = cases[0]
            out[side] = {"sharpy_ratio": c[key]}
            notes.append(f"SHARPy ({side}): xbeam call / ours {c[key]:.0f}x (the row, "
                         f"{'CPU' if a.cpu_time else 'wall'} time; "
                         f"{'wall' if a.cpu_time else 'CPU'} time "
                         f"{c.get(other, float('nan')):.0f}x), run() / ours "
                         f"{c.get('ratio_dead', float('nan')):.0f}x; ours "
                         f"{doc.get('ours_dead_ms', float('nan')):.4f} ms per step")
        else:
            out[side] = na({"sharpy"}, "bench_sharpy.py printed no "
                                       f"sharpy[elements=20].{key}")
    return out


def aero_figures(a, ref, notes):
    """bench_aero.py --json --root, per checkout: parts.tangent."""
    path = script("bench_aero.py")
    out = {}
    for side, root in (("this", REPO), ("ref", ref)):
        cmd = [sys.executable, path, "--json", "--root", root, "--repeat", str(a.repeat),
               "--duration", "0.1" if a.quick else "1.0"]
        try:
            doc = run_json(cmd, env_for(root))
        except NA as e:
            out[side] = na({"airtangent"}, e)
            continue
        parts = doc.get("parts", {})
        out[side] = {}
        if isinstance(parts.get("tangent"), (int, float)):
            out[side]["airtangent_ms"] = parts["tangent"] * 1e3
            name = "iteration_blocks" if parts.get("iteration_blocks") else "linear_blocks"
            air = parts.get(name)
            if isinstance(air, (int, float)):
                notes.append(f"tangent refresh ({side}): whole refresh "
                             f"{parts['tangent'] * 1e3:.3f} ms, its air part ({name}) "
                             f"{air * 1e3:.3f} ms")
        else:
            out[side] = na({"airtangent"}, "bench_aero.py printed no parts.tangent")
    return out


def free_figures(a, ref, notes):
    """bench_free_node.py --json --root --only free, per checkout."""
    path = script("bench_free_node.py")
    if not takes(path, "--json"):
        raise NA("bench_free_node.py has no --json")
    out = {}
    for side, root in (("this", REPO), ("ref", ref)):
        cmd = [sys.executable, path, "--json", "--root", root, "--only", "free",
               "--ticks", "100" if a.quick else str(max(1000, 1000 * a.repeat))]
        try:
            doc = run_json(cmd, env_for(root))
        except NA as e:
            out[side] = na({"free100"}, e)
            continue
        r = doc.get("free", {})
        out[side] = {}
        if "overruns" in r and r.get("ticks"):
            out[side]["free100_overruns"] = 100.0 * r["overruns"] / r["ticks"]
        if "p99_ms" in r:
            out[side]["free100_p99"] = r["p99_ms"]
        if r.get("error"):
            notes.append(f"free flight ({side}): solver error {r['error']}")
        out[side] = {**na({"free100"}, "bench_free_node.py printed no free.overruns, "
                             "free.ticks / free.p99_ms"), **out[side]}
    return out


def ros_figures(a, ref, groups, notes):
    """bench_ros.py --reference REF (both checkouts in one call, each run
    right after the same run of the other): the 1 kHz wing with the flight
    topics consumed (quiet and --busy) and the one-node aircraft at 250 Hz."""
    path = script("bench_ros.py")
    parts = [p for p, g in (("one", "wing1k"), ("aircraft", "aircraft250")) if g in groups]
    secs = "3" if a.quick else "60"
    cmd = [sys.executable, path, "--only", ",".join(parts), "--consume", "flight",
           "--seconds", secs, "--aircraft-rates", "250", "--aircraft-recipes", "one",
           "--aircraft-seconds", "3" if a.quick else "60", "--reference", ref, "--busy"]
    env = env_for(REPO)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if takes(path, "--json"):
        doc = run_json(cmd + ["--json"], env, timeout=7200.0)
    else:
        notes.append("bench_ros.py has no --json: figures read from its printed text")
        doc = parse_ros_text(run_text(cmd, env))
    return ros_from_doc(doc, notes)


def ros_from_doc(doc, notes):
    out = {"this": {}, "ref": {}}
    for r in doc.get("runs", []):
        side = "this" if r.get("checkout") == "this" else "ref"
        nodes = [n for n in r.get("nodes", []) if n.get("ticks")]
        if not nodes:
            notes.append(f"bench_ros.py {r.get('part')} ({side}"
                         f"{', busy' if r.get('busy') else ''}): no node summary")
            key = {("one", False): "wing1k_overruns", ("one", True): "wing1k_busy_overruns",
                   ("aircraft", False): "aircraft250_overruns"}.get(
                       (r.get("part"), bool(r.get("busy"))))
            if key:
                out[side].setdefault(key, "n/a: no node summary (see bench_ros.py's log)")
            continue
        n = nodes[0]
        pct = 100.0 * n["overruns"] / n["ticks"]
        if r.get("part") == "one":
            out[side]["wing1k_busy_overruns" if r.get("busy") else "wing1k_overruns"] = pct
        elif r.get("part") == "aircraft" and float(r.get("rate") or 0) == 250.0:
            if r.get("busy"):
                notes.append(f"aircraft 250 Hz ({side}), one busy process beside: "
                             f"{pct:.2f} % overruns, p99 {n.get('tick_p99', float('nan')):.2f} ms")
            else:
                out[side]["aircraft250_overruns"] = pct
                if "tick_p99" in n:
                    out[side]["aircraft250_p99"] = n["tick_p99"]
    return out


def startup_figures(a, ref_rev, notes):
    """bench_startup.py --only cache,base --base REV: the first launch of
    this revision's install (shipped kernel cache) and of the reference's."""
    path = script("bench_startup.py")
    cmd = [sys.executable, path, "--only", "cache,base", "--base", ref_rev,
           "--seconds", "5" if a.quick else "60", "--launches", "1" if a.quick else "2"]
    env = env_for(REPO)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if takes(path, "--json"):
        doc = run_json(cmd + ["--json"], env, timeout=7200.0)
    else:
        notes.append("bench_startup.py has no --json: figures read from its printed text")
        doc = parse_startup_text(run_text(cmd, env))
    return startup_from_doc(doc, notes)


def startup_from_doc(doc, notes):
    out = {"this": {}, "ref": {}}
    for inst in doc.get("installs", []):
        side = {"cache": "this", "base": "ref"}.get(inst.get("key"))
        if side is None or not inst.get("launches"):
            continue
        first = inst["launches"][0]                 # the first launch after the install
        if isinstance(first.get("first"), (int, float)) and not math.isnan(first["first"]):
            out[side]["startup_first"] = first["first"]
        if first.get("p50"):
            out[side]["startup_maxratio"] = first["max"] / first["p50"]
        else:
            out[side]["startup_maxratio"] = "n/a: no exit summary of the first launch"
    return out


# ------------------------------------------------------------ the run
def revision(repo):
    """Short commit of ``repo``, ``+changes`` when its tracked files differ."""
    try:
        rev = subprocess.run(["git", "-C", repo, "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=20).stdout.strip()
        dirty = subprocess.run(["git", "-C", repo, "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=20).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "?"
    return (rev or "?") + ("+changes" if dirty else "")


def machine_line():
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))   # bench/_machine.py
    from _machine import machine
    m = machine()
    load = "?" if m["load"] is None else f"{m['load']:.2f}"
    return (f"{m['cpu']}, {m['cores']} cores, load average {load}, BLAS {m['blas']} "
            f"(OPENBLAS_NUM_THREADS=1), python {m['python']}, numpy {m['numpy']}, "
            f"numba {m['numba']}"), m


def warm_up(ref, groups, notes):
    """Short untimed runs of bench.py (Table 1 beam, 20 elements: the
    articulated path its own warm-up at 10 elements does not reach) and
    bench_free_node.py (the flying wing and the free aircraft through
    WingSim) in each checkout, so that no timed figure includes a first
    compile of numba kernels into a fresh checkout's cache (the start-up
    figure measures that, on its own installs)."""
    t = time.monotonic()
    runs = []
    if groups - {"startup", "sharpy"}:
        runs.append(("bench.py", ["--json", "--table1-only", "--elements", "20",
                                  "--duration", "0.01", "--repeat", "1"]))
    if groups & {"wing1k", "aircraft250", "free100", "airtangent"}:
        runs.append(("bench_free_node.py", ["--json", "--ticks", "3"]))
    for name, args in runs:
        for side, root in (("this", REPO), ("ref", ref)):
            try:
                run_json([sys.executable, script(name), *args, "--root", root], env_for(root))
            except NA as e:
                notes.append(f"warm-up {name} ({side}): {e}")
    if runs:
        print(f"  [{time.monotonic() - t:5.0f} s] warm-up ({', '.join(n for n, _ in runs)} "
              "in each checkout, untimed)", flush=True)


def measure(a, ref, ref_rev):
    """{"this": {...}, "ref": {...}, "why": {key: reason}, "notes": [...]}."""
    groups = set(a.only)
    fig = {"this": {}, "ref": {}}
    why, notes = {}, []

    def gather(keys_groups, f, *args):
        t = time.monotonic()
        try:
            got = f(*args)
        except NA as e:
            got = {}
            for k, g, *_ in ROWS:
                if g in keys_groups:
                    why[k] = str(e)
        except Exception as e:                       # never end the run on one script
            got = {}
            for k, g, *_ in ROWS:
                if g in keys_groups:
                    why[k] = f"{type(e).__name__}: {str(e)[:160]}"
        for side in ("this", "ref"):
            fig[side].update(got.get(side, {}))
        # progress: the figures as they come (a long run stopped early says something)
        for k, g, label, unit, *_ in ROWS:
            if g in keys_groups:
                print(f"  [{time.monotonic() - t:5.0f} s] {label}: this "
                      + ", reference ".join(cell(fig[side].get(k), unit, why.get(k))
                                            for side in ("this", "ref")), flush=True)

    t0 = time.monotonic()
    warm_up(ref, groups, notes)
    # solver figures first (they also load each checkout's compiled kernels
    # before the node runs start)
    if groups & {"table1", "growth"}:
        gather(groups & {"table1", "growth"}, bench_py_figures, a, ref, groups, notes)
    if "airtangent" in groups:
        gather({"airtangent"}, aero_figures, a, ref, notes)
    if "free100" in groups:
        gather({"free100"}, free_figures, a, ref, notes)
    if "sharpy" in groups:
        gather({"sharpy"}, sharpy_figures, a, ref, notes)
    if groups & {"wing1k", "aircraft250"}:
        gather(groups & {"wing1k", "aircraft250"}, ros_figures, a, ref, groups, notes)
    if "startup" in groups:
        gather({"startup"}, startup_figures, a, ref_rev, notes)
    return dict(fig, why=why, notes=notes, seconds=time.monotonic() - t0)


def fmt(v, unit):
    if not isinstance(v, (int, float)) or math.isnan(v):
        return None
    s = f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"
    return s + (f" {unit}" if unit and unit != "x" else "x" if unit == "x" else "")


def cell(value, unit, why):
    """A figure, its "n/a: ..." string, or "n/a: <why>" (the group failed)."""
    if isinstance(value, (int, float)) and not math.isnan(value):
        return fmt(value, unit)
    if isinstance(value, str):
        return value
    return f"n/a: {why or 'not printed'}"


def table(res, only, this_rev, ref_rev):
    """The rows of the measured groups: [(target, this, ref, target value, met)]."""
    rows = []
    for key, group, label, unit, op, target in ROWS:
        if group not in only:
            continue
        why = res["why"].get(key)
        this, ref = (cell(res[side].get(key), unit, why) for side in ("this", "ref"))
        tv = f"{op} {fmt(target, unit)}" if op else "(reported)"
        rows.append((label, this, ref, tv, met(res["this"].get(key), op, target)))
    return rows


def print_table(rows, this_rev, ref_rev):
    heads = ("target", f"this checkout {this_rev}", f"reference {ref_rev}", "target value",
             "met?")
    w = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
         for i, h in enumerate(heads)]
    line = " | ".join(h.ljust(w[i]) for i, h in enumerate(heads))
    print(line)
    print("-" * len(line))
    for r in rows:
        print(" | ".join(c.ljust(w[i]) for i, c in enumerate(r)))


def section(rows, res, this_rev, ref_rev, mline, command, when):
    """The Markdown of the generated section (between the markers)."""
    out = [BEGIN,
           f"Generated by `{command}` on {when} (this checkout {this_rev}, reference "
           f"{ref_rev}, both measured in the same run; {res['seconds'] / 60:.0f} min). "
           f"Machine: {mline}. Each figure comes from the bench script named in "
           "`bench/targets.py`; \"n/a\" says why a figure is missing."
           + (" A `--quick` smoke run: short runs, not the targets' durations."
              if "--quick" in command else ""),
           "",
           f"| target | this checkout ({this_rev}) | reference ({ref_rev}) | target | met |",
           "|---|---|---|---|---|"]
    for r in rows:
        out.append("| " + " | ".join(c.replace("|", "/") for c in r) + " |")
    if res["notes"]:
        out.append("")
        out += [f"* {n}" for n in res["notes"]]
    out.append(END)
    return scrub("\n".join(out))


def scrub(text):
    """``text`` with absolute paths cut to their last component (a generated
    page names no directory of the machine it ran on)."""
    return re.sub(r"(?<![\w.])/(?:[\w.+-]+/)+([\w.+-]+)", r"\1", text)


def rewrite(text, new_section):
    """``text`` with the part from BEGIN to END (markers included) replaced
    by ``new_section``; everything else untouched.  ValueError when the
    markers are missing or out of order."""
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        raise ValueError(f"no {BEGIN} ... {END} in the page")
    return text[:i] + new_section + text[j + len(END):]


def reference_checkout(a, stack):
    """(directory, commit) of the reference: --reference DIR, or a temporary
    worktree of --reference-rev (removed at the end via ``stack``)."""
    if a.reference:
        d = os.path.abspath(a.reference)
        return d, revision(d)
    d = tempfile.mkdtemp(prefix="targets-ref-")
    os.rmdir(d)
    subprocess.run(["git", "-C", REPO, "worktree", "add", "--detach", d, a.reference_rev],
                   check=True, capture_output=True, text=True)
    stack.append(lambda: subprocess.run(["git", "-C", REPO, "worktree", "remove", "--force", d],
                                        capture_output=True, text=True))
    return d, revision(d)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default=",".join(ALL),
                    help=f"comma-separated figures among {','.join(ALL)}")
    ap.add_argument("--quick", action="store_true",
                    help="short runs (smoke test; not the targets' durations)")
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the median figures")
    ap.add_argument("--reference", default=None, help="checkout of the reference revision")
    ap.add_argument("--reference-rev", default="80c9aa2",
                    help="revision of the temporary reference worktree (without --reference)")
    ap.add_argument("--sharpy", default=None, help="SHARPy 2.4 tree (default $SHARPY_DIR)")
    ap.add_argument("--cpu-time", action="store_true",
                    help="bench.py figures in thread CPU time instead of wall time, and "
                         "the SHARPy ratio in CPU time")
    ap.add_argument("--write", default=None, metavar="PAGE",
                    help="regenerate the targets section of PAGE (docs/performance.md)")
    ap.add_argument("--json-out", default=None, help="also write the figures as JSON here")
    a = ap.parse_args(argv)
    a.only = [g for g in a.only.split(",") if g]
    bad = [g for g in a.only if g not in ALL]
    if bad:
        ap.error(f"unknown figures {bad}; choose among {list(ALL)}")
    if a.quick:
        a.repeat = min(a.repeat, 1)
    if a.write:                                 # before half an hour of measuring
        try:
            with open(a.write) as fh:
                rewrite(fh.read(), "")
        except (OSError, ValueError) as e:
            ap.error(f"--write {a.write}: {e}")
    mline, _ = machine_line()
    this_rev = revision(REPO)
    stack = []
    try:
        try:
            ref, ref_rev = reference_checkout(a, stack)
        except subprocess.CalledProcessError as e:
            ap.error(f"git worktree add of {a.reference_rev}: {e.stderr.strip()}")
        print(f"bench/targets.py: {mline}")
        print(f"this checkout {this_rev}, reference {ref_rev}; figures: {', '.join(a.only)}"
              f"{' (--quick: short runs, not the targets conditions)' if a.quick else ''}")
        when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        res = measure(a, ref, ref_rev.split("+")[0])
    finally:
        for f in reversed(stack):
            f()
    rows = table(res, a.only, this_rev, ref_rev)
    _, m_end = machine_line()
    load_end = "?" if m_end["load"] is None else f"{m_end['load']:.2f}"
    print(f"load average at the end: {load_end}")
    mline = f"{mline} (at the start; {load_end} at the end)"
    print()
    print_table(rows, this_rev, ref_rev)
    for n in res["notes"]:
        print(f"  note: {n}")
    if a.json_out:
        with open(a.json_out, "w") as fh:
            json.dump(dict(res, this_rev=this_rev, ref_rev=ref_rev, machine=mline), fh,
                      indent=1)
    if a.write:
        cmd = "python3 bench/targets.py " + " ".join(
            x for x in (f"--only {','.join(a.only)}" if list(a.only) != list(ALL) else "",
                        "--quick" if a.quick else "", f"--repeat {a.repeat}",
                        "--cpu-time" if a.cpu_time else "",
                        f"--reference-rev {a.reference_rev}" if not a.reference else
                        "--reference <checkout>", f"--write {a.write}") if x)
        with open(a.write) as fh:
            text = fh.read()
        with open(a.write, "w") as fh:
            fh.write(rewrite(text, section(rows, res, this_rev, ref_rev, mline, cmd, when)))
        print(f"wrote the targets section of {a.write}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
