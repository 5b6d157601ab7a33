"""Steps per second of the transient on two models (a small timing script,
not a test): the paper's Table 1 beam under its sine tip load (dt = 1 ms)
and the aeroelastic HALE wing (config/hale_wing_aero.yaml, released from a
small bend-twist deflection, dt = 5 ms, tol 1e-6).  Run it from a checkout:

    PYTHONPATH=$PWD python bench/step_rate.py [repeats]

Median of the repeats, first step (initial
factorization) not timed.  On a shared machine the wall clock swings by
2-4x between runs, so the figure is CPU time of this process (BLAS held
to one thread so that CPU time is the work done), with the wall-clock rate
beside it.
"""

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import statistics  # noqa: E402
import sys
import time
from pathlib import Path

from strainbeam_ros.beam.loads import LoadSet  # noqa: E402
from strainbeam_ros.beam.system import BeamSystem  # noqa: E402
from strainbeam_ros.beam.transient import Transient  # noqa: E402
from strainbeam_ros.formats.load_file import load_loads  # noqa: E402
from strainbeam_ros.formats.model_file import load_model  # noqa: E402

CFG = Path(__file__).resolve().parents[1] / "config"


def rate(make, n, dt):
    sim = make()
    sim.step(dt)
    its = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        sim.step(dt)
        its += sim.stats["iterations"]
    return n / (time.process_time() - c0), its / n, n / (time.perf_counter() - t0)


def main(repeats=3, cfg=CFG):
    m1 = load_model(cfg / "paper_table1.yaml")
    l1 = load_loads(cfg / "paper_table1_sine.yaml", m1)
    ma = load_model(cfg / "hale_wing_aero.yaml")
    e = BeamSystem(ma).eps0.reshape(-1, 4).copy()
    e[:, 2] += 2e-3
    e[:, 1] += 1e-3
    T = Transient
    cases = [(f"Table 1 beam ({len(m1.ds)} el., dt 1 ms)", lambda: Transient(m1, l1), 400, 1e-3),
             (f"HALE aero wing ({len(ma.ds)} el., dt 5 ms)", lambda: T(ma, LoadSet(), eps=e),
              100, 5e-3)]
    print(f"stepper for aero: {T.__module__}.{T.__name__}")
    for name, make, n, dt in cases:
        rs = [rate(make, n, dt) for _ in range(repeats)]
        print(f"{name:36s} {statistics.median(r[0] for r in rs):8.1f} steps/s CPU "
              f"({statistics.median(r[2] for r in rs):6.1f} wall)   "
              f"{rs[0][1]:.2f} iterations/step")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3,
         Path(sys.argv[2]) if len(sys.argv) > 2 else CFG)
