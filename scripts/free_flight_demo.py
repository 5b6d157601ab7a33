#!/usr/bin/env python3
"""Inputs of the free-flight demo (scripts/demo.sh): trim the aircraft once,
save the trim state for wing_node (``start_state``) and write the input
table motion_player plays (``--frame-id odom --hold-end``).

The table (t [s]; gust gx, gy, gz [m/s] in the world frame odom, ENU;
flap.<name> [rad], absolute deflections about the trim's):

* a vertical 1-cosine gust, ``--gust`` m/s peak (up), from 1 s for 2 s;
* an elevator doublet about its trim deflection, +/- ``--elevator`` rad,
  from 5 s (1 s each way, 0.1 s ramps);
* an aileron pulse ``--aileron`` rad from 9 s to 10.5 s (0.2 s ramps);
* then the trim's deflections held to ``--duration``.

Usage:
    free_flight_demo.py MODEL --speed 25 --state out/demo_trim.json --csv out/demo_inputs.csv
Exit 2 with one line when the trim does not converge.
"""

import argparse
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.abspath(os.path.join(HERE, "..")))


def ramp(t, t0, t1, rise):
    """1 inside [t0, t1], linear ramps of ``rise`` s before t0 and after t1."""
    if t < t0 - rise or t > t1 + rise:
        return 0.0
    if t < t0:
        return (t - (t0 - rise)) / rise
    if t > t1:
        return ((t1 + rise) - t) / rise
    return 1.0


def table(trim_flaps, duration, gust, elevator, aileron, dt=0.02):
    rows = []
    n = int(round(duration / dt))
    for k in range(n + 1):
        t = k * dt
        gz = 0.5 * gust * (1.0 - math.cos(2.0 * math.pi * (t - 1.0) / 2.0)) \
            if 1.0 <= t <= 3.0 else 0.0
        de = elevator * (ramp(t, 5.1, 5.9, 0.1) - ramp(t, 6.1, 6.9, 0.1))
        da = aileron * ramp(t, 9.2, 10.3, 0.2)
        rows.append((t, gz, trim_flaps.get("elevator", 0.0) + de,
                     trim_flaps.get("aileron", 0.0) + da))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--speed", type=float, default=25.0)
    ap.add_argument("--controls", default="elevator")
    ap.add_argument("--state", required=True)
    ap.add_argument("--csv", required=True)
    ap.add_argument("--duration", type=float, default=14.0)
    ap.add_argument("--gust", type=float, default=2.0)
    ap.add_argument("--elevator", type=float, default=0.03)
    ap.add_argument("--aileron", type=float, default=0.1)
    a = ap.parse_args()
    from strainbeam_ros.aero.trim import trim
    from strainbeam_ros.formats.model_file import load_model
    model = load_model(a.model)
    names = ({fl.name for sf in model.aero.surfaces for fl in sf.flaps}
             if model.aero is not None else set())
    for need in ("elevator", "aileron"):
        if need not in names:
            print(f"free_flight_demo: error: {a.model} has no flap '{need}'", file=sys.stderr)
            return 2
    res = trim(model, a.speed, controls=tuple(c for c in a.controls.split(",") if c))
    if not res.converged:
        print(f"free_flight_demo: error: the trim at {a.speed:g} m/s did not converge "
              f"(residual {res.residual})", file=sys.stderr)
        return 2
    res.save(a.state)
    rows = table(dict(res.controls), a.duration, a.gust, a.elevator, a.aileron)
    with open(a.csv, "w") as fh:
        fh.write(f"# free-flight demo inputs for {os.path.basename(a.model)} (written by "
                 "scripts/free_flight_demo.py): world gust [m/s, odom], flaps [rad] about "
                 "the trim\n")
        fh.write("t,gx,gy,gz,flap.elevator,flap.aileron\n")
        for t, gz, de, da in rows:
            fh.write(f"{t:.2f},0,0,{gz:.6f},{de:.6f},{da:.6f}\n")
    ctl = ", ".join(f"{k} {math.degrees(v):.3f} deg" for k, v in res.controls.items())
    thr = ", ".join(f"{k} {v:.3f} N" for k, v in res.thrust.items())
    print(f"free_flight_demo: trimmed at {a.speed:g} m/s: pitch "
          f"{math.degrees(res.pitch):.3f} deg, {ctl}, {thr}; state {a.state}, inputs {a.csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
