"""The steady air loads of a static state as numbers (what ``strainbeam
static`` reports for a model with ``aero``).

The strips' loads are those of the static solver (docs/theory/aerodynamics.md
Sec. 2, at rest, lambda = 0) with the same inputs: the air data, the held
flap deflections plus the load case's schedules
(:meth:`~.strips.AeroModel.flap_deflection`) and the body rotation of the
load case's steady body motion (:meth:`~.strips.AeroModel.air_motion`).
"""

from __future__ import annotations

import numpy as np

from .strips import AeroModel


def surface_roots(model) -> dict:
    """{surface member name: global node number of its root}."""
    return {s.member: model.member_root_node[model.member_index[s.member]]
            for s in model.aero.surfaces}


def air_loads(model, H, loads=None, air=None, flaps=None, t: float = 0.0,
              aero: AeroModel = None) -> dict:
    """Steady air loads of the static state ``H`` (N, 4, 3) [m, B] as a dict.

    loads: the LoadSet of the case (flap schedules and the body motion at
    ``t`` [s]); air: AirData (default the model's); flaps: held flap
    deflections [rad] ((n_flaps,) or name -> rad; default none); aero: an
    AeroModel to take instead of the model's (its air and held flaps).
    Per strip (node) of every surface: member, s [m], lift, drag [N/m] (per
    unit span, normal to and along the relative wind), moment [N m/m]
    about the beam line (nose up), alpha [rad]; totals: total_force (3,)
    [N, body frame], total_lift [N] (lift per unit span times strip
    width); root_moment: per surface the moment (3,) [N m, body frame] of
    its air loads about its root node; air_density [kg/m^3] and
    freestream (3,) [m/s, B] of the evaluation."""
    aero = (AeroModel(model) if aero is None else aero).with_air(air, flaps)
    H = np.asarray(H, float)
    Hn = H[aero.nodes]
    delta = aero.flap_deflection(loads, t)
    body = aero.body_air_motion(getattr(loads, "body_motion", None), t, model.gravity)
    fs, _, d = aero.strip_loads(Hn, delta=delta, steady=True, details=True, body=body)
    strips = []
    for i, n in enumerate(aero.nodes):
        strips.append(dict(member=model.members[model.node_member[n]].name,
                           s=float(model.node_s[n]), lift=float(d["lift"][i]),
                           drag=float(d["drag"][i]), moment=float(d["moment"][i]),
                           alpha=float(d["alpha"][i])))
    force = fs[:, 0].sum(axis=0)
    roots = {}
    for name, rn in surface_roots(model).items():
        sel = model.node_member[aero.nodes] == model.member_index[name]
        r = Hn[sel, 0] - H[rn, 0]
        # f[2] = w M a_z, so (f[2] . w_z) w_x = w M a_x, the strip's moment vector
        mom_vec = (fs[sel, 2] * Hn[sel, 3]).sum(axis=1)[:, None] * Hn[sel, 1]
        roots[name] = (np.cross(r, fs[sel, 0]).sum(axis=0) + mom_vec.sum(axis=0)).tolist()
    return dict(air_density=aero.rho, freestream=aero.V_inf.tolist(),
                total_force=force.tolist(),
                total_lift=float((d["lift"] * aero.width).sum()),
                root_moment=roots, strips=strips)
