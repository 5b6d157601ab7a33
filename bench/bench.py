#!/usr/bin/env python3
"""Speed of the solver: printed figures only (no pass/fail).

For the paper's Table 1 cantilever with 10, 20, 25, 50, 100, 200 and 400 elements
(``--elements``; the simulated time per run shrinks above 40 elements):
* static solve time of the Sec. 3.1 case (tip force (0, 200, 30) N), as
  ``solve_static(model, loads)`` runs it (BeamSystem built inside), its
  Newton iterations and load steps, and the construction time alone;
* transient step time, Newton residual evaluations per step and the
  real-time factor (simulated / wall time) at dt = 1 ms and 2.5 ms, under
  the paper's sine load (Eq. 71, 30 sin 20t N at the tip), rho_inf = 0.9;
* the same transient figures for the default wing (config/hale_wing.yaml,
  gravity on, from its 1 g equilibrium, demo tip load) with 16 and 20
  elements: what wing_node runs at 100 Hz;
* the cost of the body-motion terms: the same default-wing step with and
  without a held body motion (roll rate 0.5 rad/s, pitch rate -0.3 rad/s,
  1.5 g up), and the cost of one root wrench + IMU evaluation
  (Transient.outputs(), what the node publishes every tick);
* a baseline in the same process: the closed-form element exponentials
  and derivatives against scipy.linalg.expm / expm_frechet (the reference
  the tests compare them with), as a speed ratio.

* growth: the Table 1 figures for 10..400 elements, the cost of one
  residual evaluation, one M_FF = J^T M J, one load Hessian and one dense
  factorization at each size (the O(n^2) and O(n^3) parts of the dense
  path), one refresh of the iteration matrix the stepper uses and one solve
  with it (the articulated O(n) recursion from 20 elements on,
  beam/articulated.py), and the cost exponents (least-squares slope of log
  time against log n over 25..400 and, the issue-18 target, 50..400
  elements), with the 200-element RTF at dt 2.5 ms;
* the node: ``WingSim.tick`` (what wing_node runs per timer tick) on the
  default wing at rate_hz 100 (dt 2.5 ms and 1 ms) and 1000 (dt 1 ms),
  median and 99th percentile;
* with ``--reference DIR`` (a checkout of an earlier revision, e.g.
  ``git worktree add /tmp/ref <commit>``) the same Table 1 figures measured
  in a second process that imports that checkout, and the speed-up ratio
  (also of the default-wing rows).

The machine is described first (CPU, cores, BLAS, Python, numpy, numba).
Each figure is the median of ``--repeat`` runs.  Usage:
    python3 bench/bench.py [--elements 10 20 25 50 100 200 400] [--duration 0.5]
                           [--repeat 3] [--reference DIR] [--json] [--cpu-time]
                           [--table1-only]
"""

import argparse
import os

# one BLAS thread, as wing_node runs (node/wing_node.py): on 2 shared cores
# a second OpenBLAS thread spins against the other jobs and makes the
# dense products and LU 10x slower and erratic
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
import statistics
import sys
import time

import numpy as np
import scipy.linalg as sla

# --root DIR: import the package from DIR instead of this checkout (how
# --reference measures an earlier revision with this same script)
_ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
if "--root" in sys.argv:
    _ROOT = sys.argv[sys.argv.index("--root") + 1]
sys.path.insert(0, _ROOT)

import json  # noqa: E402
import subprocess  # noqa: E402

from _machine import machine  # noqa: E402  (bench/_machine.py)
from strainbeam_ros.beam.kinematics import A_J, a_matrix, exp_strain  # noqa: E402
from strainbeam_ros.beam.loads import LoadSet, PointLoad, Signal  # noqa: E402
from strainbeam_ros.beam.model import Member, Model, Section, Station  # noqa: E402
from strainbeam_ros.beam.static import solve_static  # noqa: E402
from strainbeam_ros.beam.transient import Transient  # noqa: E402


def table1(n):
    sec = Section(0.1, (0.0, 0.0), np.diag([1.3e-4, 5e-6, 1.25e-4]),
                  np.diag([1e6, 80.0, 50.0, 1250.0]), 0.0)
    mem = Member("wing", np.zeros(3), np.eye(3), np.full(n, 1.0 / n), tuple([sec] * n),
                 np.zeros((n, 4)))
    return Model([mem], stations={"tip": Station("tip", "wing", 1.0)}).index()


#: the clock of every figure: wall time, or with --cpu-time this thread's
#: CPU time (the one-core cost on a machine shared with other jobs, where
#: waiting for the core would dominate the wall time)
clock = time.perf_counter


def med(f, repeat):
    out = []
    for _ in range(repeat):
        t = clock()
        val = f()
        out.append((clock() - t, val))
    out.sort(key=lambda p: p[0])
    return out[len(out) // 2]


def bench_static(model, repeat):
    """The Sec. 3.1 case as a user calls it (``solve_static(model, loads)``,
    the BeamSystem built inside): median time [s], Newton iterations, load
    steps, and the BeamSystem construction alone [s]."""
    from strainbeam_ros.beam.system import BeamSystem
    loads = LoadSet([PointLoad(model.stations["tip"].node, np.array([0, 200.0, 30.0]), np.zeros(3))])
    dt, res = med(lambda: solve_static(model, loads), max(repeat, 5))
    reps = max(2, int(200 / model.n_elements))

    def build():
        for _ in range(reps):
            BeamSystem(model)
    tb, _ = med(build, repeat)
    return dt, res.iterations, res.load_steps, tb / reps


def tip_sine(model, amplitude, omega):
    return LoadSet([PointLoad(model.stations["tip"].node, np.array([0, 0, amplitude]),
                              np.zeros(3), signal=Signal("sine", omega=omega))])


def bench_transient(model, loads, dt, duration, repeat, eps=None):
    """Median step time [s], residual evaluations per step, real-time
    factor (and, in ``bench_transient.factorizations``, the iteration
    matrices factored per step of the last call)."""
    def run():
        sim = Transient(model, loads, rho_inf=0.9, eps=eps)
        its = []
        n = int(round(duration / dt))
        f0 = sim.stats.get("factorizations", 0)
        t0 = clock()
        for _ in range(n):
            sim.step(dt)
            its.append(sim.stats["iterations"])
        fac = (sim.stats.get("factorizations", 0) - f0) / n
        return (clock() - t0) / n, float(np.mean(its)), fac

    times = [run() for _ in range(repeat)]
    step = statistics.median(t[0] for t in times)
    its = statistics.median(t[1] for t in times)
    bench_transient.factorizations = statistics.median(t[2] for t in times)
    return step, its, dt / step


def hale(n):
    import yaml
    from strainbeam_ros.formats.model_file import model_from_dict
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "config", "hale_wing.yaml")
    with open(path) as fh:
        data = yaml.safe_load(fh)
    data["members"][0]["elements"] = n
    data.pop("gauges", None)
    data["stations"] = {"tip": {"member": "wing", "s": 16.0}}
    return model_from_dict(data, f"hale_wing.yaml ({n} elements)")


def bench_hale(n, dt, duration, repeat):
    model = hale(n)
    return bench_transient(model, tip_sine(model, 20.0, 1.0), dt, duration, repeat,
                           eps=solve_static(model).eps)


def bench_body_motion(n, dt, duration, repeat):
    """Default wing, each case from its own equilibrium (1 g; 1 g plus the
    held body motion): step time without / with the body motion [s], one
    residual evaluation without / with [s], one outputs() call [s]."""
    from strainbeam_ros.beam.body_motion import BodyMotion
    model = hale(n)
    bm = BodyMotion((0.5, -0.3, 0.0), None, (0.0, 0.0, 14.715))
    res = []
    for motion in (None, bm):
        loads = tip_sine(model, 20.0, 1.0)
        loads.body_motion = motion
        eps = solve_static(model, LoadSet(body_motion=motion)).eps
        step, _, _ = bench_transient(model, loads, dt, duration, repeat, eps=eps)
        sim = Transient(model, loads, eps=eps)
        for _ in range(10):
            sim.step(dt)

        def resid():
            for _ in range(50):
                sim._residual(sim.q, sim.v, sim.qdd, sim.t)
        tr, _ = med(resid, repeat)
        res.append((step, tr / 50, sim))

    def outs():
        for _ in range(50):
            res[1][2].outputs()
    to, _ = med(outs, repeat)
    return res[0][0], res[1][0], res[0][1], res[1][1], to / 50


def bench_exp(n_el, repeat):
    rng = np.random.default_rng(0)
    eps = rng.normal(size=(2 * n_el, 4)) * 0.5
    s = np.full(2 * n_el, 1.0 / n_el)
    v = rng.normal(size=eps.shape)

    def closed():
        for _ in range(20):
            exp_strain(eps, s, order=1, direction=v)

    a = a_matrix(eps) * s[:, None, None]

    def scipy_ref():
        for _ in range(20):
            sla.expm(a)
            for i in range(a.shape[0]):
                for j in range(4):
                    sla.expm_frechet(a[i], A_J[j] * s[i], compute_expm=False)

    tc, _ = med(closed, repeat)
    ts, _ = med(scipy_ref, repeat)
    return tc / 20, ts / 20


def bench_parts(model, loads, repeat):
    """One residual evaluation, one M_FF = J^T M J, one load Hessian
    (KinState.hessian_contract, the load stiffness of the node loads), one
    factorization of the n_s x n_s iteration matrix (the one the stepper
    uses: Cholesky for this symmetric case; dense LU in older checkouts)
    and one whole iteration-matrix refresh (kinematics of order 2, load
    stiffness, M_FF, factorization) [s], at a state a few steps into the
    sine-load run."""
    from strainbeam_ros.beam.system import BeamSystem
    sim = Transient(model, loads, rho_inf=0.9)
    for _ in range(5):
        sim.step(1e-3)
    sys_ = sim.sys
    reps = max(2, int(200 / model.n_elements))

    def resid():
        for _ in range(reps):
            sim._residual(sim.q, sim.v, sim.qdd, sim.t)
    st2 = sys_.kin.evaluate(sim.q.reshape(-1, 4), order=2)

    def mff():
        for _ in range(reps):
            st2._J = None
            sys_.M_FF(st2)
    S = sys_.M_FF(st2) * 1e6 + sys_.K
    fn = sys_.node_load_matrix(st2, loads, sim.t)[0]

    def hess():
        for _ in range(reps):
            st2.hessian_contract(fn)

    try:
        from strainbeam_ros.beam.linalg import factor as _factor
    except ImportError:
        try:                            # older checkouts: in transient.py
            from strainbeam_ros.beam.transient import _factor
        except ImportError:             # older still: dense LU
            def _factor(S, symmetric=True):
                return sla.lu_factor(S)

    def lu():
        for _ in range(reps):
            _factor(S, symmetric=True)
    bp, gp = 1e6, 1e3

    # the refresh the stepper makes (the articulated factors from about 20
    # elements on, beam/articulated.py; older checkouts: the dense tangent)
    refresh = getattr(sim, "_iteration_factors", sim._tangent)

    def tangent():
        for _ in range(reps):
            refresh(sim.q, 1e-3, bp, gp)
    fac = refresh(sim.q, 1e-3, bp, gp)
    b = np.random.default_rng(0).standard_normal(sys_.ns)
    try:
        from strainbeam_ros.beam.linalg import solve as _solve
    except ImportError:
        def _solve(f, b):
            return sla.lu_solve(f, b)

    def solve():
        for _ in range(20 * reps):
            _solve(fac, b)
    assert isinstance(sys_, BeamSystem)
    out = tuple(med(f, repeat)[0] / reps for f in (resid, mff, hess, lu, tangent, solve))
    return out[:-1] + (out[-1] / 20, getattr(fac, "method", "lu"))


def fit_exponent(ns, ts):
    """Least-squares slope of log t against log n."""
    if len(ns) < 2:
        return float("nan")
    return float(np.polyfit(np.log(ns), np.log(ts), 1)[0])


def warm_up():
    """Load the compiled kernels (numba's on-disk cache, or a first-run
    compile) before anything is timed."""
    model = table1(10)
    bench_static(model, 1)
    bench_transient(model, tip_sine(model, 30.0, 20.0), 1e-3, 0.02, 1)
    bench_parts(model, tip_sine(model, 30.0, 20.0), 1)
    # 20 elements and more take the articulated solve (its kernels too)
    model = table1(20)
    bench_transient(model, tip_sine(model, 30.0, 20.0), 1e-3, 0.02, 1)


def table1_rows(elements, duration, repeat):
    warm_up()
    rows = []
    for n in elements:
        model = table1(n)
        dur = max(0.05, duration * min(1.0, 40.0 / n))    # bounded wall time at large n
        ts, sit, ssteps, tb = bench_static(model, repeat)
        loads = tip_sine(model, 30.0, 20.0)
        s1, i1, r1 = bench_transient(model, loads, 1e-3, dur, repeat)
        s2, i2, r2 = bench_transient(model, loads, 2.5e-3, dur, repeat)
        fac = bench_transient.factorizations
        tr, tm, th, tl, tt, tsv, meth = bench_parts(model, loads, repeat)
        rows.append(dict(n=n, static=ts, static_it=sit, static_steps=ssteps, build=tb,
                         step1=s1, evals1=i1, rtf1=r1, step25=s2, evals25=i2, rtf25=r2,
                         fac25=fac, resid=tr, mff=tm, hess=th, lu=tl, tangent=tt,
                         solve=tsv, method=meth))
    return rows


def hale_rows(duration, repeat):
    """The default wing's transient figures (bench_hale) at 16 and 20
    elements, dt 1 ms and 2.5 ms: what --reference compares."""
    rows = []
    for n in (16, 20):
        s1, i1, r1 = bench_hale(n, 1e-3, max(duration, 1.0), repeat)
        s2, i2, r2 = bench_hale(n, 2.5e-3, max(duration, 1.0), repeat)
        rows.append(dict(n=n, step1=s1, evals1=i1, rtf1=r1, step25=s2, evals25=i2, rtf25=r2))
    return rows


def bench_node(rate_hz, dt, seconds, repeat):
    """WingSim.tick on the default wing (start_static, no loads): median
    and 99th percentile tick time [s] over ``seconds`` of simulated time."""
    from strainbeam_ros.node.params import defaults
    from strainbeam_ros.node.sim import WingSim
    p = defaults()
    p.update(rate_hz=rate_hz, dt=dt, start_static=True)
    meds, p99s = [], []
    for _ in range(repeat):
        sim = WingSim.from_params(p, log=lambda *a, **k: None)
        for _ in range(10):
            sim.tick()
        times = []
        for _ in range(int(round(seconds * rate_hz))):
            t = time.perf_counter()
            sim.tick()
            times.append(time.perf_counter() - t)
        meds.append(float(np.median(times)))
        p99s.append(float(np.percentile(times, 99)))
    return statistics.median(meds), statistics.median(p99s)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--elements", type=int, nargs="+", default=[10, 20, 25, 50, 100, 200, 400])
    ap.add_argument("--duration", type=float, default=0.5, help="simulated seconds per run "
                    "(scaled down above 40 elements)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--reference", default=None,
                    help="checkout of an earlier revision to measure in a second process")
    ap.add_argument("--root", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--json", action="store_true",
                    help="only the Table 1 rows, as JSON (used by --reference)")
    ap.add_argument("--cpu-time", action="store_true",
                    help="time the Table 1 rows by this thread's CPU time instead of the "
                         "wall clock (a busy shared machine)")
    ap.add_argument("--table1-only", action="store_true",
                    help="only the Table 1 rows (and the reference), not the wing and node")
    args = ap.parse_args(argv)
    global clock
    if args.cpu_time:
        clock = time.thread_time
    if args.json:
        print(json.dumps(dict(machine=machine(),
                              rows=table1_rows(args.elements, args.duration, args.repeat),
                              hale=hale_rows(args.duration, args.repeat))))
        return
    mc = machine()
    print(f"strainbeam_ros benchmark: {mc['cpu']}, {mc['cores']} cores (load {mc['load']:.1f}), "
          f"BLAS {mc['blas']} {mc['threads'] or ''}, python {mc['python']}, "
          f"numpy {mc['numpy']}, numba {mc['numba']}; median of {args.repeat}")
    print("clock: this thread's CPU time (--cpu-time)" if args.cpu_time else "clock: wall time")
    print()
    print("Table 1 cantilever: static Sec. 3.1 case (solve_static(model, loads), BeamSystem "
          "built inside; build = that construction alone; it = Newton iterations, st = load "
          "steps); transient 30 sin(20 t) N tip load, rho_inf 0.9; parts: one residual "
          "evaluation, one M_FF = J^T M J, one load Hessian, one dense factorization of the "
          "iteration matrix, one whole refresh of the stepper's iteration matrix and one "
          "solve with it (method: articulated = the O(n) recursion of beam/articulated.py, "
          "else the dense Cholesky/LU; fac/step: refreshes per step)")
    hdr = (f"{'elements':>8} {'static [ms]':>11} {'build':>6} {'it':>3} {'st':>2} | "
           f"{'step 1ms [ms]':>13} {'evals':>5} {'RTF':>6} | "
           f"{'step 2.5ms [ms]':>15} {'evals':>5} {'RTF':>6} {'fac/step':>8} | "
           f"{'resid [ms]':>10} {'M_FF [ms]':>9} {'hess [ms]':>9} {'factor [ms]':>11} "
           f"{'refresh [ms]':>12} {'solve [ms]':>10} {'method':>11}")
    print(hdr)
    print("-" * len(hdr))
    rows = table1_rows(args.elements, args.duration, args.repeat)
    for r in rows:
        print(f"{r['n']:>8} {r['static'] * 1e3:>11.2f} {r['build'] * 1e3:>6.2f} "
              f"{r['static_it']:>3d} {r['static_steps']:>2d} | "
              f"{r['step1'] * 1e3:>13.3f} {r['evals1']:>5.2f} {r['rtf1']:>6.2f} | "
              f"{r['step25'] * 1e3:>15.3f} {r['evals25']:>5.2f} {r['rtf25']:>6.2f} "
              f"{r['fac25']:>8.3f} | "
              f"{r['resid'] * 1e3:>10.3f} {r['mff'] * 1e3:>9.3f} {r['hess'] * 1e3:>9.3f} "
              f"{r['lu'] * 1e3:>11.3f} {r['tangent'] * 1e3:>12.3f} {r['solve'] * 1e3:>10.4f} "
              f"{r['method']:>11}")
    big = [r for r in rows if 25 <= r["n"] <= 400]
    if len(big) >= 2:
        ns = [r["n"] for r in big]
        print(f"cost exponent over {ns[0]}..{ns[-1]} elements (time ~ n^p): "
              f"step 1 ms p = {fit_exponent(ns, [r['step1'] for r in big]):.2f}, "
              f"step 2.5 ms p = {fit_exponent(ns, [r['step25'] for r in big]):.2f}, "
              f"residual p = {fit_exponent(ns, [r['resid'] for r in big]):.2f}, "
              f"M_FF p = {fit_exponent(ns, [r['mff'] for r in big]):.2f}, "
              f"hess p = {fit_exponent(ns, [r['hess'] for r in big]):.2f}, "
              f"factor p = {fit_exponent(ns, [r['lu'] for r in big]):.2f}, "
              f"refresh p = {fit_exponent(ns, [r['tangent'] for r in big]):.2f}, "
              f"static p = {fit_exponent(ns, [r['static'] for r in big]):.2f}")
    growth = [r for r in rows if 50 <= r["n"] <= 400]
    if len(growth) >= 2:
        ns = [r["n"] for r in growth]
        print(f"growth, {ns[0]}..{ns[-1]} elements: step 1 ms p = "
              f"{fit_exponent(ns, [r['step1'] for r in growth]):.2f}, step 2.5 ms p = "
              f"{fit_exponent(ns, [r['step25'] for r in growth]):.2f} (target <= 1.2); "
              + ", ".join(f"{r['n']} elements dt 2.5 ms: {r['step25'] * 1e3:.3f} ms, RTF "
                          f"{r['rtf25']:.2f}" for r in growth if r["n"] == 200)
              + (" (target >= 3)" if any(r["n"] == 200 for r in growth) else ""))
    print("RTF = simulated time / wall time (>= 1: faster than real time). "
          "evals = Newton residual evaluations per step.")
    if args.reference:
        print()
        cmd = [sys.executable, os.path.abspath(__file__), "--json", "--root",
               os.path.abspath(args.reference), "--repeat", str(args.repeat),
               "--duration", str(args.duration), "--elements", *map(str, args.elements),
               *(["--cpu-time"] if args.cpu_time else [])]
        env = dict(os.environ, PYTHONPATH=os.path.abspath(args.reference))
        ref = json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True,
                                        text=True).stdout.splitlines()[-1])
        print(f"reference {args.reference} (same script, second process, numba "
              f"{ref['machine']['numba']}): its figures and the speed-up of this checkout")
        hdr = (f"{'elements':>8} | {'static [ms]':>11} {'x':>6} | {'step 1ms [ms]':>13} {'x':>6} | "
               f"{'step 2.5ms [ms]':>15} {'RTF':>6} {'x':>6} | {'resid [ms]':>10} {'x':>6} | "
               f"{'refresh [ms]':>12} {'x':>6}")
        print(hdr)
        print("-" * len(hdr))
        for r, o in zip(rows, ref["rows"]):
            print(f"{o['n']:>8} | {o['static'] * 1e3:>11.2f} {o['static'] / r['static']:>6.2f} | "
                  f"{o['step1'] * 1e3:>13.3f} {o['step1'] / r['step1']:>6.2f} | "
                  f"{o['step25'] * 1e3:>15.3f} {o['rtf25']:>6.2f} "
                  f"{o['step25'] / r['step25']:>6.2f} | "
                  f"{o['resid'] * 1e3:>10.3f} {o['resid'] / r['resid']:>6.2f} | "
                  f"{o['tangent'] * 1e3:>12.3f} {o['tangent'] / r['tangent']:>6.2f}")
        obig = [o for o in ref["rows"] if 25 <= o["n"] <= 400]
        if len(obig) >= 2:
            print(f"reference cost exponent (step 1 ms): "
                  f"{fit_exponent([o['n'] for o in obig], [o['step1'] for o in obig]):.2f}")
        og = [o for o in ref["rows"] if 50 <= o["n"] <= 400]
        if len(og) >= 2:
            print(f"reference growth, {og[0]['n']}..{og[-1]['n']} elements: step 1 ms p = "
                  f"{fit_exponent([o['n'] for o in og], [o['step1'] for o in og]):.2f}, "
                  f"step 2.5 ms p = "
                  f"{fit_exponent([o['n'] for o in og], [o['step25'] for o in og]):.2f}")
    if args.table1_only:
        return
    print()
    print("default wing (hale_wing.yaml, gravity, 1 g start, 20 N sin(t) tip load), "
          "per 100 Hz tick = step time x substeps")
    hdr = (f"{'elements':>8} | {'step 1ms [ms]':>13} {'evals':>5} {'tick [ms]':>9} {'RTF':>5} | "
           f"{'step 2.5ms [ms]':>15} {'evals':>5} {'tick [ms]':>9} {'RTF':>5}")
    print(hdr)
    print("-" * len(hdr))
    hrows = hale_rows(args.duration, args.repeat)
    for h in hrows:
        n, s1, i1, r1, s2, i2, r2 = (h[k] for k in ("n", "step1", "evals1", "rtf1", "step25",
                                                    "evals25", "rtf25"))
        print(f"{n:>8} | {s1 * 1e3:>13.3f} {i1:>5.2f} {s1 * 1e4:>9.2f} {r1:>5.2f} | "
              f"{s2 * 1e3:>15.3f} {i2:>5.2f} {s2 * 4e3:>9.2f} {r2:>5.2f}")
    if args.reference:
        print(f"reference {args.reference}, the same rows: step [ms] (speed-up of this checkout)")
        for h, o in zip(hrows, ref["hale"]):
            print(f"{o['n']:>8} | {o['step1'] * 1e3:>13.3f} ({o['step1'] / h['step1']:.2f}x) "
                  f"evals {o['evals1']:.2f} | {o['step25'] * 1e3:>9.3f} "
                  f"({o['step25'] / h['step25']:.2f}x) evals {o['evals25']:.2f}")
    print()
    print("wing_node core (WingSim.tick, default wing, start_static, outputs made every tick, "
          "no publishing): tick time [ms]")
    hdr = f"{'rate_hz':>7} {'dt [ms]':>7} | {'median':>7} {'p99':>7} {'period':>7}"
    print(hdr)
    print("-" * len(hdr))
    for rate, dt in ((100.0, 2.5e-3), (100.0, 1e-3), (1000.0, 1e-3)):
        tmed, t99 = bench_node(rate, dt, 2.0, args.repeat)
        print(f"{rate:>7.0f} {dt * 1e3:>7.1f} | {tmed * 1e3:>7.3f} {t99 * 1e3:>7.3f} "
              f"{1e3 / rate:>7.2f}")
    print()
    print("body motion (default wing, dt 2.5 ms, each from its equilibrium): step and one "
          "residual evaluation without / with a held body motion (roll 0.5, pitch -0.3 rad/s, "
          "1.5 g up), one root wrench + IMU evaluation")
    hdr = (f"{'elements':>8} | {'step [ms]':>9} {'+motion':>8} | {'residual [ms]':>13} "
           f"{'+motion':>8} | {'outputs() [ms]':>14}")
    print(hdr)
    print("-" * len(hdr))
    for n in (16, 20):
        s0, s1, r0, r1, to = bench_body_motion(n, 2.5e-3, max(args.duration, 1.0), args.repeat)
        print(f"{n:>8} | {s0 * 1e3:>9.2f} {s1 * 1e3:>8.2f} | {r0 * 1e3:>13.3f} {r1 * 1e3:>8.3f} | "
              f"{to * 1e3:>14.3f}")
    print()
    tc, tsp = bench_exp(20, args.repeat)
    print(f"element exponentials (40 joints, order 1 + directional): {tc * 1e3:.3f} ms; "
          f"scipy expm + expm_frechet: {tsp / tc:.0f}x slower")


if __name__ == "__main__":
    main()
