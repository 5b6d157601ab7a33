"""``strainbeam static`` and ``strainbeam modes``."""

from __future__ import annotations

import math

import numpy as np

from ..errors import SolverError
from ._common import (COMPONENTS, COMPONENT_NAMES, dump_json, load_inputs,
                      model_summary, positive_float, positive_int, stations_json, table)
from .aero import static_report


def add_parsers(sub) -> dict:
    """Register ``static`` and ``modes``; returns {name: command function}."""

    s = sub.add_parser("static", help="static equilibrium under loads and gravity",
                       description="Static equilibrium of MODEL under LOADS (signals "
                                   "evaluated at t = 0) and the model's gravity.")
    s.add_argument("model", metavar="MODEL", help="model file (YAML)")
    s.add_argument("--loads", metavar="LOADS", help="load file (YAML); default: no loads")
    s.add_argument("--method", choices=("newton", "fixed_point"), default="newton",
                   help="newton (default: Newton with load stepping) or fixed_point "
                        "(the paper's Eq. 69/70 iteration)")
    s.add_argument("--dt", metavar="DT", type=positive_float,
                   help="also the one-exchange added mass of every root member for a "
                        "flight-stack exchange of DT seconds (docs/cosimulation.md)")
    s.add_argument("--json", action="store_true", help="print JSON instead of a table")

    m = sub.add_parser("modes", help="natural frequencies and mode shapes",
                       description="Natural frequencies and mode shapes about the "
                                   "undeformed state or, with --loads, about the static "
                                   "equilibrium under LOADS (and gravity).")
    m.add_argument("model", metavar="MODEL", help="model file (YAML)")
    m.add_argument("--loads", metavar="LOADS",
                   help="load file: linearize about this static equilibrium")
    m.add_argument("--count", metavar="K", type=positive_int, default=6,
                   help="number of modes (default 6)")
    m.add_argument("--json", action="store_true", help="print JSON instead of a table")
    # free aircraft about a trim: flight and elastic modes together (cli/flight.py)
    from .flight import add_trim_arguments
    m.add_argument("--trim", action="store_true",
                   help="free model: linearize about the trim at --speed (flight modes)")
    m.add_argument("--state", metavar="STATE", default=None,
                   help="free model: linearize about this trim state file ('strainbeam "
                        "trim --out'; flight modes, not trimmed again)")
    add_trim_arguments(m, required_speed=False)
    return {"static": cmd_static, "modes": cmd_modes}


def _dominant(model, shape) -> str:
    """Name of the strain component carrying most of a strain shape's
    diagonal strain energy sum(ds k_jj eps_j^2)."""
    shape = np.asarray(shape, float).reshape(-1, 4)
    kdiag = np.array([np.diag(sec.stiffness) for sec in model.sections])
    energy = (np.asarray(model.ds)[:, None] * kdiag * shape ** 2).sum(axis=0)
    if not np.any(energy > 0):
        return "-"
    return COMPONENT_NAMES[int(np.argmax(energy))]


# --------------------------------------------------------------------------
# commands


def cmd_static(args, out) -> int:
    model, loads = load_inputs(args)        # before the solver import: fast errors
    from ..beam.kinematics import undeformed_H
    from ..beam.outputs import gauge_values
    from ..beam.static import solve_static

    res = solve_static(model, loads, method=args.method)
    H = np.asarray(res.H)
    eps = np.asarray(res.eps).reshape(-1, 4)
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(eps))):
        raise SolverError("static solution contains NaN or Inf")
    aero_doc, aero_lines = static_report(model, H, loads)
    mass_doc, mass_lines = _mass_report(model, eps, H, loads, args.dt)
    if args.json:
        doc = {
            "converged": bool(res.converged),
            "iterations": int(res.iterations),
            "method": args.method,
            "residual": float(res.residual),
            "stations": stations_json(model, H),
            "strain": eps,
            "nodes": H[:, 0],
            "gauges": gauge_values(model, eps),
            "constraints": [
                {"name": r.get("name"), "force": r.get("force"), "moment": r.get("moment"),
                 "violation": r.get("violation")} for r in (res.reactions or [])],
            "root_wrench": res.outputs.root_wrench(),
            "imus": res.outputs.imu_dict(),
        }
        if aero_doc is not None:
            doc["aero"] = aero_doc
        doc.update(mass_doc)
        out.write(dump_json(doc) + "\n")
        return 0
    H0 = undeformed_H(model)
    lines = [model_summary(model, args.model, loads, args.loads),
             f"static ({args.method}): {'converged' if res.converged else 'NOT converged'} "
             f"in {res.iterations} iterations, relative residual {res.residual:.2g}", ""]
    rows = []
    for name, st in model.stations.items():
        p = H[st.node, 0]
        row = [name, st.member, f"{st.s:.4g}"] + [f"{v:.6g}" for v in p]
        if H0 is not None:
            row.append(f"{np.linalg.norm(p - H0[st.node, 0]):.6g}")
        rows.append(row)
    if rows:
        hdr = ["station", "member", "s [m]", "x [m]", "y [m]", "z [m]"]
        if H0 is not None:
            hdr.append("|u| [m]")
        lines.append(table(hdr, rows))
    else:
        tip = H[-1, 0]
        lines.append(f"(no stations) last node at x, y, z = {tip[0]:.6g}, {tip[1]:.6g}, "
                     f"{tip[2]:.6g} m")
    gauges = gauge_values(model, eps)
    if gauges:
        lines += ["", table(["gauge", "strain [-]"],
                             [[k, f"{v:.6g}"] for k, v in gauges.items()])]
    if res.reactions:
        rows = [[r["name"], " ".join(f"{v:.4g}" for v in r["force"]),
                 " ".join(f"{v:.4g}" for v in r["moment"]), f"{r['violation']:.2g}"]
                for r in res.reactions]
        lines += ["", table(["constraint", "force [N]", "moment [N m]", "violation [m]"],
                             rows)]
    wrench = res.outputs.root_wrench()
    lines += ["", table(["root of", "force [N]", "moment [N m]"],
                         [[k, " ".join(f"{v:.6g}" for v in w["force"]),
                           " ".join(f"{v:.6g}" for v in w["moment"])]
                          for k, w in wrench.items()])]
    if model.imus:
        lines += ["", table(["imu", "specific force [m/s^2]", "angular velocity [rad/s]"],
                             [[k, " ".join(f"{v:.6g}" for v in r["specific_force"]),
                               " ".join(f"{v:.6g}" for v in r["angular_velocity"])]
                              for k, r in res.outputs.imu_dict().items()])]
    root_rows = []
    for mem in model.members:
        e = eps[model.member_elements(mem.name)[0]]
        root_rows.append([mem.name] + [f"{v:.6g}" for v in e])
    lines += ["", "root element strain of each member:",
              table(["member"] + list(COMPONENTS), root_rows)] + aero_lines + mass_lines
    out.write("\n".join(lines) + "\n")
    return 0


def _mass_report(model, eps, H, loads, dt):
    """(JSON entries, text lines) of the mass properties at the equilibrium
    shape and, with ``dt``, the added mass (beam/mass_properties.py,
    beam/coupling.py: computed there, only formatted here)."""
    from ..beam.mass_properties import mass_properties

    mp = mass_properties(model, H)
    doc = {"mass_properties": {"members": {k: p.as_dict() for k, p in mp["members"].items()},
                               "total": mp["total"].as_dict()}}
    rows = [[k, f"{p.mass:.6g}", " ".join(f"{v:.6g}" for v in p.center_of_mass),
             " ".join(f"{v:.6g}" for v in np.diag(p.inertia_cm))]
            for k, p in list(mp["members"].items()) + [("(total)", mp["total"])]]
    lines = ["", "mass properties at the equilibrium shape (body frame; inertia about the "
                 "centre of mass):",
             table(["root member", "mass [kg]", "centre of mass [m]",
                    "Jxx Jyy Jzz [kg m^2]"], rows)]
    if dt is not None:
        from ..beam.coupling import added_mass_at

        am = added_mass_at(model, eps, dt, loads)
        doc["added_mass"] = am
        doc["added_mass_dt"] = float(dt)
        lines += ["", f"one-exchange added mass, dt = {dt:g} s (diagonal: x y z [kg], "
                      f"roll pitch yaw [kg m^2] about the root point):",
                  table(["root member", "diagonal"],
                        [[k, " ".join(f"{v:.4g}" for v in np.diag(A))] for k, A in am.items()])]
    return doc, lines


def cmd_modes(args, out) -> int:
    if getattr(args, "trim", False) or getattr(args, "state", None):
        from .flight import cmd_modes_trim
        return cmd_modes_trim(args, out)
    model, loads = load_inputs(args)
    from ..beam.modal import solve_modes

    res = solve_modes(model, loads if args.loads else None, count=args.count)
    f = np.asarray(res.frequencies_hz, float)
    if not np.all(np.isfinite(f)):
        raise SolverError("modal solution contains NaN or Inf")
    strain = np.asarray(res.strain_shapes, float)
    nodes = np.asarray(res.node_shapes, float)
    kinds = [_dominant(model, strain[i]) for i in range(len(f))]
    static = getattr(res, "static", None)
    if args.json:
        doc = {
            "frequencies_hz": f,
            "about": ("static equilibrium" if args.loads or model.aero is not None
                      else "undeformed state"),
            "finite_modes": int(res.finite_modes),
            "massless_dofs": int(res.massless_dofs),
            "mode_shapes": [{"frequency_hz": f[i], "dominant_strain": kinds[i],
                             "strain": strain[i], "nodes": nodes[i]}
                            for i in range(len(f))],
        }
        rigid = getattr(res, "rigid_body_modes", None)
        if rigid is not None:
            # free model (free_flight block): the rigid-body modes apart
            doc["about"] = "free-fall state"
            # as ``modes --trim``'s list (aero/flight_modes.py rigid_modes_json):
            # a computed omega^2 = (2 pi f)^2 >= 0 is the pair +-i omega,
            # one below zero (round-off) the real pair +-sqrt(-omega^2)
            from ..aero.flight_modes import rigid_modes_json
            om = 2 * math.pi * np.abs(np.asarray(rigid, float))
            lam = np.where(np.asarray(rigid) >= 0, 1j * om, om + 0j)
            doc["rigid_body_modes"] = rigid_modes_json(lam)
        if static is not None:
            doc["static"] = {"converged": bool(static.converged),
                             "iterations": int(static.iterations),
                             "stations": stations_json(model, np.asarray(static.H))}
        out.write(dump_json(doc) + "\n")
        return 0
    about = (f"about the static equilibrium under {args.loads}" if args.loads
             else "about the undeformed state")
    if model.aero is not None:
        about = (about.replace("about the undeformed state", "about the static equilibrium")
                 + " with the air loads at the freestream")
    lines = [model_summary(model, args.model, loads, args.loads),
             f"{len(f)} modes {about}"]
    rigid = getattr(res, "rigid_body_modes", None)
    if rigid is not None:
        lines[-1] = f"{len(f)} elastic modes of the free model about its free-fall state"
        lines.append(f"{len(rigid)} rigid-body modes at zero frequency (computed: at most "
                     f"{np.abs(rigid).max():.3g} Hz), not listed")
    if res.massless_dofs:
        lines.append(f"the model has {res.finite_modes} finite-frequency modes; "
                     f"{res.massless_dofs} strain directions move no mass (massless "
                     f"elements: infinite frequencies, not listed)")
    lines.append("")
    rows = [[str(i + 1), f"{fi:.6g}", f"{2 * math.pi * fi:.6g}", kinds[i]]
            for i, fi in enumerate(f)]
    lines.append(table(["mode", "frequency [Hz]", "omega [rad/s]", "dominant strain"], rows))
    out.write("\n".join(lines) + "\n")
    return 0
