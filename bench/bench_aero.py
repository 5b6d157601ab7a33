#!/usr/bin/env python3
"""Speed of the aeroelastic step: printed figures only (no pass/fail).

The flying wing (config/hale_wing_flight.yaml: the default wing with air
loads, Peters inflow with 8 states per strip, trimmed at 25 m/s) from its
static aeroelastic equilibrium, with a held body motion (roll 0.5 rad/s,
pitch -0.3 rad/s), a vertical sine gust (1 m/s, 1 Hz, convected with the
freestream) and the aileron at 2 deg:

* the step time (median, mean, 99th percentile and largest step, wall
  clock; median and 99th percentile of the thread CPU time) at dt = 1 ms
  and 2.5 ms, the real-time factor, Newton residual evaluations, full
  tangent refreshes and factorizations (with beam/aero_step.py's mass-only
  refreshes) per step; the same for the one-node aircraft
  (config/hale_aircraft.yaml: both wings and the tail, air loads on, the
  same motion, gust and 2 deg on every flap) at dt = 4 ms (250 Hz);
* one step from a saved state without a refresh (with and without the
  gust field) and one iteration of the compiled aeroelastic Newton loop;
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
  ``git worktree add /tmp/aero-ref 80c9aa2``) the same figures measured in a
  second process that imports that checkout, run at the same time as this
  one (both under the same machine load), and the speed-up ratios.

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
#: the one-node aircraft (node/aircraft.py, test/node/test_aircraft_node.py)
AIRCRAFT = os.path.join(HERE, "..", "config", "hale_aircraft.yaml")


def gust(t, p, V=25.0):
    """Vertical sine gust 1 m/s at 1 Hz convected along -x_B at V [m/s]:
    (n, 3) velocity and rate at the points p."""
    ph = 2 * np.pi * (t + p[:, 0] / V)
    vg = np.zeros_like(p)
    vgd = np.zeros_like(p)
    vg[:, 2] = np.sin(ph)
    vgd[:, 2] = 2 * np.pi * np.cos(ph)
    return vg, vgd


def flying(count=None, model_file=MODEL):
    """The trimmed flying wing (or the aircraft of ``model_file``), moving;
    ``count``: a dict that counts tangent refreshes (key 'tangent')."""
    model = load_model(model_file)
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


def run_steps(dt, duration, model_file=MODEL):
    count = dict(tangent=0)
    tr = flying(count, model_file)
    for _ in range(20):                 # leave the start (first factorization, compiles)
        tr.step(dt)
    count["tangent"] = 0
    f0 = tr.stats["factorizations"]
    n = int(round(duration / dt))
    steps, cpu, its = [], [], []
    for _ in range(n):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        tr.step(dt)
        steps.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
        its.append(tr.stats["iterations"])
    return dict(step=float(np.median(steps)), mean=float(np.mean(steps)),
                p99=float(np.percentile(steps, 99)), worst=float(np.max(steps)),
                cpu_step=float(np.median(cpu)), cpu_p99=float(np.percentile(cpu, 99)),
                evals=float(np.mean(its)), tangents=count["tangent"] / n,
                refactors=(tr.stats["factorizations"] - f0) / n)


def per_call(f, repeat, number):
    f()
    return min(timeit_once(f, number) for _ in range(max(repeat, 3)))


def timeit_once(f, number):
    """Thread CPU time per call [s] (a busy machine's preemption does not
    enter; the same clock for the reference revision)."""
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
    # one step from a saved state with the iteration matrix kept (no
    # refresh): the iteration path alone, with and without the gust field
    s0, lu = tr.state, tr._lu
    mass = tr.__dict__.get("_aero_mass")    # (beam/aero_step.py's refresh cache)

    def one_step():
        tr._state, tr._lu, tr._lu_h = s0, lu, h
        if mass is not None:
            tr._aero_mass = mass
        tr.step(h)
    step_gust = per_call(one_step, repeat, 100)
    evals_gust = tr.stats["iterations"]
    tr.set_inputs(gust=None)
    step_still = per_call(one_step, repeat, 100)
    evals_still = tr.stats["iterations"]
    tr.set_inputs(gust=gust)
    one_step()
    tr._state, tr._lu, tr._lu_h = s0, lu, h
    return dict(step_gust=step_gust, evals_gust=evals_gust, step_still=step_still,
                evals_still=evals_still, kernel_iteration=kernel_iteration(tr, h), 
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


def kernel_iteration(tr, h):
    """One iteration (residual and correction) of the compiled aeroelastic
    Newton loop (beam/aero_step.py) at the current state without a gust
    field [s], or None (a revision without it): the kernel called with
    max_iter 2 minus max_iter 1 (the dispatch cancels)."""
    try:
        from strainbeam_ros.beam import aero_step
    except ImportError:
        return None
    eom, aero = tr._eom, tr.aero
    bufs, sb = aero_step._buffers(tr)
    terms = eom.load_terms(tr.loads, tr.t, tr.body_state(tr.t))
    strips = aero.kernel_args(tr._flaps(tr.t), tr._air(tr.t))
    fac = aero_step._factors(tr._lu, aero, tr.sys.ns)
    am, af, gamma, beta = tr.am, tr.af, tr.gamma, tr.beta
    bp, gp = (1 - am) / (beta * h * h * (1 - af)), gamma / (beta * h)
    cmu = h * gamma * (1 - af) / (1 - am)

    def run(max_iter):
        s = tr.state
        info = np.array([1.0, 0.0, np.inf, 0.0, 0.0, 0.0, 0.0])
        aero.newton_kernel(*eom.newton_topo, *terms, *eom.mass, *strips, False, s.q.copy(),
                           s.v.copy(), s.qdd.copy(), s.mu.copy(), s.mud.copy(), *fac, True,
                           bp, gp, cmu, 1.0, 1e-12, 0.0, max_iter, np.inf, info, *bufs, *sb)
    one = min(timeit_once(lambda: run(1), 200) for _ in range(5))
    two = min(timeit_once(lambda: run(2), 200) for _ in range(5))
    return max(two - one, 0.0)


def measure(duration, repeat):
    out = dict(machine=machine(), parts=parts(repeat))
    for dt in (1e-3, 2.5e-3):
        runs = [run_steps(dt, duration) for _ in range(repeat)]
        out[f"{dt:g}"] = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    runs = [run_steps(4e-3, 4 * duration, AIRCRAFT) for _ in range(repeat)]
    out["aircraft"] = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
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
    proc = None
    if args.reference and not args.json:
        # the reference runs at the same time, in a second process: both see
        # the same machine load (on a shared machine, one after the other
        # does not: unchanged functions differed by 1.5x between the two)
        cmd = [sys.executable, os.path.abspath(__file__), "--json", "--root",
               os.path.abspath(args.reference), "--repeat", str(args.repeat),
               "--duration", str(args.duration)]
        env = dict(os.environ, PYTHONPATH=os.path.abspath(args.reference))
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
    res = measure(args.duration, args.repeat)
    if args.json:
        print(json.dumps(res))
        return
    ref = None
    if proc is not None:
        out, _ = proc.communicate()
        if proc.returncode != 0:
            raise SystemExit(f"reference run failed (exit {proc.returncode})")
        ref = json.loads(out.splitlines()[-1])
    mc = res["machine"]
    p = res["parts"]
    print(f"strainbeam_ros aero benchmark: {mc['cpu']}, {mc['cores']} cores "
          f"(load {mc['load']:.1f}), BLAS {mc['blas']} ({mc['threads']} thread), python "
          f"{mc['python']}, numpy {mc['numpy']}, numba {mc['numba']}; median of {args.repeat}")
    print(f"flying wing (hale_wing_flight.yaml): {p['n_strain']} strains, {p['n_strips']} strips, "
          f"{p['n_states']} inflow states; roll 0.5 + pitch -0.3 rad/s, 1 m/s 1 Hz gust, "
          f"aileron 2 deg; {args.duration:g} s simulated per run")
    if ref is not None:
        print(f"reference: {args.reference} (same script, second process at the same time, numba "
              f"{ref['machine']['numba']}, load {ref['machine']['load']:.1f}); x = reference / this")
    print()
    hdr = (f"{'case':<14} | {'step [ms]':>9} {'mean':>6} {'p99':>6} {'max':>6} {'cpu':>6} "
           f"{'cpu p99':>7} {'RTF':>5} "
           f"{'evals':>5} {'tangents':>8} {'refac':>5}"
           + (f" | {'ref step':>8} {'ref mean':>8} {'ref p99':>8} {'ref cpu99':>9} "
              f"{'ref tang':>8} {'x med':>5} {'x mean':>6}" if ref else ""))
    print(hdr)
    print("-" * len(hdr))
    cases = [(f"wing dt {dt * 1e3:g} ms", f"{dt:g}", dt) for dt in (1e-3, 2.5e-3)]
    cases.append(("aircraft 4 ms", "aircraft", 4e-3))
    for label, key, dt in cases:
        r = res[key]
        line = (f"{label:<14} | {r['step'] * 1e3:>9.3f} {r['mean'] * 1e3:>6.3f} "
                f"{r['p99'] * 1e3:>6.2f} {r['worst'] * 1e3:>6.1f} {r['cpu_step'] * 1e3:>6.3f} "
                f"{r['cpu_p99'] * 1e3:>7.3f} {dt / r['mean']:>5.2f} "
                f"{r['evals']:>5.2f} {r['tangents']:>8.3f} {r['refactors']:>5.3f}")
        if ref:
            o = ref[key]
            line += (f" | {o['step'] * 1e3:>8.3f} {o['mean'] * 1e3:>8.3f} "
                     f"{o.get('p99', float('nan')) * 1e3:>8.2f} "
                     f"{o.get('cpu_p99', float('nan')) * 1e3:>9.3f} {o['tangents']:>8.3f} "
                     f"{o['step'] / r['step']:>5.1f} {o['mean'] / r['mean']:>6.1f}")
        print(line)
    print("step = median step, mean, 99th percentile and max over the run [ms] (wall clock); "
          "cpu, cpu p99 = median and 99th percentile of the step's thread CPU time [ms] (what a "
          "busy machine's preemption does not inflate); RTF = dt / "
          "mean step; evals = residual evaluations per step; tangents = iteration-matrix "
          "refreshes (Transient._tangent_aero) per step; refac = factorizations per step (with "
          "the mass-only refreshes of beam/aero_step.py) (wing: hale_wing_flight.yaml; aircraft: hale_aircraft.yaml, "
          f"both wings and the tail, {4 * args.duration:g} s simulated per run)")
    print()
    names = (("step_gust", "Transient.step, no refresh, gust field (evals: {evals_gust})"),
             ("step_still", "Transient.step, no refresh, no gust (evals: {evals_still})"),
             ("kernel_iteration", "one iteration of the compiled aero Newton loop (no gust)"),
             ("strip_loads", "AeroModel.strip_loads (Python API, one call)"),
             ("node_jacobians", "AeroModel.node_jacobians (H, H', H'', mu)"),
             ("linear_blocks", "AeroModel.linear_blocks, moving, no inputs (tangent refresh)"),
             ("linear_blocks_rest", "AeroModel.linear_blocks at rest with inputs (flutter)"),
             ("iteration_blocks", "AeroModel.iteration_blocks (air part of a refresh)"),
             ("residual", "Transient._residual (structure + air, Python driven)"),
             ("tangent", "Transient._tangent_aero (whole refresh, coupled LU)"))
    hdr = f"{'one call (flying wing, dt 1 ms; thread CPU time)':<62} | {'[ms]':>8}" + (
        f" | {'ref [ms]':>8} {'x':>6}" if ref else "")
    print(hdr)
    print("-" * len(hdr))

    def ms(x):
        return f"{x * 1e3:>8.3f}" if x is not None else f"{'-':>8}"
    for k, label in names:
        x = p.get(k)
        line = f"{label.format(**p) if k in p else label:<62} | {ms(x)}"
        if ref:
            o = ref["parts"].get(k)
            line += f" | {ms(o)} " + (f"{o / x:>6.1f}" if o and x else f"{'-':>6}")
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
