#!/usr/bin/env python3
"""Trim of the flying default wing (config/hale_wing_flight.yaml): the root
incidence theta at which the static aeroelastic equilibrium's lift carries
the wing's weight at the file's freestream speed: the vertical (body z)
resultant of the steady strip air loads equals the weight m g (so the root
force fz, air loads included, is zero).

A bracketing search (scipy brentq) on theta with the static solver; each
evaluation rewrites the root axes of the model file's members in memory:
w_x = (0, -1, 0), w_y = (cos theta, 0, sin theta), w_z = (-sin theta, 0,
cos theta) (nose-up incidence about the span).  Prints theta, the root
wrench, the tip deflection and the tip twist.  Usage:

    python3 scripts/find_trim.py [--model config/hale_wing_flight.yaml] [--speed 25]
"""

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))


def root_axes(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[0.0, -1.0, 0.0], [c, 0.0, s], [-s, 0.0, c]])




def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="config/hale_wing_flight.yaml")
    ap.add_argument("--speed", type=float, default=None)
    a = ap.parse_args()
    from scipy.optimize import brentq
    from strainbeam_ros.beam.loads import LoadSet
    from strainbeam_ros.beam.static import solve_static
    from strainbeam_ros.beam.system import BeamSystem
    from strainbeam_ros.formats.model_file import load_model

    text = open(a.model).read()

    def solve(theta):
        import re
        c, s = math.cos(theta), math.sin(theta)
        t2 = re.sub(r"- \[[^\]]*\]\s*# w_x.*\n\s*- \[[^\]]*\]\s*# w_y.*\n\s*- \[[^\]]*\]\s*# w_z.*",
                    f"- [0.0, -1.0, 0.0]  # w_x\n        - [{c!r}, 0.0, {s!r}]  # w_y\n"
                    f"        - [{-s!r}, 0.0, {c!r}]  # w_z", text, count=1)
        import tempfile
        # a private temporary file (no fixed path outside the repository)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "trim_model.yaml")
            with open(path, "w") as fh:
                fh.write(t2)
            model = load_model(path)
        sys_ = BeamSystem(model)
        if a.speed is not None:
            sys_.aero.set_speed(a.speed)
        res = solve_static(model, LoadSet(), system=sys_)
        ae = sys_.aero
        fs = ae.strip_loads(res.H[ae.nodes], steady=True)[0]     # (n, 4, 3) at the strips
        # weight: -g_z times the total mass (the nodal mass of a unit
        # vertical acceleration of every point, lumped masses included)
        up = np.zeros_like(res.H)
        up[:, 0, 2] = 1.0
        weight = -float(model.gravity[2]) * float(sys_.mass_times(up)[:, 0, 2].sum())
        return fs[:, 0].sum(axis=0), weight, res

    def f(th):
        lift, weight, _ = solve(th)
        return lift[2] - weight
    lo, hi = 0.0, math.radians(8.0)
    print(f"lift - weight: {f(lo):.3f} N at 0 deg, {f(hi):.3f} N at 8 deg")
    theta = brentq(f, lo, hi, xtol=1e-8)
    lift, weight, res = solve(theta)
    tip = res.H[-1]
    speed = f"{a.speed:g} m/s" if a.speed else "the file's speed"
    print(f"trim: root incidence {math.degrees(theta):.4f} deg ({theta:.8f} rad; cos "
          f"{math.cos(theta):.9f}, sin {math.sin(theta):.9f}) at {speed}")
    print(f"air force {lift} N, weight {weight:.4f} N")
    print(f"tip position {tip[0]} m; tip w_y {tip[2]} (twist "
          f"{math.degrees(math.atan2(tip[2][2], tip[2][0])) - math.degrees(theta):.3f} deg "
          "beyond the root)")


if __name__ == "__main__":
    main()
