"""``strainbeam trim``: steady level, climbing or turning flight of the
flexible aircraft (strainbeam_ros/aero/trim.py; docs/theory/flight-dynamics.md)."""

from __future__ import annotations

import math
import sys

import numpy as np

from ._common import UsageError, dump_json, positive_float, stations_json, table


def _names(text):
    names = [t.strip() for t in (text or "").split(",") if t.strip()]
    if len(set(names)) != len(names):
        raise UsageError(f"a name is listed twice in {text!r}")
    return names


def _angle(text):
    import argparse
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an angle [rad], got {text!r}")
    if not (math.isfinite(x) and abs(x) < 0.5 * math.pi):
        raise argparse.ArgumentTypeError(f"expected |angle| < pi/2 rad, got {text!r}")
    return x


def add_trim_arguments(p, required_speed=True, speed=True):
    """The trim flags (shared with ``modes --trim`` and ``linearize --trim``;
    ``speed`` False: the parser has its own --speed)."""
    if speed:
        p.add_argument("--speed", metavar="V", type=positive_float, required=required_speed,
                       default=None, help="airspeed [m/s]")
    p.add_argument("--climb-angle", metavar="G", type=_angle, default=0.0,
                   help="flight-path angle above the horizon [rad] (default 0)")
    p.add_argument("--bank", metavar="B", type=_angle, default=0.0,
                   help="bank angle [rad], right wing down > 0: a coordinated turn (default 0)")
    p.add_argument("--controls", metavar="NAME,...", default="",
                   help="flap inputs to trim with (comma-separated; default none)")
    p.add_argument("--thrusters", metavar="NAME,...", default=None,
                   help="thrusters to trim with (default: every thruster of the body)")


def add_parsers(sub) -> dict:
    """Register ``trim``; returns {name: command function}."""
    t = sub.add_parser("trim", help="trim the free aircraft (model with aero)",
                       description="Pitch attitude, angle of attack, controls and thrust for "
                                   "steady level, climbing or coordinated turning flight of "
                                   "the deformed aircraft, with its shape, root wrenches and "
                                   "the balances left (residual).")
    t.add_argument("model", metavar="MODEL", help="model file (YAML) with an 'aero' block")
    add_trim_arguments(t)
    t.add_argument("--json", action="store_true", help="print JSON instead of a table")
    t.add_argument("--out", metavar="FILE", default=None,
                   help="write the trim state file (YAML; docs/file-formats.md)")
    return {"trim": cmd_trim}


def run_trim(args):
    """(model, TrimResult) of the parsed trim flags."""
    from ..formats.model_file import load_model
    from ..aero.trim import trim
    model = load_model(args.model)
    if model.aero is None:
        raise UsageError(f"{args.model}: trim needs a model with an 'aero' block")
    th = None if args.thrusters is None else _names(args.thrusters)
    try:
        res = trim(model, args.speed, climb_angle=args.climb_angle, bank=args.bank,
                   controls=_names(args.controls), thrusters=th)
    except ValueError as exc:
        raise UsageError(f"{args.model}: {exc}")
    rel = float(res.residual.get("relative", 0.0))
    if res.converged and rel > UNBALANCED:
        # a least-squares trim (fewer unknowns than balances) stops where the
        # step vanishes and reports converged: say that the aircraft is not in
        # equilibrium rather than let the numbers pass for a trim
        sys.stderr.write(f"strainbeam: warning: {args.model}: the trim leaves the balances "
                         f"unsatisfied (relative residual {rel:.3g}; force "
                         f"{_vec(res.residual['force'])} N, moment "
                         f"{_vec(res.residual['moment'])} N m): give more unknowns "
                         "(--controls, --thrusters, a body with a thruster)\n")
    return model, res


def _vec(v) -> str:
    return "[" + ", ".join(f"{float(x):.3g}" for x in v) + "]"


# relative residual above which a least-squares trim is flagged as unbalanced
UNBALANCED = 1e-6


def trim_json(model, res) -> dict:
    d = res.to_dict()
    d["tip_positions"] = stations_json(model, res.H)
    return d


def cmd_trim(args, out) -> int:
    model, res = run_trim(args)
    if args.out:
        res.save(args.out)
    if args.json:
        out.write(dump_json(trim_json(model, res)) + "\n")
    else:
        rows = [("pitch [rad]", f"{res.pitch:.6g}"), ("alpha [rad]", f"{res.alpha:.6g}")]
        rows += [(f"control {k} [rad]", f"{v:.6g}") for k, v in res.controls.items()]
        rows += [(f"thrust {k} [N]", f"{v:.6g}") for k, v in res.thrust.items()]
        rows += [("turn rate [rad/s]", f"{res.turn_rate:.6g}"),
                 ("residual force [N]", " ".join(f"{x:.3g}" for x in res.residual["force"])),
                 ("residual moment [N m]",
                  " ".join(f"{x:.3g}" for x in res.residual["moment"])),
                 ("converged", str(res.converged))]
        out.write(table(("quantity", "value"), rows) + "\n")
        if args.out:
            out.write(f"state file: {args.out}\n")
    return 0 if res.converged else 3


def load_model_state(model, path):
    """The trim state file ``path`` (aero/trim.py load_state) checked
    against ``model``: UsageError naming the file and the reason when it
    cannot be read or belongs to another model (world, element count,
    flap or thruster names)."""
    from ..aero.trim import load_state
    try:
        st = load_state(path)
    except OSError as exc:
        raise UsageError(f"--state: {path}: cannot read it ({exc.strerror or exc})")
    except (ValueError, KeyError, TypeError) as exc:
        text = str(exc)
        raise UsageError(f"--state: {text if text.startswith(str(path)) else f'{path}: {text}'}")
    n_e = model.n_elements
    if np.shape(st.eps) != (n_e, 4):
        raise UsageError(f"--state: {path}: eps has shape {np.shape(st.eps)}, the model "
                         f"{model.source} has {n_e} elements (a state of another model?)")
    ff = getattr(model, "free_flight", None)
    world = "ENU" if ff is None else ff.world
    if st.world != world:
        raise UsageError(f"--state: {path}: world {st.world}, the model's is {world}")
    flaps = set(model_flap_names(model))
    thr = {t.name for t in (model.body.thrusters if getattr(model, "body", None) else ())}
    for kind, names, have in (("control", st.controls, flaps), ("thruster", st.thrust, thr)):
        unknown = sorted(set(names) - have)
        if unknown:
            raise UsageError(f"--state: {path}: unknown {kind}(s) {', '.join(unknown)} (the "
                             f"model's: {', '.join(sorted(have)) or 'none'}; a state of "
                             f"another model?)")
    return st


def model_flap_names(model):
    """The flap names of ``model``'s aero block (empty without one)."""
    if getattr(model, "aero", None) is None:
        return []
    return [fl.name for sf in model.aero.surfaces for fl in sf.flaps]


def state_json(model, st) -> dict:
    """The ``trim`` entry of ``modes --state``: the state file's keys but
    ``eps`` (as ``trim --json``) plus ``tip_positions`` of its strains."""
    from ..beam.kinematics import Kinematics
    d = {k: v for k, v in st.data.items() if k not in ("eps", "strainbeam_trim_state")}
    d["tip_positions"] = stations_json(model, Kinematics(model).evaluate(
        np.asarray(st.eps, float).reshape(-1, 4), order=0).H)
    return d


def cmd_modes_trim(args, out) -> int:
    """``strainbeam modes MODEL --trim --speed V ...`` (trim now) or
    ``modes MODEL --state STATE`` (a trim state file, not trimmed again):
    flight and elastic modes of the free aircraft about its wings-level
    trim (aero/flight_modes.py)."""
    state = getattr(args, "state", None)
    if state and args.trim:
        raise UsageError("modes: --state and --trim exclude each other (the state file is "
                         "the trim)")
    flag = "--state" if state else "--trim"
    if state:
        given = [f for f, v in (("--speed", args.speed), ("--climb-angle", args.climb_angle),
                                ("--bank", args.bank), ("--controls", args.controls),
                                ("--thrusters", args.thrusters)) if v]
        if given:
            raise UsageError(f"modes --state takes no {', '.join(given)} (the state file "
                             f"holds the flight condition)")
    elif args.speed is None:
        raise UsageError("modes --trim needs --speed V")
    if args.loads:
        raise UsageError(f"modes {flag} takes no --loads (the trim is the state)")
    from ..aero.flight_modes import flight_modes
    from ..errors import SolverError
    if state:
        from ..formats.model_file import load_model
        model = load_model(args.model)
        if model.aero is None:
            raise UsageError(f"{args.model}: modes --state needs a model with an 'aero' block")
    else:
        model, res = run_trim(args)
    if model.free_flight is None:
        raise UsageError(f"{args.model}: modes {flag} needs a model with a 'free_flight' block")
    if state:
        res = load_model_state(model, state)
        # as --trim: no modes about an unconverged trim, a warning about an
        # unbalanced least-squares one (the file's own record of its trim)
        resid = float((res.data.get("residual") or {}).get("relative", 0.0))
        if res.data.get("converged", True) is False:
            raise SolverError(f"{state}: the trim of this state file did not converge "
                              f"(relative residual {resid:.3g})")
        if resid > UNBALANCED:
            sys.stderr.write(f"strainbeam: warning: {state}: the trim leaves the balances "
                             f"unsatisfied (relative residual {resid:.3g})\n")
    elif not res.converged:
        raise SolverError(f"trim did not converge (relative residual "
                          f"{res.residual['relative']:.3g})")
    try:
        fm = flight_modes(model, res, count=args.count)
    except ValueError as exc:
        raise UsageError(f"{state or args.model}: {exc}")
    about = state_json(model, res) if state else trim_json(model, res)
    doc = {"about": "trim", "trim": about, **fm.to_dict(args.count)}
    if state:
        doc["state_file"] = str(state)
    if args.json:
        out.write(dump_json(doc) + "\n")
        return 0
    rows = [[m["name"], f"{m['eigenvalue'][0]:.5g}", f"{m['eigenvalue'][1]:.5g}",
             f"{m['frequency_hz']:.5g}", f"{m['damping_ratio']:.4g}"] for m in fm.flight_modes]
    lines = [f"flight modes about the trim at {res.speed:g} m/s (alpha {res.alpha:.5g} rad)"
             + (f" of {state}" if state else ""),
             table(["mode", "re [1/s]", "im [rad/s]", "frequency [Hz]", "damping ratio"], rows),
             "", "elastic modes:",
             table(["mode", "frequency [Hz]", "damping ratio"],
                   [[str(i + 1), f"{f:.6g}", f"{z:.4g}"]
                    for i, (f, z) in enumerate(zip(fm.frequencies_hz, fm.elastic_damping))])]
    out.write("\n".join(lines) + "\n")
    return 0


def cmd_linearize_trim(args, out) -> int:
    """``strainbeam linearize MODEL --trim --speed V ... --out ss.npz``: the
    free aircraft's flight-control design model about its trim
    (aero/flight_modes.py free_state_space): states [dq, dq', dbeta, theta,
    dmu, dp], inputs flap:/thrust:/gust:, outputs body:/attitude:/gauge:/
    station:/root_force:/root_moment:/imu:/odom:."""
    if args.speed is None:
        raise UsageError("linearize --trim needs --speed V")
    if args.loads:
        raise UsageError("linearize --trim takes no --loads (the trim is the state)")
    path = str(args.out)
    if not path.endswith((".npz", ".mat")):
        raise UsageError(f"--out: expected a .npz or .mat file, got {path!r}")
    from ..aero.flight_modes import free_state_space
    model, res = run_trim(args)
    if model.free_flight is None:
        raise UsageError(f"{args.model}: linearize --trim needs a 'free_flight' block")
    split = lambda t: [x.strip() for x in t.split(",") if x.strip()] if t else None  # noqa
    try:
        ss = free_state_space(model, res, split(args.inputs), split(args.outputs))
    except ValueError as exc:
        raise UsageError(f"{args.model}: {exc}")
    ns = model.n_strains
    states = ([f"eps:{i}" for i in range(ns)] + [f"eps_dot:{i}" for i in range(ns)]
              + [f"body:{k}" for k in ("vx", "vy", "vz", "wx", "wy", "wz")]
              + [f"attitude:{k}" for k in ("roll", "pitch", "yaw")])
    n_mu = ss["A"].shape[0] - len(states) - ss["n_position"]
    states += [f"inflow:{k}" for k in range(n_mu)]                           # Peters
    states += ["odom:x", "odom:y", "odom:z"]             # world position of B's origin
    d = dict(A=ss["A"], B=ss["B"], C=ss["C"], D=ss["D"], speed=np.array([[res.speed]]),
             state_names=np.array(states, dtype=str),
             input_names=np.array(ss["inputs"], dtype=str),
             output_names=np.array(ss["outputs"], dtype=str))
    if path.endswith(".mat"):
        import scipy.io
        scipy.io.savemat(path, {k: (np.array(v, dtype=object) if k.endswith("_names") else v)
                                for k, v in d.items()})
    else:
        np.savez(path, **d)
    ev = np.linalg.eigvals(ss["A"])
    out.write(f"{args.model}: free aircraft about the trim at {res.speed:g} m/s: "
              f"{ss['A'].shape[0]} states, {len(ss['inputs'])} inputs "
              f"({', '.join(ss['inputs'])}), {len(ss['outputs'])} outputs; largest "
              f"eigenvalue real part {ev.real.max():.4g} 1/s; wrote {path}\n")
    return 0


def cmd_flutter_trim(args, out) -> int:
    """``strainbeam flutter MODEL --trim --speeds V0:V1:dV [--controls ...]``:
    the free aircraft's sweep, trimmed and linearized with the rigid-body
    states at every speed (aero/free_flutter.py)."""
    if args.loads:
        raise UsageError("flutter --trim takes no --loads (the trim is the state)")
    if args.bank != 0.0:
        raise UsageError("flutter --trim: wings-level trims only (no --bank)")
    from ..formats.model_file import load_model
    from ..aero.free_flutter import free_flutter_sweep, to_json
    model = load_model(args.model)
    if model.aero is None or model.free_flight is None:
        raise UsageError(f"{args.model}: flutter --trim needs a model with 'aero' and "
                         f"'free_flight' blocks")
    if args.climb_angle != 0.0:
        raise UsageError("flutter --trim: level trims only (no --climb-angle)")
    th = None if args.thrusters is None else _names(args.thrusters)
    try:
        res, extra = free_flutter_sweep(model, args.speeds, controls=_names(args.controls),
                                        thrusters=th)
    except ValueError as exc:
        raise UsageError(f"{args.model}: {exc}")
    if args.json:
        out.write(dump_json(to_json(res, extra)) + "\n")
        return 0
    rows = []
    for p, e in zip(res.sweep, extra):
        g = p["growth_oscillatory"]
        named = {m["name"]: m for m in e["flight_modes"]}
        ph = named.get("phugoid")
        rows.append([f"{p['speed']:.6g}", f"{g:.4g}" if np.isfinite(g) else "-",
                     f"{p['frequency'] / (2 * np.pi):.6g}",
                     f"{ph['damping_ratio']:.4g}" if ph else "-"])
    fl = (f"{res.flutter_speed:.6g} m/s at {res.flutter_frequency_hz:.6g} Hz"
          if res.flutter_speed is not None else "none in the sweep")
    lines = [f"{args.model}: free aircraft, trimmed at {len(res.sweep)} speeds",
             table(["speed [m/s]", "largest sigma/|s| (aeroelastic)", "its frequency [Hz]",
                    "phugoid damping ratio"], rows), "", f"flutter: {fl}"]
    failed = getattr(res, "trim_failed_at", None)
    if failed is not None:
        lines.append(f"sweep ended at {failed[0]:g} m/s: {failed[1]}")
    out.write("\n".join(lines) + "\n")
    return 0


__all__ = ["add_parsers", "cmd_flutter_trim", "add_trim_arguments", "run_trim", "cmd_trim", "cmd_modes_trim",
           "cmd_linearize_trim", "load_model_state"]
