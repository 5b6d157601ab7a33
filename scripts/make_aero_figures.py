#!/usr/bin/env python3
"""Regenerate the aeroelastic study figures of docs/aeroelastic.md.

    python3 scripts/make_aero_figures.py [--out docs]

Runs, with config/hale_wing_aero.yaml and config/goland_wing.yaml:

* root locus of the HALE wing (Patil, Hodges & Cesnik 2001) from 4 to
  40 m/s, each speed linearized about its own static equilibrium, and
  the damping ratio of its oscillatory roots against speed (a V-g plot) (flutter and
  divergence marked); the same for the Goland wing;
* a 1-cosine gust (L_g = 10 m, w0 = 0.05 m/s) on the HALE wing at 25 m/s:
  tip deflection of the nonlinear Transient against the linear
  state-space model (beam/linear.py);
* the flutter boundary in time: Goland wing started in its flutter mode
  at 130 m/s (below flutter: decays) and 145 m/s (above: grows).

Writes docs/aero_root_locus.png, docs/aero_gust.png, docs/aero_boundary.png
and prints the numbers quoted in docs/aeroelastic.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from scipy.linalg import expm  # noqa: E402
from scipy.signal import lsim  # noqa: E402

from strainbeam_ros.beam.transient import Transient  # noqa: E402
from strainbeam_ros.beam.flutter import flutter_sweep, linearize  # noqa: E402
from strainbeam_ros.beam.linear import state_space  # noqa: E402
from strainbeam_ros.beam.system import BeamSystem  # noqa: E402
from strainbeam_ros.formats.load_file import loads_from_dict  # noqa: E402
from strainbeam_ros.formats.model_file import load_model  # noqa: E402

CONFIG = REPO / "config"


def root_locus(ax_rl, ax_g, path, speeds, wmax, title):
    m = load_model(path)
    res = flutter_sweep(m, speeds)
    cmap = plt.get_cmap("viridis")
    for p in res.sweep:
        ev = p["eigenvalues"]
        sel = (ev.imag > 0.5) & (ev.imag < wmax) & (ev.real > -0.6 * wmax)
        c = cmap((p["speed"] - speeds[0]) / (speeds[-1] - speeds[0]))
        ax_rl.plot(ev.real[sel], ev.imag[sel], ".", color=c, ms=4)
    ax_rl.axvline(0, color="k", lw=0.8)
    ax_rl.set_xlabel("real part [1/s]")
    ax_rl.set_ylabel("imaginary part [rad/s]")
    ax_rl.set_title(f"{title}: root locus {speeds[0]:g}-{speeds[-1]:g} m/s")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(speeds[0], speeds[-1]))
    plt.colorbar(sm, ax=ax_rl, label="speed [m/s]")
    for p in res.sweep:
        ev = p["eigenvalues"]
        sel = (ev.imag > 0.5) & (ev.imag < wmax)
        zeta = -ev.real[sel] / np.abs(ev[sel])
        ax_g.scatter(np.full(zeta.size, p["speed"]), zeta, c=ev.imag[sel], cmap="plasma",
                     vmin=0, vmax=wmax, s=9)
    ax_g.axhline(0, color="k", lw=0.8)
    ax_g.set_ylim(-0.15, 0.3)
    if res.flutter_speed:
        ax_g.axvline(res.flutter_speed, color="r", ls="--",
                     label=f"flutter {res.flutter_speed:.2f} m/s, "
                           f"{2 * np.pi * res.flutter_frequency_hz:.2f} rad/s")
    if res.divergence_speed:
        ax_g.axvline(res.divergence_speed, color="b", ls=":",
                     label=f"divergence {res.divergence_speed:.2f} m/s")
    ax_g.set_xlabel("speed [m/s]")
    ax_g.set_ylabel(f"damping ratio of the roots < {wmax:g} rad/s (colour: frequency)")
    ax_g.legend(fontsize=8)
    ax_g.set_title(title)
    return res


def gust(ax):
    m = load_model(CONFIG / "hale_wing_aero.yaml")
    w0, L, V, t0, T, dt = 0.05, 10.0, 25.0, 0.05, 3.0, 0.005
    ssm = state_space(m, inputs=["gust:z", "gust_rate:z"], outputs=["station:tip:z"])
    tt = np.linspace(0.0, T, 12001)
    x = V * (tt - t0)
    inside = (x >= 0) & (x <= L)
    w = np.where(inside, 0.5 * w0 * (1 - np.cos(2 * np.pi * x / L)), 0.0)
    wd = np.where(inside, 0.5 * w0 * np.sin(2 * np.pi * x / L) * 2 * np.pi * V / L, 0.0)
    _, y, _ = lsim((ssm.A, ssm.B, ssm.C, ssm.D), np.stack([w, wd], 1), tt)
    loads = loads_from_dict({"gusts": [{"type": "one_minus_cosine", "length": L,
                                        "amplitude": w0, "start": t0}]}, m)
    tr = Transient(m, loads=loads, rho_inf=0.9, tol=1e-9)
    tip = m.stations["tip"].node
    ts, zs = [0.0], [0.0]
    while tr.t < T - 1e-9:
        tr.step(dt)
        ts.append(tr.t)
        zs.append(tr.H[tip, 0, 2])
    ax.plot(tt, 1e3 * y, "k-", label="linear state space (lsim)")
    ax.plot(ts[::8], 1e3 * np.array(zs[::8]), "r.", label="nonlinear Transient")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tip deflection [mm]")
    ax.set_title(f"HALE wing, 25 m/s: 1-cosine gust L_g = {L:g} m, w0 = {w0:g} m/s")
    ax.legend(fontsize=8)
    err = np.abs(np.array(zs) - np.interp(ts, tt, y)).max() / np.abs(y).max()
    return err, np.abs(y).max()


def boundary(ax):
    m = load_model(CONFIG / "goland_wing.yaml")
    out = {}
    for V, col in ((130.0, "b"), (145.0, "r")):
        sys_ = BeamSystem(m)
        ns = sys_.ns
        lin = linearize(m, speed=V, system=sys_)
        ev, vec = np.linalg.eig(lin.A)
        i = int(np.argmin(np.abs(ev - 70j)))
        v = vec[:, i] / vec[:ns, i][np.argmax(np.abs(vec[:ns, i]))]
        x0 = np.real(v) * 1e-4 / (np.abs(np.real(v[:ns])).max() * 6.096)
        eps0 = lin.static.eps.ravel()
        st0 = sys_.kin.evaluate(eps0.reshape(-1, 4), order=1)
        mu = sys_.aero.steady_states(st0.H[sys_.aero.nodes])
        mu[sys_.aero.state_strips] += x0[2 * ns:].reshape(len(sys_.aero.state_strips), -1)
        tr = Transient(m, system=sys_, eps=(eps0 + x0[:ns]).reshape(-1, 4),
                           eps_dot=x0[ns:2 * ns].reshape(-1, 4), mu=mu, tol=1e-10)
        tip = m.stations["tip"].node
        ts, zs = [], []
        for _ in range(400):
            tr.step(0.002)
            ts.append(tr.t)
            zs.append(1e3 * (tr.H[tip, 0, 2] - st0.H[tip, 0, 2]))
        ax.plot(ts, zs, col, lw=0.8, label=f"{V:g} m/s (root {ev[i].real:+.2f} "
                                           f"{ev[i].imag:+.1f}i 1/s)")
        out[V] = ev[i]
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tip deflection [mm]")
    ax.set_title("Goland wing, nonlinear transient from the flutter mode")
    ax.legend(fontsize=8)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(REPO / "docs"))
    args = ap.parse_args()
    out = Path(args.out)
    fig, axs = plt.subplots(2, 2, figsize=(12, 9))
    hale = root_locus(axs[0, 0], axs[0, 1], CONFIG / "hale_wing_aero.yaml",
                      np.arange(4.0, 40.01, 2.0), 60.0, "HALE wing")
    gol = root_locus(axs[1, 0], axs[1, 1], CONFIG / "goland_wing.yaml",
                     np.arange(40.0, 260.01, 10.0), 200.0, "Goland wing")
    fig.tight_layout()
    fig.savefig(out / "aero_root_locus.png", dpi=110)
    print(f"HALE: flutter {hale.flutter_speed:.3f} m/s at "
          f"{2 * np.pi * hale.flutter_frequency_hz:.3f} rad/s, divergence "
          f"{hale.divergence_speed:.3f} m/s")
    print(f"Goland: flutter {gol.flutter_speed:.3f} m/s at "
          f"{2 * np.pi * gol.flutter_frequency_hz:.3f} rad/s, divergence "
          f"{gol.divergence_speed:.3f} m/s")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    err, peak = gust(ax)
    fig.tight_layout()
    fig.savefig(out / "aero_gust.png", dpi=110)
    print(f"gust: peak tip deflection {1e3 * peak:.3f} mm, nonlinear vs linear {err:.2e}")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    roots = boundary(ax)
    fig.tight_layout()
    fig.savefig(out / "aero_boundary.png", dpi=110)
    print("boundary roots:", roots)


if __name__ == "__main__":
    main()
