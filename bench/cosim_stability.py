"""Flight-stack co-simulation at full scale: the added mass of the flying
wing and the stability of the coupling schemes by axis (docs/cosimulation.md).

The flying default wing (config/hale_wing_flight.yaml) at its trim, on a
rigid body free in one axis at a time, under a constant 1 N (1 N m) force,
exchanging every DT (default 5 ms) for STEPS exchanges (default 200):

* the 6x6 one-exchange added mass (beam/coupling.py ``added_mass``, about
  the root point = B's origin);
* per axis and mass ratio (body mass over the wing's 12 kg; for the
  rotations, body inertia over the wing's rigid inertia about B's origin
  on that axis) the per-exchange growth of the exchange-to-exchange
  oscillation (> 1: unstable) of ``loose`` and ``added_mass`` coupling,
  and their largest acceleration error against the ``strong`` loop
  (Aitken, tolerance 1e-8) from the 10th exchange on (the first ones
  carry the one-exchange lag of the force step), relative to the
  largest strong acceleration, where both ran through; "alt" the fraction
  of sign changes of the last exchange-to-exchange differences (1: the
  near-Nyquist oscillation of an exchange instability; a slow growth
  without it is the coupled system's own motion);
* the strong loop's iterations per exchange.

    .venv/bin/python bench/cosim_stability.py [--steps N] [--dt DT]
        [--axes x,y,z] [--ratios 2,1,0.5,...] [--model PATH] [--wing-tol TOL]

Prints figures only (no assertion); a long run (minutes).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from strainbeam_ros.beam.coupling import DOFS, Cosimulation, RigidBody, added_mass  # noqa: E402
from strainbeam_ros.beam.mass_properties import mass_properties  # noqa: E402
from strainbeam_ros.beam.transient import Transient  # noqa: E402
from strainbeam_ros.errors import SolverError  # noqa: E402
from strainbeam_ros.formats.model_file import load_model  # noqa: E402


def growth(u, skip=5, ok=True):
    """Per-exchange amplification of the exchange-to-exchange differences
    of u; for a run cut short (blown up), the median ratio of consecutive
    differences over its last exchanges."""
    d = np.abs(np.diff(u))
    if not ok:
        r = d[1:][-10:] / np.maximum(d[:-1][-10:], 1e-300)
        return float(np.median(r)) if r.size else np.inf
    n = len(d)
    if n < skip + 10:
        skip = 1
    w = max(2, min(10, (n - skip) // 3))
    a = d[skip:skip + w].max()
    b = d[-w:].max()
    if not (a > 0 and np.isfinite(b)):
        return np.inf
    return (b / a) ** (1.0 / max(n - skip - w, 1))


def run(model, base, dof, ratio, scheme, dt, steps, ref_mass, wing_tol=1e-10, **kw):
    j = DOFS.index(dof)
    F = np.zeros(6)
    F[j] = 1.0
    sim = Transient(model, eps=base, tol=wing_tol)
    m = ratio * ref_mass
    if j < 3:
        body = RigidBody(m, inertia_cm=np.eye(3), dofs=(dof,), force=lambda t, b: F)
    else:
        J = np.eye(3)
        J[j - 3, j - 3] = m
        body = RigidBody(1.0, inertia_cm=J, dofs=(dof,), force=lambda t, b: F)
    cs = Cosimulation(sim, body, dt, scheme=scheme, **kw)
    ok = True
    try:
        for _ in range(steps):
            cs.step()
            if abs(cs.body.accel[j]) > 1e4:
                ok = False
                break
    except SolverError:
        ok = False
    u = np.asarray(cs.history["u"])[:, j]
    return u, ok, cs.iterations


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(ROOT / "config" / "hale_wing_flight.yaml"))
    ap.add_argument("--dt", type=float, default=5e-3)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--axes", default="x,y,z")
    ap.add_argument("--wing-tol", type=float, default=1e-10,
                    help="the wing's Newton tolerance (below the strong loop's 1e-8: the "
                         "wrench's iteration noise must not stall the interface iteration)")
    ap.add_argument("--ratios", default="2,1,0.5,0.25,0.15,0.1,0.05,0.01")
    args = ap.parse_args(argv)
    model = load_model(args.model)
    sim = Transient(model)
    sim.solve_static()
    base = sim.eps
    t0 = time.perf_counter()
    A = added_mass(sim, args.dt)
    print(f"model {args.model}, exchange dt = {args.dt:g} s, {args.steps} exchanges")
    print(f"added mass (about the root point; rows F, M; columns a, alpha; "
          f"{1e3 * (time.perf_counter() - t0):.1f} ms):")
    for name, M in A.items():
        print(f"  {name}:")
        for row in M:
            print("    " + " ".join(f"{v:10.4g}" for v in row))
    A_O = sum(added_mass(sim, args.dt, about="origin").values())
    props = mass_properties(model, sim.H)["total"]
    M6 = props.spatial_inertia()
    print(f"  rigid diagonal (about B's origin): {' '.join(f'{v:.4g}' for v in np.diag(M6))}")
    ratios = [float(r) for r in args.ratios.split(",")]
    print()
    print("axis  ratio  body      loose growth (alt)  loose err  added-mass growth (alt)  "
          "am err  strong its")
    print("(body: kg or kg m^2; alt: fraction of sign changes of the last 20 "
          "exchange-to-exchange differences, 1 = near-Nyquist)")
    for dof in args.axes.split(","):
        j = DOFS.index(dof)
        ref_mass = M6[j, j]
        for r in ratios:
            us, oks, its = run(model, base, dof, r, "strong", args.dt, args.steps, ref_mass,
                               wing_tol=args.wing_tol, tol=1e-8, max_iter=100)
            scale = np.abs(us).max() if oks else np.nan
            cells = []
            for scheme in ("loose", "added_mass"):
                u, ok, _ = run(model, base, dof, r, scheme, args.dt, args.steps, ref_mass,
                               wing_tol=args.wing_tol, added_mass_matrix=A_O)
                g = growth(u, ok=ok)
                dd = np.diff(u)[-21:]
                alt = float(np.mean(dd[1:] * dd[:-1] < 0)) if dd.size > 1 else np.nan
                err = (np.abs(u - us)[10:].max() / scale if ok and oks and len(u) == len(us)
                       else np.nan)
                cells.append((g, ok, err, alt))
            (g1, ok1, e1, a1), (g2, ok2, e2, a2) = cells
            it = f"{np.mean(its):.2f} (max {max(its)})" if oks else "failed"
            print(f"{dof:5s} {r:5.3g}  {r * ref_mass:8.4g}  {g1:8.4g}{'' if ok1 else ' blow'}"
                  f" ({a1:.2f})  {e1:9.3g}  {g2:12.4g}{'' if ok2 else ' blow'} ({a2:.2f})"
                  f"  {e2:7.3g}  {it}", flush=True)


if __name__ == "__main__":
    main()
