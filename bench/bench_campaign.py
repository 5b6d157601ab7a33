#!/usr/bin/env python3
"""Throughput of load campaigns on Dask: printed figures only (no pass/fail).

The case: a transient of the Su & Cesnik Table 1 cantilever
(config/paper_table1.yaml, 20 elements) under a stepped tip force, its
duration calibrated so that one case takes about ``--case-s`` seconds
(default 1 s) in this process.  Figures:

* the case time in this process (the library alone, median of 3);
* cases per hour on a Dask LocalCluster of 1 and 2 worker processes and
  of ``--processes`` (default 4) processes, from the first submission to
  the last result (cluster start-up excluded, printed apart), and the
  per-case overhead ``wall x workers / cases - case time`` (scheduler,
  pickling, model build, journal and Parquet writes) against the case
  time; on a 2-core machine more processes than cores only time-share;
* the fixed cost of a case: 40 static cases of a few milliseconds on one
  worker, the wall time per case beyond the case itself;
* with ``--long N`` (e.g. 1000): an N-case campaign of short cases on 2
  workers, the driver's and workers' resident memory (RSS) sampled every
  N/10 cases (flat = no leak per case).

Usage:
    python3 bench/bench_campaign.py [--case-s 1.0] [--cases 12] [--processes 4]
                                    [--long 1000]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import yaml  # noqa: E402

from strainbeam_ros.campaign.cases import expand_cases  # noqa: E402
from strainbeam_ros.campaign.driver import run_campaign  # noqa: E402
from strainbeam_ros.campaign.runner import run_case_safe  # noqa: E402
from strainbeam_ros.campaign.spec import load_campaign  # noqa: E402

REPO = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def write_campaign(tmp, duration, n_cases, dt=0.001, series=False):
    loads = {"point_loads": [{"station": "tip", "force": [0.0, 5.0, 1.0], "frame": "body",
                              "signal": {"type": "step", "t0": 0.0}}]}
    with open(os.path.join(tmp, "loads.yaml"), "w") as fh:
        yaml.safe_dump(loads, fh)
    doc = {"model": os.path.join(REPO, "config", "paper_table1.yaml"), "loads": "loads.yaml",
           "analysis": {"type": "transient", "duration": duration, "dt": dt},
           "matrix": {"F_z": {"path": "loads.point_loads[0].force[2]",
                              "values": [0.5 + 0.25 * i for i in range(n_cases)]}},
           "outputs": {"series": series}}
    path = os.path.join(tmp, f"c_{n_cases}_{duration:g}.yaml")
    with open(path, "w") as fh:
        yaml.safe_dump(doc, fh)
    return load_campaign(path)


def write_static(tmp, n_cases):
    """A static campaign of n_cases tip forces on the Table 1 cantilever."""
    loads = {"point_loads": [{"station": "tip", "force": [0.0, 5.0, 1.0]}]}
    with open(os.path.join(tmp, "sloads.yaml"), "w") as fh:
        yaml.safe_dump(loads, fh)
    doc = {"model": os.path.join(REPO, "config", "paper_table1.yaml"), "loads": "sloads.yaml",
           "analysis": {"type": "static"},
           "matrix": {"F_z": {"path": "loads.point_loads[0].force[2]",
                              "values": [0.5 + 0.25 * i for i in range(n_cases)]}}}
    path = os.path.join(tmp, "static.yaml")
    with open(path, "w") as fh:
        yaml.safe_dump(doc, fh)
    return load_campaign(path)


def case_time(camp, repeat=3):
    c = expand_cases(camp)[0]
    run_case_safe(camp, c)                       # warm (numba cache, imports)
    return statistics.median(run_case_safe(camp, c)["wall_s"] for _ in range(repeat))


def rss_mb(pid=None):
    import psutil
    return psutil.Process(pid).memory_info().rss / 2 ** 20


def _rss(_=None):
    import psutil
    return psutil.Process().memory_info().rss / 2 ** 20


def timed_run(camp, out, workers, on_result=None):
    """(summary, wall from first submission to last result [s], cluster
    start-up [s], client)."""
    import distributed
    from strainbeam_ros.campaign.driver import local_cluster

    t0 = time.monotonic()
    cluster = local_cluster(workers, dashboard=None)
    client = distributed.Client(cluster)
    marks = {}
    try:
        s = run_campaign(camp, out, client=client, on_start=lambda info: marks.update(
            start=time.monotonic()), on_result=(lambda *a: on_result(client, *a))
            if on_result else None)
        return s, time.monotonic() - marks["start"], marks["start"] - t0
    finally:
        client.close()
        cluster.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case-s", type=float, default=1.0, help="target case time [s]")
    ap.add_argument("--cases", type=int, default=12, help="cases per throughput run")
    ap.add_argument("--processes", type=int, default=4, help="the 'several processes' run")
    ap.add_argument("--long", type=int, default=0, help="cases of the memory run (0: skip)")
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}, Python {platform.python_version()}")
    import dask
    import distributed
    print(f"dask {dask.__version__}, distributed {distributed.__version__}")
    with tempfile.TemporaryDirectory() as tmp:
        probe = write_campaign(tmp, 0.1, 1)
        t_probe = case_time(probe)
        duration = max(0.01, round(0.1 * args.case_s / t_probe, 3))
        camp = write_campaign(tmp, duration, args.cases)
        tc = case_time(camp)
        print(f"case: Table 1 cantilever, 20 elements, dt 1 ms, {duration:g} s simulated: "
              f"{tc:.3f} s in this process (median of 3)")
        t0 = time.monotonic()
        run_campaign(camp, os.path.join(tmp, "serial"), engine="serial")
        t_serial = (time.monotonic() - t0) / args.cases
        print(f"serial engine (this process, with the journal and Parquet writes): "
              f"{t_serial:.3f} s per case, {3600 / t_serial:.0f} cases/h")
        print(f"{'engine':<24} {'cases':>5} {'start s':>8} {'wall s':>8} {'cases/h':>9} "
              f"{'overhead/case':>14}")
        for label, w in (("LocalCluster 1 worker", 1), ("LocalCluster 2 workers", 2),
                         (f"LocalCluster {args.processes} procs", args.processes)):
            s, wall, start = timed_run(camp, os.path.join(tmp, f"run{w}"), w)
            assert s.ok == args.cases, s
            over = wall * min(w, os.cpu_count() or 1) / args.cases - tc
            import pyarrow.parquet as pq
            ws = pq.read_table(os.path.join(tmp, f"run{w}", "results.parquet"),
                               columns=["wall_s"]).column(0).to_pylist()
            print(f"{label:<24} {args.cases:>5} {start:8.1f} {wall:8.2f} "
                  f"{3600 * args.cases / wall:9.0f} {over:8.3f} s ({100 * over / tc:4.1f} %)"
                  f"   case in the worker: {statistics.mean(ws):.3f} s")
        # the fixed cost of a case: 100 static cases of a few ms, serial engine
        # and one Dask worker back to back
        st = write_static(tmp, 100)
        t0 = time.monotonic()
        run_campaign(st, os.path.join(tmp, "static_serial"), engine="serial")
        ts = (time.monotonic() - t0) / 100
        s, wall, start = timed_run(st, os.path.join(tmp, "static"), 1)
        print(f"fixed cost: 100 static cases, serial engine {1e3 * ts:.1f} ms per case, "
              f"1 Dask worker {1e3 * wall / 100:.1f} ms per case: Dask adds "
              f"{1e3 * (wall / 100 - ts):.1f} ms per case "
              f"({100 * (wall / 100 - ts) / 1.0:.2f} % of a 1 s case)")
        if args.long:
            short = write_campaign(tmp, 0.02, args.long)
            samples = []
            every = max(1, args.long // 10)

            def on_result(client, rec, done, failed, total):
                if done % every == 0 or done == 1:
                    w = sorted(client.run(_rss).values())
                    samples.append((done, rss_mb(), w))

            s, wall, start = timed_run(short, os.path.join(tmp, "long"), 2, on_result)
            print(f"long campaign: {s.ok} ok / {args.long} cases of "
                  f"{short.analysis['duration']:g} s simulated on 2 workers in {wall:.1f} s "
                  f"({3600 * s.ok / wall:.0f} cases/h)")
            print("RSS [MiB] after N cases (driver; workers):")
            for n, d, w in samples:
                print(f"  {n:6d}: {d:6.0f}; " + ", ".join(f"{x:.0f}" for x in w))


if __name__ == "__main__":
    main()
