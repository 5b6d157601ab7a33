"""What the benchmark figures depend on (one description for bench.py,
bench_aero.py and bench_ros.py): CPU, cores, BLAS, thread settings,
Python, numpy, numba, load average.  Imports neither the solver nor numba
(bench_ros.py measures the nodes, not this process)."""

from __future__ import annotations

import os
import platform
import sys

import numpy as np


def machine() -> dict:
    """CPU model, cores, BLAS (name version), the BLAS/OpenMP thread
    variables set, Python, numpy and numba versions, 1-minute load
    average (None where the platform has none)."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    blas = "?"
    try:
        cfg = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas = f"{cfg.get('name', '?')} {cfg.get('version', '')}".strip()
    except Exception:  # older numpy: no dict mode
        pass
    try:
        from importlib.metadata import version
        nb = version("numba")
    except Exception:
        nb = "not installed"
    threads = {k: os.environ[k] for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")
               if k in os.environ}
    return dict(cpu=cpu, cores=os.cpu_count(), blas=blas, threads=threads,
                python=sys.version.split()[0], numpy=np.__version__, numba=nb,
                load=os.getloadavg()[0] if hasattr(os, "getloadavg") else None)
