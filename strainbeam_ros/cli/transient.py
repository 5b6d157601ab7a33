"""``strainbeam transient``: the time response as CSV."""

from __future__ import annotations

import csv
import math
import sys
import time

import numpy as np

from ..errors import SolverError
from ._common import (COMPONENTS, Progress, isatty, load_inputs, model_summary,
                      positive_float, positive_int, rho_inf_arg)


def add_parsers(sub) -> dict:
    """Register ``transient``; returns {name: command function}."""
    t = sub.add_parser("transient", help="time response (CSV)",
                       description="Time response under LOADS (with their signals; "
                                   "none: gravity alone and, with 'aero', the file's air) "
                                   "from rest at the initial strain (--start rest) or at "
                                   "the static equilibrium at t = 0 (--start static); CSV "
                                   "to --csv OUT or stdout.")
    t.add_argument("model", metavar="MODEL", help="model file (YAML)")
    t.add_argument("--loads", metavar="LOADS", default=None,
                   help="load file (YAML); default none (gravity and the model's air only)")
    t.add_argument("--duration", metavar="T", type=positive_float, required=True,
                   help="simulated time [s]")
    t.add_argument("--dt", metavar="DT", type=positive_float, required=True,
                   help="time step [s]")
    t.add_argument("--rho-inf", metavar="R", type=rho_inf_arg, default=None,
                   help="generalized-alpha spectral radius at infinity in [0, 1] "
                        "(default: the solver's, 0.9; 1 = no numerical damping)")
    t.add_argument("--start", choices=("rest", "static"), default="rest",
                   help="initial state: 'rest' (default) at the model's initial strain, or "
                        "'static': at rest at the static equilibrium under the loads, the "
                        "body motion and (with aero) the air loads at t = 0")
    t.add_argument("--state", metavar="STATE", default=None,
                   help="start from a trim state file ('strainbeam trim --out'): its "
                        "strains, controls, thrust and (free flight) body state")
    t.add_argument("--csv", metavar="OUT", help="write the CSV here instead of stdout")
    t.add_argument("--every", metavar="N", type=positive_int, default=1,
                   help="write every N-th step (default 1; the last step is always written)")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    return {"transient": cmd_transient}


def _rotvec(A, A0):
    """Rotation vector [rad] (body frame) taking frame rows A0 to A."""
    from scipy.spatial.transform import Rotation

    R = np.asarray(A).T @ np.asarray(A0)
    return Rotation.from_matrix(R).as_rotvec()


def cmd_transient(args, out) -> int:
    model, loads = load_inputs(args)
    to_file = args.csv is not None
    fh = open(args.csv, "w", newline="", encoding="utf-8") if to_file else out
    try:
        return _run_transient(args, model, loads, fh, out)
    finally:
        if to_file:
            fh.close()


def _run_transient(args, model, loads, fh, out) -> int:
    from ..beam.transient import Transient

    kwargs = {} if args.rho_inf is None else {"rho_inf": args.rho_inf}
    # one stepper for every model: with 'aero' the air loads and their
    # inflow states are integrated in the same step (beam/transient.py)
    sim = Transient(model, loads=loads, **kwargs)
    if args.start == "static":
        # at rest at the equilibrium of the t = 0 loads and body motion (the
        # static solver's tolerance, 1e-10 relative; steady inflow states)
        sim.solve_static()
    if getattr(args, "state", None):
        # a trimmed start (aero/trim.py; docs/file-formats.md Sec. 6)
        from ..aero.trim import load_state
        from ._common import UsageError
        try:
            load_state(args.state).apply(sim)
        except (ValueError, TypeError) as exc:
            raise UsageError(f"--state: {exc}")
    n_steps = max(1, int(math.ceil(args.duration / args.dt - 1e-9)))

    stations = list(model.stations.values())
    H0 = np.asarray(sim.H)
    header = ["t"]
    for st in stations:
        header += [f"{st.name}.{c}" for c in ("x", "y", "z", "rx", "ry", "rz")]
    root_el = [(mem.name, int(model.member_elements(mem.name)[0])) for mem in model.members]
    for name, _ in root_el:
        header += [f"{name}.root.{c}" for c in COMPONENTS]
    header += [f"{g.name}.strain" for g in model.gauges]
    # flight-stack outputs: wing-on-body root wrench (body frame, about the
    # root point) and IMU readings (local frame), beam/outputs.py
    roots = [mem.name for mem in model.members if mem.parent is None]
    for name in roots:
        header += [f"root.{name}.{c}" for c in ("fx", "fy", "fz", "mx", "my", "mz")]
    for u in model.imus:
        header += [f"{u.name}.{c}" for c in ("fx", "fy", "fz", "wx", "wy", "wz")]
    # free flight: B's motion and the momentum (beam/free_flight.py)
    free = getattr(sim, "free", None) is not None
    if free:
        header += [f"body.{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz",
                                         "vx", "vy", "vz", "wx", "wy", "wz")]
        header += [f"momentum.{c}" for c in ("px", "py", "pz", "hx", "hy", "hz")]
    header += ["iterations"]
    from ..beam.outputs import gauge_matrix, gauge_values
    gauges = gauge_matrix(model) if model.gauges else None

    def row(iterations):
        H = np.asarray(sim.H)
        eps = np.asarray(sim.eps).reshape(-1, 4)
        if not (np.all(np.isfinite(H)) and np.all(np.isfinite(eps))):
            raise SolverError(f"state became NaN or Inf at t = {sim.t:.6g} s")
        vals = [sim.t]
        for st in stations:
            vals += list(H[st.node, 0])
            vals += list(_rotvec(H[st.node, 1:4], H0[st.node, 1:4]))
        for _, e in root_el:
            vals += list(eps[e])
        vals += list(gauge_values(model, eps, gauges).values())
        rd = sim.outputs()
        for i in range(len(roots)):
            vals += list(rd.root_force[i]) + list(rd.root_moment[i])
        for i in range(len(model.imus)):
            vals += list(rd.imu_specific_force[i]) + list(rd.imu_angular_velocity[i])
        if free:
            fl = sim.flight
            P, Hm = sim.momentum()
            vals += [*fl.position, *fl.quaternion, *fl.velocity, *fl.angular_velocity, *P, *Hm]
        return [f"{v:.10g}" for v in vals] + [str(iterations)]

    to_file = fh is not out
    # a bar on a terminal stderr, unless the CSV itself scrolls on that terminal
    progress = Progress(sys.stderr, args.duration,
                         enabled=(not args.quiet and isatty(sys.stderr)
                                  and (to_file or not isatty(out))))
    max_iter = 0
    done = False
    try:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        writer.writerow(row(0))
        t_wall = time.monotonic()
        for k in range(1, n_steps + 1):
            target = min(k * args.dt, args.duration)
            sim.step(target - sim.t)       # SolverError names the time and reason
            iters = int((getattr(sim, "stats", None) or {}).get("iterations", 0) or 0)
            max_iter = max(max_iter, iters)
            if k % args.every == 0 or k == n_steps:
                writer.writerow(row(iters))
            progress.update(sim.t)
        wall = time.monotonic() - t_wall
        done = True
    finally:
        progress.close(done)
        fh.flush()
    if to_file:
        msg = [model_summary(model, args.model, loads, args.loads),
               f"start: {'static equilibrium at t = 0' if args.start == 'static' else 'rest'}",
               f"transient: {n_steps} steps of {args.dt:g} s to t = {sim.t:.6g} s in "
               f"{wall:.3g} s wall ({sim.t / wall if wall > 0 else float('inf'):.3g}x real "
               f"time), at most {max_iter} Newton iterations per step",
               f"wrote {args.csv} ({len(header)} columns)"]
        out.write("\n".join(msg) + "\n")
    return 0
