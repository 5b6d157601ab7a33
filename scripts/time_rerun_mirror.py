#!/usr/bin/env python3
"""Per-tick cost of the rerun mirror (a measurement, not a test).

    PYTHONPATH=$PWD python scripts/time_rerun_mirror.py [--ticks 400] [--batch 20]

Steps the default wing (config/hale_wing.yaml) under the demo tip load
once, keeps the states, then times ``RerunMirror.log_batch`` on batches of
``--batch`` ticks (what the node's worker thread sends) into an .rrd file in
a temporary folder, and ``RerunMirror.log`` (one tick at a time).  Prints
milliseconds per tick (median of 3 repetitions; the machine is shared, so
only the order of magnitude is meaningful).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from strainbeam_ros.beam.outputs import gauge_matrix  # noqa: E402
from strainbeam_ros.beam.transient import Transient  # noqa: E402
from strainbeam_ros.formats.load_file import load_loads  # noqa: E402
from strainbeam_ros.formats.model_file import load_model  # noqa: E402
from strainbeam_ros.viz.frame import MirrorFrame  # noqa: E402
from strainbeam_ros.viz.rerun_mirror import RerunMirror  # noqa: E402


def states(n):
    model = load_model(REPO / "config" / "hale_wing.yaml")
    loads = load_loads(REPO / "config" / "demo_loads.yaml", model)
    sim = Transient(model, loads, rho_inf=0.9)
    G = gauge_matrix(model)
    tip = model.stations["tip"].node
    out = []
    for _ in range(n):
        sim.step(0.01)
        f = [0.0, 0.0, 20.0 * np.sin(sim.t)]
        out.append(MirrorFrame(sim.t, sim.H.copy(), sim.eps.copy(), G @ sim.eps.ravel(),
                               [(tip, f, False)]))
    return model, out


def run(model, items, batch, tmp, **kw):
    names = [g.name for g in model.gauges]
    m = RerunMirror(model, "save", path=str(Path(tmp) / "t.rrd"), gauge_names=names, **kw)
    t0 = time.perf_counter()
    if batch > 1:
        for k in range(0, len(items), batch):
            m.log_batch(items[k:k + batch])
    else:
        for it in items:
            m.log(it)
    dt = time.perf_counter() - t0
    m.close()
    return 1e3 * dt / len(items)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=400)
    ap.add_argument("--batch", type=int, default=20)
    args = ap.parse_args(argv)
    model, items = states(args.ticks)
    with tempfile.TemporaryDirectory() as tmp:
        for label, batch in ((f"log_batch ({args.batch} ticks per call)", args.batch),
                             ("log (one tick per call)", 1)):
            ms = [run(model, items, batch, tmp) for _ in range(3)]
            print(f"{label}: {statistics.median(ms):.3f} ms per tick "
                  f"(runs: {', '.join(f'{x:.3f}' for x in ms)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
