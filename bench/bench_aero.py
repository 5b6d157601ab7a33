#!/usr/bin/env python3
"""Speed of the aeroelastic step: printed figures only (no pass/fail).

The flying wing (config/hale_wing_flight.yaml: the default wing with air
loads, Peters inflow with 8 states per strip, trimmed at 25 m/s) from its
static aeroelastic equilibrium, with a held body motion (roll 0.5 rad/s,
pitch -0.3 rad/s), a vertical sine gust (1 m/s, 1 Hz, convected with the
freestream) and the aileron at 2 deg:

* the step time (median over repeats; and the largest step) at dt = 1 ms
  and 2.5 ms, the real-time factor, Newton residual evaluations and
  tangent (iteration matrix) refreshes per step;
* the cost (this thread's CPU time, least of the repeats: robust to the
  other processes of a shared machine) of one ``AeroModel.strip_loads`` call (every residual
  evaluation), one ``node_jacobians`` (H, H', H'', mu), one
  ``linear_blocks`` at the moving state without input columns (what the
  transient's tangent refresh called before issue 18), one with the input
  columns at rest (what flutter and linear models call), one
  ``iteration_blocks`` (the air part of the refresh since issue 18: the
  analytic strip tangent, docs/theory/aerodynamics.md Sec. 5), one
  ``Transient._residual`` and one ``Transient._tangent_aero`` (the whole
  refresh: air and structural blocks, the condensed factorization);
* with ``--reference DIR`` (a checkout of an earlier revision, e.g.
  ``git worktree add /tmp/aero-ref 666d870``) the same figures measured in a
  second process that imports that checkout, and the speed-up ratios.

The machine is described first (CPU, cores, load, BLAS, Python, numpy,
numba).  Usage:
    python3 bench/bench_aero.py [--duration 1.0] [--repeat 3] [--reference DIR] [--json]
"""

import argparse
import os

# one BLAS thread, as wing_node runs (see bench/bench.py)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
# --root DIR: import the package from DIR instead of this checkout (how
# --reference measures an earlier revision with this same script)
_ROOT = os.path.join(HERE, "..")
if "--root" in sys.argv:
    _ROOT = sys.argv[sys.argv.index("--root") + 1]
sys.path.insert(0, _ROOT)

import numpy as np  # noqa: E402

from _machine import machine  # noqa: E402  (bench/_machine.py)
from strainbeam_ros.beam.loads import LoadSet  # noqa: E402
from strainbeam_ros.beam.transient import Transient  # noqa: E402
from strainbeam_ros.formats.model_file import load_model  # noqa: E402

MODEL = os.path.join(HERE, "..", "config", "hale_wing_flight.yaml")


def gust(t, p, V=25.0):
    """Vertical sine gust 1 m/s at 1 Hz convected along -x_B at V [m/s]:
    (n, 3) velocity and rate at the points p."""
    ph = 2 * np.pi * (t + p[:, 0] / V)
    vg = np.zeros_like(p)
    vgd = np.zeros_like(p)
    vg[:, 2] = np.sin(ph)
    vgd[:, 2] = 2 * np.pi * np.cos(ph)
    return vg, vgd


def flying(count=None):
    """The trimmed flying wing, moving; ``count``: a dict that counts
    tangent refreshes (key 'tangent')."""
    model = load_model(MODEL)
    tr = Transient(model, loads=LoadSet(), rho_inf=0.9, gust=gust)
    tr.set_inputs(flaps=np.full(len(tr.aero.flap_names), np.radians(2.0)))
    tr.solve_static()                   # (pending inputs take effect here)
    tr.set_body_motion((0.5, -0.3, 0.0))
    if count is not None:
        inner = tr._tangent_aero

        def counted(*a, **k):
            count["tangent"] += 1
            return inner(*a, **k)
        tr._tangent_aero = counted
    return tr


def run_steps(dt, duration):
    count = dict(tangent=0)
    tr = flying(count)
    for _ in range(20):                 # leave the start (first factorization, compiles)
        tr.step(dt)
    count["tangent"] = 0
    n = int(round(duration / dt))
    steps, its = [], []
    for _ in range(n):
        t0 = time.perf_counter()
        tr.step(dt)
        steps.append(time.perf_counter() - t0)
        its.append(tr.stats["iterations"])
    return dict(step=float(np.median(steps)), mean=float(np.mean(steps)),
                worst=float(np.max(steps)), evals=float(np.mean(its)),
                tangents=count["tangent"] / n)


def per_call(f, repeat, number):
    f()
    return min(timeit_once(f, number) for _ in range(max(repeat, 3)))


def timeit_once(f, number):
    # this thread's CPU time: on a shared, loaded machine the wall clock of
    # a sub-millisecond call measures the other processes' time slices
    # (BLAS runs on one thread and the kernels in this one, so nothing is
    # left out)
    t0 = time.thread_time()
    for _ in range(number):
        f()
    return (time.thread_time() - t0) / number


def parts(repeat):
    tr = flying()
    for _ in range(50):
        tr.step(1e-3)
    aero, sys_ = tr.aero, tr.sys
    st = sys_.kin.evaluate(tr.q.reshape(-1, 4), order=2, direction=tr.v.reshape(-1, 4))
    Hd = st.forward(tr.v)
    acc = st.forward(tr.qdd) + st.accel_quadratic(Hdot=Hd)
    nd = aero.nodes
    body = tr._air(tr.t)
    vg, vgd = tr._gust(tr.t, st.H)
    H = st.H[nd]
    st0 = sys_.kin.evaluate(tr.q.reshape(-1, 4), order=2)
    h = 1e-3
    bp, gp, cmu = 1.0 / (0.25 * h * h), 0.5 / (0.25 * h), 0.5 * h
    return dict(
        strip_loads=per_call(lambda: aero.strip_loads(H, Hd[nd], acc[nd], tr.mu, v_gust=vg,
                                                      vdot_gust=vgd, body=body), repeat, 500),
        node_jacobians=per_call(lambda: aero.node_jacobians(
            H, Hd[nd], acc[nd], tr.mu, wrt=("H", "Hd", "Hdd", "mu"), v_gust=vg,
            vdot_gust=vgd, body=body), repeat, 20),
        linear_blocks=per_call(lambda: aero.linear_blocks(
            st, tr.mu, Hd[nd], acc[nd], inputs=False, v_gust=vg, vdot_gust=vgd, body=body),
            repeat, 20),
        linear_blocks_rest=per_call(lambda: aero.linear_blocks(st0), repeat, 20),
        # the air part of a refresh since issue 18 (absent in earlier revisions)
        iteration_blocks=(per_call(lambda: aero.iteration_blocks(
            st, tr.mu, Hd[nd], acc[nd], bp, gp, v_gust=vg, vdot_gust=vgd, body=body),
            repeat, 20) if hasattr(aero, "iteration_blocks") else None),
        residual=per_call(lambda: tr._residual(tr.q, tr.v, tr.qdd, tr.t, tr.mu), repeat, 200),
        tangent=per_call(lambda: tr._tangent_aero(tr.q, tr.v, tr.qdd, tr.mu, h, bp, gp, cmu),
                         repeat, 10),
        n_strips=int(aero.n), n_states=int(aero.n_states), n_strain=int(sys_.ns))


def measure(duration, repeat):
    out = dict(machine=machine(), parts=parts(repeat))
    for dt in (1e-3, 2.5e-3):
        runs = [run_steps(dt, duration) for _ in range(repeat)]
        out[f"{dt:g}"] = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--reference", default=None,
                    help="checkout of an earlier revision to measure in a second process")
    ap.add_argument("--root", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--json", action="store_true", help="the figures as JSON")
    args = ap.parse_args(argv)
    res = measure(args.duration, args.repeat)
    if args.json:
        print(json.dumps(res))
        return
    ref = None
    if args.reference:
        cmd = [sys.executable, os.path.abspath(__file__), "--json", "--root",
               os.path.abspath(args.reference), "--repeat", str(args.repeat),
               "--duration", str(args.duration)]
        env = dict(os.environ, PYTHONPATH=os.path.abspath(args.reference))
        ref = json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True,
                                        text=True).stdout.splitlines()[-1])
    mc = res["machine"]
    p = res["parts"]
    print(f"strainbeam_ros aero benchmark: {mc['cpu']}, {mc['cores']} cores "
          f"(load {mc['load']:.1f}), BLAS {mc['blas']} ({mc['threads']} thread), python "
          f"{mc['python']}, numpy {mc['numpy']}, numba {mc['numba']}; median of {args.repeat}")
    print(f"flying wing (hale_wing_flight.yaml): {p['n_strain']} strains, {p['n_strips']} strips, "
          f"{p['n_states']} inflow states; roll 0.5 + pitch -0.3 rad/s, 1 m/s 1 Hz gust, "
          f"aileron 2 deg; {args.duration:g} s simulated per run")
    if ref is not None:
        print(f"reference: {args.reference} (same script, second process, numba "
              f"{ref['machine']['numba']}, load {ref['machine']['load']:.1f}); x = reference / this")
    print()
    hdr = (f"{'dt [ms]':>7} | {'step [ms]':>9} {'mean':>6} {'max':>6} {'RTF':>5} {'evals':>5} "
           f"{'tangents':>8}" + (f" | {'ref step':>8} {'ref mean':>8} {'ref tang':>8} {'x':>5}"
                                 if ref else ""))
    print(hdr)
    print("-" * len(hdr))
    for dt in (1e-3, 2.5e-3):
        r = res[f"{dt:g}"]
        line = (f"{dt * 1e3:>7.1f} | {r['step'] * 1e3:>9.3f} {r['mean'] * 1e3:>6.2f} "
                f"{r['worst'] * 1e3:>6.1f} {dt / r['mean']:>5.2f} {r['evals']:>5.2f} "
                f"{r['tangents']:>8.3f}")
        if ref:
            o = ref[f"{dt:g}"]
            line += (f" | {o['step'] * 1e3:>8.3f} {o['mean'] * 1e3:>8.2f} {o['tangents']:>8.3f} "
                     f"{o['mean'] / r['mean']:>5.1f}")
        print(line)
    print("step = median step, mean and max over the run [ms]; RTF = dt / mean step; "
          "evals = residual evaluations per step; tangents = iteration-matrix refreshes per step")
    print()
    names = (("strip_loads", "AeroModel.strip_loads (every residual)"),
             ("node_jacobians", "AeroModel.node_jacobians (H, H', H'', mu)"),
             ("linear_blocks", "AeroModel.linear_blocks, moving, no inputs (tangent refresh)"),
             ("linear_blocks_rest", "AeroModel.linear_blocks at rest with inputs (flutter)"),
             ("iteration_blocks", "AeroModel.iteration_blocks (air part of a refresh)"),
             ("residual", "Transient._residual (structure + air)"),
             ("tangent", "Transient._tangent_aero (whole refresh, coupled LU)"))
    hdr = (f"{'one call (CPU time, least of the repeats)':<62} | {'[ms]':>8}"
           + (f" | {'ref [ms]':>8} {'x':>6}" if ref else ""))
    print(hdr)
    print("-" * len(hdr))
    def ms(x):
        return f"{x * 1e3:>8.3f}" if x is not None else f"{'-':>8}"
    for k, label in names:
        x = p.get(k)
        line = f"{label:<62} | {ms(x)}"
        if ref:
            r = ref["parts"].get(k)
            line += f" | {ms(r)} " + (f"{r / x:>6.1f}" if r and x else f"{'-':>6}")
        print(line)
    if ref:
        # the air part of a tangent refresh: iteration_blocks here,
        # linear_blocks (moving, no inputs) in a revision without it
        r = ref["parts"].get("iteration_blocks") or ref["parts"]["linear_blocks"]
        x = p.get("iteration_blocks") or p["linear_blocks"]
        print(f"air part of a tangent refresh: {x * 1e3:.3f} ms (reference {r * 1e3:.3f} ms, "
              f"{r / x:.1f}x); whole refresh {p['tangent'] * 1e3:.3f} ms (reference "
              f"{ref['parts']['tangent'] * 1e3:.3f} ms, {ref['parts']['tangent'] / p['tangent']:.1f}x)")


if __name__ == "__main__":
    main()
