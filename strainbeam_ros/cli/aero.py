"""``strainbeam flutter`` and ``strainbeam linearize``, and the air-load
report of ``strainbeam static``."""

from __future__ import annotations

import argparse

import numpy as np

from ..errors import ModelError
from ._common import dump_json, load_inputs, table


def _speeds(text):
    try:
        parts = [float(x) for x in text.split(":")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected V0:V1:dV (m/s), got {text!r}")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected V0:V1:dV (m/s), got {text!r}")
    v0, v1, dv = parts
    if not (np.isfinite(parts).all() and v0 > 0 and v1 > v0 and dv > 0):
        raise argparse.ArgumentTypeError(f"need 0 < V0 < V1 and dV > 0, got {text!r}")
    n = int(np.floor((v1 - v0) / dv + 1e-9)) + 1
    if n < 2 or n > 2000:
        raise argparse.ArgumentTypeError(f"V0:V1:dV must give 2..2000 speeds, got {n}")
    return v0 + dv * np.arange(n)


def add_parsers(sub) -> dict:
    """Register ``flutter`` and ``linearize``; returns {name: command function}."""
    f = sub.add_parser("flutter", help="flutter and divergence speed sweep (model with aero)",
                       description="Linearize the coupled structure + inflow system about the "
                                   "static aeroelastic equilibrium at every speed (the "
                                   "freestream vector scaled to that magnitude) and report "
                                   "the eigenvalues, the flutter speed and frequency and the "
                                   "divergence speed.")
    f.add_argument("model", metavar="MODEL", help="model file (YAML) with an 'aero' block")
    f.add_argument("--loads", metavar="LOADS", help="load file (YAML) applied in addition")
    f.add_argument("--speeds", metavar="V0:V1:dV", type=_speeds, required=True,
                   help="airspeeds [m/s]: from V0 to V1 in steps of dV")
    f.add_argument("--json", action="store_true", help="print JSON instead of a table")
    # the free aircraft, trimmed at every speed (cli/flight.py): rigid-body states included
    from .flight import add_trim_arguments
    f.add_argument("--trim", action="store_true",
                   help="free model: trim at every speed and include the rigid-body states "
                        "(flight modes per speed)")
    add_trim_arguments(f, speed=False)
    li = sub.add_parser("linearize", help="linear state-space model A, B, C, D",
                        description="Linear model about the static equilibrium (strains, "
                                    "strain rates and, with 'aero', inflow states at the "
                                    "static aeroelastic equilibrium; without 'aero' the "
                                    "structural model under the loads and gravity) with "
                                    "named inputs and outputs, written to .npz or .mat.")
    li.add_argument("model", metavar="MODEL", help="model file (YAML)")
    li.add_argument("--loads", metavar="LOADS", help="load file (YAML) of the equilibrium")
    li.add_argument("--speed", metavar="V", type=float, default=None,
                    help="airspeed [m/s] (default: |freestream| of the file; aero only)")
    li.add_argument("--inputs", metavar="LIST", default=None,
                    help="comma-separated: force:<station>:<x|y|z> [N], "
                         "moment:<station>:<x|y|z> [N m], flap:<name> [rad], gust:<x|y|z> "
                         "[m/s], gust_rate:<x|y|z> [m/s^2], body_accel:<x|y|z> [m/s^2], "
                         "body_alpha:<x|y|z> [rad/s^2], body_rate:<x|y|z> [rad/s] (body "
                         "frame; default: every flap and gust:z with aero, body_accel:z "
                         "without)")
    li.add_argument("--outputs", metavar="LIST", default=None,
                    help="comma-separated: gauge:<name>, station:<name>:<x|y|z>, "
                         "root:<member>:<N|Mx|My|Mz>, root_force:<member>:<x|y|z> [N], "
                         "root_moment:<member>:<x|y|z> [N m] (wing on body, body frame, "
                         "about the root point), imu:<name>:<fx|fy|fz|wx|wy|wz> [m/s^2, "
                         "rad/s] (local frame) (default: every gauge and station z); with "
                         "--trim also imu:body:<fx..wz>, odom:<x|y|z|roll|pitch|yaw|vx..wz>, "
                         "body:<vx..wz>, attitude:<roll|pitch|yaw> (docs/cli.md)")
    li.add_argument("--out", metavar="FILE", required=True, help="output .npz or .mat")
    # free aircraft about a trim (cli/flight.py): rigid-body states included
    li.add_argument("--trim", action="store_true",
                    help="free model: the flight-control model about the trim at --speed")
    add_trim_arguments(li, speed=False)
    return {"flutter": cmd_flutter, "linearize": cmd_linearize}


def static_report(model, H, loads=None):
    """(JSON dict, text lines) of the air loads, or (None, []) without aero:
    the numbers of :func:`strainbeam_ros.aero.report.air_loads`, formatted."""
    if getattr(model, "aero", None) is None:
        return None, []
    from ..aero.report import air_loads
    doc = air_loads(model, H, loads)
    lines = ["", f"air loads at freestream {np.round(doc['freestream'], 6).tolist()} m/s, "
                 f"rho {doc['air_density']:g} kg/m^3: total lift {doc['total_lift']:.6g} N, "
                 f"force {' '.join(f'{v:.6g}' for v in doc['total_force'])} N"]
    for name, mvec in doc["root_moment"].items():
        lines.append(f"root moment of '{name}' air loads: "
                     f"{' '.join(f'{v:.6g}' for v in mvec)} N m (body frame)")
    rows = [[s["member"], f"{s['s']:.4g}", f"{s['lift']:.6g}", f"{s['drag']:.6g}",
             f"{s['moment']:.6g}", f"{np.degrees(s['alpha']):.4g}"] for s in doc["strips"]]
    lines += ["", table(["member", "s [m]", "lift [N/m]", "drag [N/m]", "moment [N m/m]",
                          "alpha [deg]"], rows)]
    return doc, lines


def cmd_flutter(args, out) -> int:
    """``strainbeam flutter``: root locus over the speeds, flutter and divergence."""
    if getattr(args, "trim", False):
        from .flight import cmd_flutter_trim
        return cmd_flutter_trim(args, out)
    model, loads = load_inputs(args)
    if getattr(model, "aero", None) is None:
        raise ModelError(args.model, "aero", "flutter needs a model with an 'aero' block")
    from ..beam.flutter import NEUTRAL, flutter_sweep
    res = flutter_sweep(model, args.speeds, loads=loads)
    if args.json:
        out.write(dump_json(res.to_json()) + "\n")
        return 0
    rows = []
    for p in res.sweep:
        g = p["growth_oscillatory"]
        rows.append([f"{p['speed']:.6g}", f"{g + NEUTRAL:.4g}" if np.isfinite(g) else "-",
                     f"{p['frequency'] / (2 * np.pi):.6g}", f"{p['growth_real']:.4g}"])
    lines = [f"{args.model}: aeroelastic eigenvalues over {len(res.sweep)} speeds",
             table(["speed [m/s]", "largest sigma/|s|", "its frequency [Hz]",
                     "largest real root [1/s]"], rows), ""]
    fl = (f"{res.flutter_speed:.6g} m/s at {res.flutter_frequency_hz:.6g} Hz "
          f"({2 * np.pi * res.flutter_frequency_hz:.6g} rad/s)"
          if res.flutter_speed is not None else "none in the sweep")
    dv = (f"{res.divergence_speed:.6g} m/s" if res.divergence_speed is not None
          else "none in the sweep")
    lines += [f"flutter: {fl}", f"divergence: {dv}"]
    quasi = [s.member for s in model.aero.surfaces if s.model == "quasi_steady"]
    if quasi:
        # docs/theory/aerodynamics.md Sec. 4: without the circulatory lag the aerodynamic damping is wrong
        lines.append(f"note: quasi_steady surfaces ({', '.join(quasi)}): their aerodynamic "
                     f"damping is wrong; do not use this sweep to declare stability")
    out.write("\n".join(lines) + "\n")
    return 0


def cmd_linearize(args, out) -> int:
    """``strainbeam linearize``: named A, B, C, D to .npz / .mat."""
    if getattr(args, "trim", False):
        from .flight import cmd_linearize_trim
        return cmd_linearize_trim(args, out)
    model, loads = load_inputs(args)
    if getattr(model, "aero", None) is None and args.speed is not None:
        raise ModelError(args.model, "aero", "--speed needs a model with an 'aero' block")
    if not str(args.out).endswith((".npz", ".mat")):
        raise ModelError("<arguments>", "--out", f"expected a .npz or .mat file, got "
                                                 f"{args.out!r}")
    if args.speed is not None and not (np.isfinite(args.speed) and args.speed > 0):
        raise ModelError("<arguments>", "--speed", f"must be > 0, got {args.speed}")
    from ..beam.linear import save, state_space
    split = lambda t: [x.strip() for x in t.split(",") if x.strip()] if t else None  # noqa
    ssm = state_space(model, loads, split(args.inputs), split(args.outputs), args.speed)
    save(ssm, args.out)
    ev = np.linalg.eigvals(ssm.A)
    where = (f"at {ssm.speed:.6g} m/s" if getattr(model, "aero", None) is not None
             else "(structural, no air)")
    out.write(f"{args.model}: linear model {where}: {ssm.A.shape[0]} states, "
              f"{len(ssm.input_names)} inputs ({', '.join(ssm.input_names)}), "
              f"{len(ssm.output_names)} outputs; largest eigenvalue real part "
              f"{ev.real.max():.4g} 1/s; wrote {args.out}\n")
    return 0
