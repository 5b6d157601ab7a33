#!/usr/bin/env python3
"""Peer comparison: the Table 1 beam stepped by this solver and by SHARPy 2.4.

Printed figures only (no pass/fail).  SHARPy (Imperial College London, the
geometrically exact displacement-based beam of its Fortran library xbeam)
is NOT part of this repository: build it outside (docs/performance.md,
"Peer: SHARPy 2.4") and point this script at it with ``--sharpy DIR`` or
``SHARPY_DIR``; without it the script says so and exits 0.

The case (bench/bench.py ``table1`` / ``tip_sine``): the paper's Table 1
cantilever, 1 m, clamped at x = 0, 20 elements, a 30 sin(20 t) N tip load
along z (Eq. 71), dt = 1 ms, ``--duration`` simulated seconds from rest.

* SHARPy side, in a second process (``--sharpy-python``, default
  ``DIR/../venv/bin/python``: SHARPy pins numpy < 2 and scipy < 1.14) that
  imports SHARPy from DIR: BeamLoader reads the case from .fem.h5/.dyn.h5
  files written to a temporary directory (setup, not timed), then the loop
  DynamicCoupled runs for a structural-only case (the tip force from the
  .dyn.h5 file into the step's unsteady_applied_forces, then
  NonLinearDynamicPrescribedStep.run, then add_step) is timed per step.
  Printed per step: the whole loop, NonLinearDynamicPrescribedStep.run
  alone (the xbeam call plus SHARPy's own state-to-displacement and
  position integration in Python), and the xbeam library call
  (cbeam3_solv_nlndyn_step_python, the Fortran Newton iterations) alone;
  the ratios are given for run() and for the xbeam call (the smallest
  SHARPy figure, so the conservative ratio), in wall and CPU time (CPU
  time of the process, less disturbed by other jobs on a shared machine).
  SHARPy's sharpy.solvers package imports every solver, among them the
  aerodynamic ones (UVLM library) and modal/plot ones (mayavi's tvtk); the
  structural run needs neither, so the two modules it uses are imported
  without that package initialiser (``_import_structural``).
  Beam properties: EA 1e6 N, GJ 80 N m^2, EI_y 50 N m^2 (the z bending),
  EI_z 1250 N m^2, shear stiffness GA_y = GA_z = ``--ga`` (1e8 N: the
  strain-based beam has no shear strain; the shear part of the tip
  deflection is F L / GA = 3e-7 m), m 0.1 kg/m, J = diag(1.3e-4, 5e-6,
  1.25e-4) kg m.  Elements: SHARPy's are 3-noded (quadratic), ours have
  one constant-strain set per element, so the meshes cannot match in both
  counts: SHARPy runs with 20 elements (41 nodes, 240 unknowns: same
  element count) and with 10 elements (21 nodes, 120 unknowns: same node
  count); ours has 20 elements, 21 nodes, 80 unknowns.  Time integration:
  xbeam's Newmark with gamma = 1/2 + ``--newmark-damp``, beta = (gamma +
  1/2)^2 / 4; default SHARPy's own 1e-4 (nearly the trapezoidal rule,
  second order like our generalized-alpha at rho_inf 0.9).  0.0526 gives
  the same spectral radius at infinity as ours, (1 - damp) / (1 + damp) =
  0.9, but Newmark with gamma > 1/2 is first order and damps the bending
  modes: the tip histories then differ by about 1.6 % instead of 0.4 %,
  at the same speed.  Newton until the correction falls below
  ``--min-delta`` (1e-6) times the first one (xbeam's criterion; 3
  iterations per step, 1 % of the steps 4; ours: relative residual 1e-6).  Loads: SHARPy's
  structural step takes follower forces only (nodal forces in the
  material frame B), so the SHARPy case has a follower tip load; ours is
  measured with both the dead load of bench.py (the issue's target case)
  and the follower one (the same physics as SHARPy's, used for the
  agreement figure).
* our side, in this process (the checkout of this script, or ``--root
  DIR`` like bench/bench.py): ``Transient(rho_inf=0.9)`` stepped with
  ``step(dt)``, median per step over ``--repeat`` runs (before and after
  the SHARPy runs).

Agreement: the tip displacement (x, z) histories of the two codes under the
follower load; the largest difference over the run relative to the largest
tip z excursion.  They are independent codes with different beam theories
(displacement-based with shear, 3-noded elements, Newmark vs strain-based,
constant-strain elements, generalized-alpha): a few % would not be
surprising; measured 0.36 % (SHARPy's 20- and 10-element answers agree to
0.004 %, so the difference is mostly our 20-element mesh).

Usage:
    python3 bench/bench_sharpy.py [--sharpy DIR] [--sharpy-python PY] [--root DIR]
                                  [--duration 0.5] [--repeat 3] [--json]
"""

import argparse
import json
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")   # xbeam is built with OpenMP
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))

# the Table 1 section (test/beams.py TABLE1, bench/bench.py table1)
EA, GJ, EIY, EIZ, MASS = 1.0e6, 80.0, 50.0, 1250.0, 0.1
INERTIA = (1.3e-4, 5.0e-6, 1.25e-4)
LENGTH, AMPLITUDE, OMEGA = 1.0, 30.0, 20.0


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sharpy", default=os.environ.get("SHARPY_DIR"),
                   help="SHARPy 2.4 source tree with lib/xbeam/lib/libxbeam.so built "
                        "(default $SHARPY_DIR)")
    p.add_argument("--sharpy-python", default=os.environ.get("SHARPY_PYTHON"),
                   help="Python with SHARPy's dependencies (default $SHARPY_PYTHON, "
                        "else DIR/../venv/bin/python, else DIR/venv/bin/python)")
    p.add_argument("--root", default=os.path.join(HERE, ".."),
                   help="checkout whose strainbeam_ros is measured")
    p.add_argument("--elements", type=int, default=20)
    p.add_argument("--dt", type=float, default=1e-3)
    p.add_argument("--duration", type=float, default=0.5, help="simulated time [s]")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--ga", type=float, default=1e8, help="SHARPy shear stiffness [N]")
    p.add_argument("--newmark-damp", type=float, default=1e-4)
    p.add_argument("--min-delta", type=float, default=1e-6)
    p.add_argument("--json", action="store_true")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--sharpy-elements", type=int, nargs="+", help=argparse.SUPPRESS)
    return p.parse_args(argv)


# ---------------------------------------------------------------- SHARPy side
def _import_structural(sharpy_dir):
    """SHARPy's BeamLoader and NonLinearDynamicPrescribedStep modules.

    ``sharpy/solvers/__init__.py`` imports every solver module (the UVLM
    library, tvtk); a package object with the same ``__path__`` registered
    first lets the two structural modules (and the base class they name)
    import alone.  Nothing of SHARPy is changed."""
    import types
    sys.path.insert(0, sharpy_dir)
    import sharpy  # noqa: F401
    pkg = types.ModuleType("sharpy.solvers")
    pkg.__path__ = [os.path.join(sharpy_dir, "sharpy", "solvers")]
    sys.modules["sharpy.solvers"] = pkg
    import importlib
    for name in ("_basestructural", "beamloader", "nonlineardynamicprescribedstep"):
        importlib.import_module("sharpy.solvers." + name)
    import sharpy.utils.solver_interface as si
    from sharpy.presharpy.presharpy import PreSharpy
    return si, PreSharpy


def _write_case(route, name, ne, ga, n_steps, dt):
    """The .fem.h5 / .dyn.h5 input files of SHARPy's BeamLoader for the
    Table 1 cantilever with ne 3-noded elements along the A-frame x axis,
    clamped at node 0; the tip force (0, 0, 30 sin(20 t)) N in the tip
    node's material frame B (follower) at t = (i + 1) dt for step i + 1."""
    import h5py
    nn = 2 * ne + 1
    x = np.linspace(0.0, LENGTH, nn)
    conn = np.array([[2 * i, 2 * i + 2, 2 * i + 1] for i in range(ne)], dtype=int)
    stiff = np.diag([EA, ga, ga, GJ, EIY, EIZ])[None]
    mass = np.diag([MASS, MASS, MASS, *INERTIA])[None]
    delta = np.zeros((ne, 3, 3))
    delta[:, :, 1] = 1.0                      # local y along A-frame y: B z along A z
    bc = np.zeros((nn, 1), dtype=int)
    bc[0], bc[-1] = 1, -1
    fem = {"coordinates": np.column_stack((x, 0 * x, 0 * x)), "connectivities": conn,
           "num_node_elem": 3, "num_node": nn, "num_elem": ne, "stiffness_db": stiff,
           "elem_stiffness": np.zeros(ne, dtype=int), "mass_db": mass,
           "elem_mass": np.zeros(ne, dtype=int), "frame_of_reference_delta": delta,
           "structural_twist": np.zeros((ne, 3)), "boundary_conditions": bc,
           "beam_number": np.zeros(ne, dtype=int), "app_forces": np.zeros((nn, 6))}
    with h5py.File(os.path.join(route, name + ".fem.h5"), "w") as fh:
        for k, v in fem.items():
            fh.create_dataset(k, data=v)
    forces = np.zeros((n_steps, nn, 6))
    forces[:, -1, 2] = AMPLITUDE * np.sin(OMEGA * dt * np.arange(1, n_steps + 1))
    with h5py.File(os.path.join(route, name + ".dyn.h5"), "w") as fh:
        fh.create_dataset("dynamic_forces", data=forces)
        fh.create_dataset("for_vel", data=np.zeros((n_steps, 6)))
        fh.create_dataset("for_acc", data=np.zeros((n_steps, 6)))


def sharpy_child(args):
    """Runs inside SHARPy's Python; prints one JSON line."""
    import configobj
    si, PreSharpy = _import_structural(os.path.abspath(args.sharpy))
    import sharpy.structure.utils.xbeamlib as xbeamlib
    n_steps = int(round(args.duration / args.dt))
    out = {"version": __import__("sharpy.version", fromlist=["x"]).__version__,
           "numpy": np.__version__, "cases": []}
    for ne in args.sharpy_elements:
        runs = []
        for rep in range(args.repeat):
            with tempfile.TemporaryDirectory() as route:
                name = f"table1_{ne}"
                _write_case(route, name, ne, args.ga, n_steps, args.dt)
                t_setup = time.perf_counter()
                settings = configobj.ConfigObj()
                settings["SHARPy"] = {"case": name, "route": route, "flow": ["BeamLoader"],
                                      "write_screen": "off", "write_log": "off",
                                      "log_folder": route + "/output", "log_file": name + ".log"}
                settings["BeamLoader"] = {"unsteady": "on", "orientation": [1.0, 0, 0, 0]}
                data = PreSharpy(settings)
                loader = si.initialise_solver("BeamLoader")
                loader.initialise(data)
                data = loader.run()
                solver = si.initialise_solver("NonLinearDynamicPrescribedStep")
                solver.initialise(data, {"print_info": "off", "max_iterations": 100,
                                         "num_load_steps": 1, "delta_curved": 1e-1,
                                         "min_delta": args.min_delta, "abs_threshold": 1e-13,
                                         "newmark_damp": args.newmark_damp,
                                         "gravity_on": "off", "dt": args.dt,
                                         "num_steps": n_steps})
                t_setup = time.perf_counter() - t_setup
                beam = data.structure
                tip = beam.num_node - 1
                # the xbeam call alone: a timer around the library function
                # (cbeam3_step_nlndyn looks it up on the CDLL at every call)
                xb_time = [0.0, 0.0]
                xb_lib = xbeamlib.xbeamlib
                if "cbeam3_solv_nlndyn_step_python" in xb_lib.__dict__:
                    del xb_lib.cbeam3_solv_nlndyn_step_python
                xb_fn = xb_lib.cbeam3_solv_nlndyn_step_python

                def timed(*a, _fn=xb_fn, _acc=xb_time):
                    t, c = time.perf_counter(), time.process_time()
                    _fn(*a)
                    _acc[0] += time.perf_counter() - t
                    _acc[1] += time.process_time() - c
                xb_lib.cbeam3_solv_nlndyn_step_python = timed
                hist = np.zeros((n_steps, 3))
                t_run = c_run = 0.0
                t0 = time.perf_counter()
                # the structural part of DynamicCoupled.time_loop for a case
                # without aerodynamics (DynamicCoupled.map_forces adds the
                # .dyn.h5 force of step ts - 1 to the step's unsteady forces)
                for ts in range(1, n_steps + 1):
                    data.ts = ts
                    kstep = beam.timestep_info[-1].copy()
                    kstep.steady_applied_forces.fill(0.0)
                    kstep.unsteady_applied_forces[:] = beam.dynamic_input[ts - 1]["dynamic_forces"]
                    tr, cr = time.perf_counter(), time.process_time()
                    data = solver.run(structural_step=kstep, dt=args.dt)
                    t_run += time.perf_counter() - tr
                    c_run += time.process_time() - cr
                    solver.add_step()
                    beam.timestep_info[-1] = kstep
                    hist[ts - 1] = kstep.pos[tip]
                t_loop = time.perf_counter() - t0
            if not np.all(np.isfinite(hist)):
                raise RuntimeError(f"SHARPy ({ne} elements) diverged")
            del xb_lib.cbeam3_solv_nlndyn_step_python
            runs.append((t_loop / n_steps, t_run / n_steps, t_setup, hist, c_run / n_steps,
                         xb_time[0] / n_steps, xb_time[1] / n_steps))
        out["cases"].append({
            "elements": ne, "nodes": 2 * ne + 1, "unknowns": 6 * 2 * ne,
            "loop": statistics.median(r[0] for r in runs),
            "run": statistics.median(r[1] for r in runs),
            "setup": statistics.median(r[2] for r in runs),
            "run_cpu": statistics.median(r[4] for r in runs),
            "xbeam": statistics.median(r[5] for r in runs),
            "xbeam_cpu": statistics.median(r[6] for r in runs),
            "tip": runs[-1][3].tolist()})
    print("JSON " + json.dumps(out))


def sharpy_python(args):
    if args.sharpy_python:
        return args.sharpy_python
    for cand in (os.path.join(args.sharpy, "..", "venv", "bin", "python"),
                 os.path.join(args.sharpy, "venv", "bin", "python")):
        if os.path.exists(cand):
            return os.path.abspath(cand)
    return sys.executable


def run_sharpy(args, elements):
    cmd = [sharpy_python(args), os.path.abspath(__file__), "--child", "--sharpy", args.sharpy,
           "--dt", str(args.dt), "--duration", str(args.duration), "--repeat", str(args.repeat),
           "--ga", str(args.ga), "--newmark-damp", str(args.newmark_damp),
           "--min-delta", str(args.min_delta), "--sharpy-elements", *map(str, elements)]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    for line in res.stdout.splitlines():
        if line.startswith("JSON "):
            return json.loads(line[5:])
    raise RuntimeError(f"SHARPy run failed ({res.returncode}):\n{res.stdout[-2000:]}\n"
                       f"{res.stderr[-4000:]}")


# ---------------------------------------------------------------- our side
def ours(args, follower):
    """Median step time [s] and the tip position history (n_steps, 3) [m]
    of our Transient on the Table 1 beam (bench.py's table1/tip_sine, or the
    same load as a follower one); only ``step`` is timed."""
    sys.path.insert(0, os.path.abspath(args.root))
    sys.path.insert(0, HERE)
    from bench import table1, tip_sine
    from strainbeam_ros.beam.loads import LoadSet, PointLoad, Signal
    from strainbeam_ros.beam.transient import Transient
    model = table1(args.elements)
    tipn = model.stations["tip"].node
    if follower:
        loads = LoadSet([PointLoad(tipn, np.array([0, 0, AMPLITUDE]), np.zeros(3), True,
                                   Signal("sine", omega=OMEGA))])
    else:
        loads = tip_sine(model, AMPLITUDE, OMEGA)
    n = int(round(args.duration / args.dt))
    warm = Transient(model, loads, rho_inf=0.9)     # compiled kernels loaded/compiled
    for _ in range(20):
        warm.step(args.dt)
    times, hist = [], None
    for _ in range(args.repeat):
        sim = Transient(model, loads, rho_inf=0.9)
        h = np.zeros((n, 3))
        wall = cpu = 0.0
        for i in range(n):
            t0, c0 = time.perf_counter(), time.process_time()
            sim.step(args.dt)
            wall += time.perf_counter() - t0
            cpu += time.process_time() - c0
            h[i] = sim.H[tipn, 0]         # not timed (may evaluate the kinematics)
        times.append((wall / n, cpu / n))
        hist = h
    return times, hist


def main():
    args = parse()
    if args.child:
        sharpy_child(args)
        return 0
    lib = args.sharpy and os.path.join(args.sharpy, "lib", "xbeam", "lib", "libxbeam.so")
    if not args.sharpy or not os.path.isfile(lib):
        print("bench_sharpy: SHARPy not found (give --sharpy DIR or SHARPY_DIR, a SHARPy 2.4 "
              "tree with lib/xbeam/lib/libxbeam.so built; see docs/performance.md); "
              "nothing measured.")
        return 0
    from _machine import machine
    print(machine())
    n = args.elements
    # ours before and after SHARPy (the machine is shared: both halves count)
    dead_t, _ = ours(args, False)
    fol_t, fol_h = ours(args, True)
    sh = run_sharpy(args, [n, (n + 1) // 2])
    dead_t2, dead_h = ours(args, False)
    fol_t2, _ = ours(args, True)
    med = lambda ts, k: statistics.median(t[k] for t in ts)  # noqa: E731
    dead, dead_cpu = med(dead_t + dead_t2, 0), med(dead_t + dead_t2, 1)
    fol, fol_cpu = med(fol_t + fol_t2, 0), med(fol_t + fol_t2, 1)
    steps = int(round(args.duration / args.dt))
    print(f"Table 1 beam, 1 m, tip load 30 sin(20 t) N along z, dt {args.dt * 1e3:g} ms, "
          f"{steps} steps ({args.duration:g} s) from rest; per-step medians of {args.repeat} "
          f"runs (ours: {2 * args.repeat}, before and after SHARPy); wall [cpu] ms")
    print(f"  ours ({n} elements, {n + 1} nodes, {4 * n} unknowns, generalized-alpha "
          f"rho_inf 0.9, tol 1e-6): dead load (bench.py) {dead * 1e3:.4f} [{dead_cpu * 1e3:.4f}], "
          f"follower load {fol * 1e3:.4f} [{fol_cpu * 1e3:.4f}]")
    print(f"  SHARPy {sh['version']} NonLinearDynamicPrescribedStep (xbeam cbeam3, Newmark "
          f"damp {args.newmark_damp:g}, min_delta {args.min_delta:g}, GA {args.ga:g} N, "
          f"follower load; numpy {sh['numpy']}):")
    res = {"ours_dead_ms": dead * 1e3, "ours_follower_ms": fol * 1e3,
           "ours_dead_cpu_ms": dead_cpu * 1e3, "ours_follower_cpu_ms": fol_cpu * 1e3,
           "sharpy": []}
    tz = np.max(np.abs(fol_h[:, 2]))
    for c in sh["cases"]:
        h = np.asarray(c["tip"])
        dz = np.max(np.abs(h[:, 2] - fol_h[:, 2])) / tz
        dx = np.max(np.abs(h[:, 0] - fol_h[:, 0])) / tz
        rms = np.sqrt(np.mean((h[:, 2] - fol_h[:, 2]) ** 2)) / tz
        print(f"    {c['elements']:3d} elements, {c['nodes']} nodes, {c['unknowns']} unknowns: "
              f"xbeam call {c['xbeam'] * 1e3:.3f} [{c['xbeam_cpu'] * 1e3:.3f}], run() "
              f"{c['run'] * 1e3:.3f} [{c['run_cpu'] * 1e3:.3f}], whole loop {c['loop'] * 1e3:.3f}"
              f" (setup {c['setup'] * 1e3:.0f} ms, not counted)")
        print(f"        SHARPy / ours (dead load): xbeam call {c['xbeam'] / dead:.0f}x "
              f"[{c['xbeam_cpu'] / dead_cpu:.0f}x], run() {c['run'] / dead:.0f}x "
              f"[{c['run_cpu'] / dead_cpu:.0f}x]; (follower load): xbeam call "
              f"{c['xbeam'] / fol:.0f}x [{c['xbeam_cpu'] / fol_cpu:.0f}x], run() "
              f"{c['run'] / fol:.0f}x [{c['run_cpu'] / fol_cpu:.0f}x]")
        print(f"        tip vs ours (follower): max |dz| {100 * dz:.2f} % (rms {100 * rms:.2f} %),"
              f" max |dx| {100 * dx:.2f} % of max |z_tip| {tz:.4f} m; z({args.duration:g} s) "
              f"SHARPy {h[-1, 2]:.5f} m, ours {fol_h[-1, 2]:.5f} m")
        res["sharpy"].append(dict(elements=c["elements"], nodes=c["nodes"],
                                  run_ms=c["run"] * 1e3, run_cpu_ms=c["run_cpu"] * 1e3,
                                  loop_ms=c["loop"] * 1e3,
                                  ratio_dead=c["run"] / dead, ratio_follower=c["run"] / fol,
                                  ratio_dead_cpu=c["run_cpu"] / dead_cpu,
                                  xbeam_ms=c["xbeam"] * 1e3, xbeam_cpu_ms=c["xbeam_cpu"] * 1e3,
                                  ratio_xbeam_dead=c["xbeam"] / dead,
                                  ratio_xbeam_dead_cpu=c["xbeam_cpu"] / dead_cpu,
                                  tip_dz_rel=dz, tip_dz_rms=rms, tip_dx_rel=dx))
    if len(sh["cases"]) > 1:
        h0, h1 = (np.asarray(c["tip"]) for c in sh["cases"][:2])
        print(f"  (SHARPy, {sh['cases'][0]['elements']} vs {sh['cases'][1]['elements']} "
              f"elements: max |dz| {100 * np.max(np.abs(h0[:, 2] - h1[:, 2])) / tz:.4f} % "
              f"of max |z_tip|)")
    print(f"  (ours, dead vs follower load: max |dz| "
          f"{100 * np.max(np.abs(dead_h[:, 2] - fol_h[:, 2])) / tz:.2f} % of max |z_tip|)")
    if args.json:
        print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
