"""The campaign driver on Dask (``dask.distributed``).

:func:`run_campaign` expands and checks every case (cases.py) before any
runs, opens the results folder (store.py; ``resume`` skips the cases
already recorded), then submits one task per remaining case to a Dask
cluster: a LocalCluster of ``workers`` single-threaded worker processes
on this machine (default), or the scheduler at ``scheduler`` (any
existing cluster, e.g. one started by dask-jobqueue on Slurm/PBS;
docs/campaigns.md).  Results are recorded as the tasks finish, in
whatever order.  A worker that dies is Dask's business: the scheduler
reruns its tasks elsewhere (``distributed.scheduler.allowed-failures``),
and a case is recorded once, when its first result arrives.

Determinism: a case is a pure function of (campaign, case id) and the
workers run numpy with one BLAS thread (OMP/OPENBLAS/MKL_NUM_THREADS=1 in
the workers' environment), so the results do not depend on the engine or
the worker count.
"""

from __future__ import annotations

import os
import time
import uuid
from dataclasses import dataclass

from .cases import expand_cases, validate_cases
from .runner import run_case_safe
from .store import Store

__all__ = ["run_campaign", "CampaignSummary", "THREAD_ENV", "local_cluster"]

#: one BLAS / OpenMP thread per worker process (bit-identical results)
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMBA_NUM_THREADS": "1"}


@dataclass
class CampaignSummary:
    """total cases, skipped (already recorded, resume), ok, failed (this
    run, incl. invalid), wall_s, dashboard (address or '')."""

    total: int
    skipped: int
    ok: int
    failed: int
    wall_s: float
    dashboard: str = ""


def local_cluster(workers: int, dashboard="127.0.0.1:8787", host="127.0.0.1"):
    """A LocalCluster of ``workers`` processes of one thread each, bound to
    ``host``, its dashboard at ``dashboard`` (None: none)."""
    import dask
    from distributed import LocalCluster

    env = dict(THREAD_ENV)
    with dask.config.set({"distributed.nanny.pre-spawn-environ":
                          {**dask.config.get("distributed.nanny.pre-spawn-environ", {}),
                           **env}}):
        # pre-spawn: set before the worker process starts (before numpy loads);
        # env: kept by the nanny for the workers it restarts
        return LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                            host=host, dashboard_address=dashboard, scheduler_port=0,
                            silence_logs=40, env=env)


def _warm(camp=None, case=None):
    """Import the solver in a worker and run a short version of a case
    (numba loads each compiled kernel from its cache on its first call):
    the first case a worker runs then costs what the others do."""
    os.environ.update(THREAD_ENV)
    import copy
    from . import runner
    runner._library()
    if camp is not None and camp.analysis["type"] in ("static", "transient"):
        c = copy.copy(camp)
        c.series = False
        if camp.analysis["type"] == "transient":
            c.analysis = dict(camp.analysis, duration=min(camp.analysis["duration"],
                                                          2 * camp.analysis["dt"]))
        runner.run_case_safe(c, case)        # a failure shows in the real run
    return os.getpid()


def run_campaign(camp, out, scheduler=None, workers=None, resume=False, keep_going=False,
                 dashboard="127.0.0.1:8787", engine="dask", on_start=None, on_result=None,
                 results_every_s=5.0, client=None) -> CampaignSummary:
    """Run the campaign ``camp`` (spec.Campaign) into folder ``out``.

    scheduler: address of an existing Dask scheduler (``tcp://host:8786``);
    else a LocalCluster of ``workers`` processes (default: the CPU count).
    ``client``: an existing distributed.Client to use instead.
    ``engine='serial'``: no Dask, the cases one after the other in this
    process (the reference the Dask runs must equal).
    on_start(info: dict) once the cluster is up (dashboard, workers,
    todo); on_result(record, done, failed, todo) after each case."""
    t0 = time.monotonic()
    cases = expand_cases(camp)
    invalid = validate_cases(camp, cases, keep_going=keep_going)
    store = Store(out, camp, cases, resume=resume)
    try:
        done0 = store.done
        todo = [c for c in cases if c.id not in done0]
        n_ok = n_fail = 0
        for c in [c for c in todo if c.id in invalid]:
            store.add({"case": c.id, "status": "failed", "error": invalid[c.id],
                       "wall_s": 0.0, "worker": "", "values": {}})
            n_fail += 1
            if on_result:
                on_result(store.records[c.id], n_ok + n_fail, n_fail, len(todo))
        todo = [c for c in todo if c.id not in invalid]
        n_todo = len(todo) + n_fail
        dash = ""
        last_write = time.monotonic()

        def record(rec):
            nonlocal n_ok, n_fail, last_write
            if rec["case"] in store.records:          # a rerun's duplicate: once only
                return
            store.add(rec)
            if rec["status"] == "ok":
                n_ok += 1
            else:
                n_fail += 1
            if on_result:
                on_result(store.records[rec["case"]], n_ok + n_fail, n_fail, n_todo)
            if time.monotonic() - last_write > results_every_s:
                store.write_results()
                last_write = time.monotonic()

        if todo and engine == "serial":
            if on_start:
                on_start({"dashboard": "", "workers": 1, "todo": n_todo, "engine": "serial"})
            for c in todo:
                record(run_case_safe(camp, c))
        elif todo:
            dash = _run_dask(camp, todo, record, scheduler, workers, dashboard, client,
                             on_start, n_todo)
        store.write_results()
    finally:
        store.close()
    return CampaignSummary(len(cases), len(done0), n_ok, n_fail, time.monotonic() - t0, dash)


def _run_dask(camp, todo, record, scheduler, workers, dashboard, client, on_start, n_todo):
    from distributed import Client, as_completed

    cluster = own = None
    try:
        if client is None:
            if scheduler:
                client = own = Client(scheduler)
            else:
                n = workers or os.cpu_count() or 1
                cluster = local_cluster(n, dashboard)
                client = own = Client(cluster)
        info = client.scheduler_info(n_workers=-1) if _takes_n_workers(client) \
            else client.scheduler_info()
        dash = client.dashboard_link if dashboard is not None else ""
        try:
            client.run(_warm, camp, todo[0])
        except Exception:          # a worker without the package fails its tasks visibly
            pass
        if on_start:
            on_start({"dashboard": dash or "", "workers": len(info.get("workers", {})),
                      "todo": n_todo, "engine": "dask",
                      "scheduler": client.scheduler.address})
        spec = client.scatter(camp, broadcast=True, hash=False)
        token = uuid.uuid4().hex[:8]
        futures = [client.submit(run_case_safe, spec, c, key=f"case-{c.index}-{token}",
                                 pure=False, retries=0) for c in todo]
        for fut in as_completed(futures):
            rec = fut.result()
            record(rec)
            fut.release()
        return dash or ""
    finally:
        if own is not None:
            own.close()
        if cluster is not None:
            cluster.close()


def _takes_n_workers(client) -> bool:
    import inspect
    try:
        return "n_workers" in inspect.signature(client.scheduler_info).parameters
    except (TypeError, ValueError):
        return False
