#!/usr/bin/env python3
"""Render docs/wing.png, the README picture: the default wing
(config/hale_wing.yaml) undeformed, at its 1 g equilibrium, and at a
snapshot per simulated second of a transient under the demo tip load
(config/demo_loads.yaml), each coloured by its time (colour bar), with the
gauge readings in microstrain beside it.  Uses the solver library only (no
ROS topics): the model, load and start of scripts/demo.sh.

    python3 scripts/make_readme_picture.py [--out docs/wing.png] [--duration 6]
"""

import argparse
import os
import sys

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)

from strainbeam_ros.formats.load_file import load_loads  # noqa: E402
from strainbeam_ros.formats.model_file import load_model  # noqa: E402
from strainbeam_ros.beam.outputs import gauge_matrix  # noqa: E402
from strainbeam_ros.beam.static import solve_static  # noqa: E402
from strainbeam_ros.beam.transient import Transient  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "wing.png"))
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--dt", type=float, default=0.0025)
    args = ap.parse_args(argv)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.cm
    import matplotlib.colors
    import matplotlib.pyplot as plt

    model = load_model(os.path.join(ROOT, "config", "hale_wing.yaml"))
    loads = load_loads(os.path.join(ROOT, "config", "demo_loads.yaml"), model)
    G = gauge_matrix(model)
    names = [g.name for g in model.gauges]
    one_g = solve_static(model)
    sim = Transient(model, loads, rho_inf=0.9, eps=one_g.eps)
    snaps, ts, gauges = [], [], []
    n_steps = int(round(args.duration / args.dt))
    every = max(1, int(round(1.0 / args.dt)))       # a snapshot per simulated second
    for k in range(n_steps):
        sim.step(args.dt)
        ts.append(sim.t)
        gauges.append(G @ sim.eps.ravel())
        if (k + 1) % every == 0:
            snaps.append((sim.t, sim.H[:, 0]))
    gauges = np.array(gauges)

    fig = plt.figure(figsize=(13, 4.6))
    gs = fig.add_gridspec(1, 2, width_ratios=[1.35, 1.0])
    ax = fig.add_subplot(gs[0])
    p0 = model_nodes(model)
    ax.plot(-p0[:, 1], p0[:, 2], "k--", lw=1, label="undeformed")
    ax.plot(-one_g.H[:, 0, 1], one_g.H[:, 0, 2], color="black", lw=2.5,
            label="1 g static equilibrium (t = 0)")
    # every snapshot coloured by its time, with a colour bar for the scale
    cmap = plt.get_cmap("viridis")
    norm = matplotlib.colors.Normalize(vmin=0.0, vmax=args.duration)
    for t, p in snaps:
        ax.plot(-p[:, 1], p[:, 2], color=cmap(norm(t)), lw=1.3)
        ax.plot(-p[-1, 1], p[-1, 2], "o", color=cmap(norm(t)), ms=4)
    sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=ax, pad=0.02, fraction=0.04, shrink=0.8)
    cb.set_label("snapshot time t [s]")
    ax.set_xlabel("spanwise distance from the root, -y [m]")
    ax.set_ylabel("z [m] (up)")
    ax.set_aspect("equal")
    ax.set_ylim(min(p[-1, 2] for _, p in snaps) - 1.0, 1.2)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)   # empty corner under the root
    ax.set_title(f"default wing (HALE, Patil et al. 2001), front view, true scale: gravity\n"
                 f"+ 20 N sin(1 rad/s t) at the tip from 1 g, a snapshot every "
                 f"{snaps[1][0] - snaps[0][0]:.0f} s", fontsize=9)
    ax2 = fig.add_subplot(gs[1])
    for j, name in enumerate(names):
        ax2.plot(ts, gauges[:, j] * 1e6, label=name)
    ax2.set_xlabel("simulated time t [s]")
    ax2.set_ylabel("gauge surface strain [µε]")
    ax2.set_title("virtual strain gauges (eps_x - y k_z + z k_y at the gauge points)",
                  fontsize=9)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.suptitle("The solver library alone (Transient, dt = "
                 f"{args.dt:g} s), the same model, load and start as scripts/demo.sh",
                 fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}: tip z at 1 g {one_g.H[-1, 0, 2]:+.3f} m, "
          f"range under the demo load {min(p[-1, 2] for _, p in snaps):+.3f} .. "
          f"{max(p[-1, 2] for _, p in snaps):+.3f} m")


def model_nodes(model):
    from strainbeam_ros.beam.kinematics import Kinematics
    return Kinematics(model).evaluate(np.asarray(model.eps0).reshape(-1, 4), order=0).H[:, 0]


if __name__ == "__main__":
    main()
