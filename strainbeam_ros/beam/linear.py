"""Linear state-space model for controller design (docs/theory/linearization.md).

About the static aeroelastic equilibrium at a speed (beam/flutter.py):
``x' = A x + B u``, ``y = C x + D u`` with the state ``x = [d eps (n_s);
d eps' (n_s); d mu (n_mu)]`` (strain [-, 1/m], strain rate, inflow states
[m/s]) and named inputs and outputs:

inputs
  ``force:<station>:<x|y|z>``   body-frame (dead) force at a station [N]
  ``moment:<station>:<x|y|z>``  body-frame (dead) moment at a station [N m]
  ``flap:<name>``               flap deflection [rad]
  ``gust:<x|y|z>``              gust velocity along a body axis on every strip [m/s]
                                (uniform: no convection delay over the wing)
  ``gust_rate:<x|y|z>``         its rate [m/s^2] (apparent mass of the gust)
outputs
  ``gauge:<name>``              strain gauge reading [-]
  ``station:<name>:<x|y|z>``    station displacement in the body frame [m]
  ``root:<member>:<N|Mx|My|Mz>`` internal force of the member's root element,
                                k (eps - eps0) + c eps' [N, N m]: extension,
                                twist and the two bending moments

``D`` is zero for these outputs.  ``A`` is ``E^-1 F`` of
:class:`~.flutter.LinearAeroelastic`, so its eigenvalues are the flutter
sweep's at that speed.  Export with :func:`save` to ``.npz`` or ``.mat``
(``A, B, C, D``, names as string arrays, ``speed``): python-control
``control.ss(A, B, C, D)``; MATLAB ``S = load('ss.mat'); ss(S.A, S.B, S.C, S.D)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import ModelError
from .flutter import linearize
from .system import BeamSystem

_AX = {"x": 0, "y": 1, "z": 2}
_ROOT = {"N": 0, "Mx": 1, "My": 2, "Mz": 3}


@dataclass
class StateSpace:
    """A, B, C, D (2-D arrays), state/input/output names, speed [m/s], and
    the LinearAeroelastic it was built from."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: list
    input_names: list
    output_names: list
    speed: float
    linear: object = None


def default_inputs(model):
    names = [f"flap:{f.name}" for s in model.aero.surfaces for f in s.flaps]
    return names + ["gust:z"]


def default_outputs(model):
    return ([f"gauge:{g.name}" for g in model.gauges]
            + [f"station:{n}:z" for n in model.stations])


def state_space(model, loads=None, inputs=None, outputs=None, speed=None,
                system: BeamSystem = None, air=None, flaps=None) -> StateSpace:
    """The named linear model about the static equilibrium at ``speed``
    [m/s] (default the file's freestream); ``air``, ``flaps`` as in
    :func:`~.flutter.linearize`; ModelError for an unknown name."""
    sys = system or BeamSystem(model)
    lin = linearize(model, loads, speed, system=sys, air=air, flaps=flaps)
    inputs = list(inputs) if inputs else default_inputs(model)
    outputs = list(outputs) if outputs else default_outputs(model)
    ns, nm = lin.ns, lin.n_mu
    n = 2 * ns + nm
    st = sys.kin.evaluate(lin.static.eps, order=1)
    blk = lin.blocks
    aero = sys.aero
    G = np.zeros((n, len(inputs)))
    for j, name in enumerate(inputs):
        G[:, j] = _input_column(name, model, sys, st, blk, aero, ns, nm)
    Cm = np.zeros((len(outputs), n))
    for i, name in enumerate(outputs):
        Cm[i] = _output_row(name, model, sys, st, ns, nm)
    A = lin.A
    B = G.copy()
    B[ns:2 * ns] = sla.solve(lin.M, G[ns:2 * ns])
    ss = aero.state_strips
    snames = ([f"eps[{e}].{c}" for e in range(model.n_elements)
               for c in ("eps_x", "k_x", "k_y", "k_z")])
    snames = snames + [f"d/dt {s}" for s in snames]
    snames += [f"mu[{model.members[model.node_member[aero.nodes[i]]].name}@"
               f"{model.node_s[aero.nodes[i]]:g}][{k}]" for i in ss for k in range(aero.N)]
    return StateSpace(A, B, Cm, np.zeros((len(outputs), len(inputs))), snames, inputs,
                      outputs, lin.speed, lin)


def _bad(model, name, what, valid):
    raise ModelError("<arguments>", what, f"unknown {what[:-1]} '{name}' (expected "
                                          f"{valid})")


def _input_column(name, model, sys, st, blk, aero, ns, nm):
    parts = name.split(":")
    col = np.zeros(2 * ns + nm)
    kind = parts[0]
    if kind in ("force", "moment") and len(parts) == 3 and parts[2] in _AX:
        if parts[1] not in model.stations:
            _bad(model, name, "inputs", f"a station of {', '.join(model.stations) or '(none)'}")
        node = model.stations[parts[1]].node
        e = np.zeros(3)
        e[_AX[parts[2]]] = 1.0
        f = np.zeros((sys.N, 4, 3))
        if kind == "force":
            f[node, 0] = e
        else:
            W = st.H[node, 1:]
            mu = W @ e                           # local components of the moment
            f[node, 1] = mu[2] * W[1]
            f[node, 2] = mu[0] * W[2]
            f[node, 3] = mu[1] * W[0]
        col[ns:2 * ns] = st.adjoint(f)
        return col
    if kind == "flap" and len(parts) == 2:
        if parts[1] not in aero.flap_names:
            _bad(model, name, "inputs", f"a flap of {', '.join(aero.flap_names) or '(none)'}")
        j = aero.flap_names.index(parts[1])
        col[ns:2 * ns] = blk["B_delta"][:, j]
        col[2 * ns:] = blk["Bmu_delta"][:, j]
        return col
    if kind == "gust" and len(parts) == 2 and parts[1] in _AX:
        j = _AX[parts[1]]
        col[ns:2 * ns] = blk["B_gust"][:, j]
        col[2 * ns:] = blk["Bmu_gust"][:, j]
        return col
    if kind == "gust_rate" and len(parts) == 2 and parts[1] in _AX:
        col[ns:2 * ns] = blk["B_gust_rate"][:, _AX[parts[1]]]
        return col
    _bad(model, name, "inputs", "force:<station>:<x|y|z>, moment:<station>:<x|y|z>, "
                                "flap:<name>, gust:<x|y|z> or gust_rate:<x|y|z>")


def _output_row(name, model, sys, st, ns, nm):
    parts = name.split(":")
    row = np.zeros(2 * ns + nm)
    kind = parts[0]
    if kind == "gauge" and len(parts) == 2:
        from .outputs import gauge_matrix
        gs = [g for g in model.gauges if g.name == parts[1]]
        if not gs:
            _bad(model, name, "outputs", f"a gauge of "
                                         f"{', '.join(g.name for g in model.gauges) or '(none)'}")
        row[:ns] = gauge_matrix(model, gs)[0]
        return row
    if kind == "station" and len(parts) == 3 and parts[2] in _AX:
        if parts[1] not in model.stations:
            _bad(model, name, "outputs", f"a station of {', '.join(model.stations) or '(none)'}")
        node = model.stations[parts[1]].node
        row[:ns] = st.J[node, 0, _AX[parts[2]]].reshape(-1)
        return row
    if kind == "root" and len(parts) == 3 and parts[2] in _ROOT:
        if parts[1] not in model.member_index:
            _bad(model, name, "outputs", f"a member of {', '.join(model.member_index)}")
        e = int(model.member_elements(parts[1])[0])
        j = _ROOT[parts[2]]
        sec = model.sections[e]
        k = np.asarray(sec.stiffness, float)[j]
        row[4 * e:4 * e + 4] = k
        row[ns + 4 * e:ns + 4 * e + 4] = sec.damping * k
        return row
    _bad(model, name, "outputs", "gauge:<name>, station:<name>:<x|y|z> or "
                                 "root:<member>:<N|Mx|My|Mz>")


def save(ssm: StateSpace, path) -> None:
    """Write ``.npz`` (numpy) or ``.mat`` (scipy.io.savemat, MATLAB 5)."""
    path = str(path)
    d = dict(A=ssm.A, B=ssm.B, C=ssm.C, D=ssm.D, speed=np.array([[ssm.speed]]),
             state_names=np.array(ssm.state_names, dtype=object),
             input_names=np.array(ssm.input_names, dtype=object),
             output_names=np.array(ssm.output_names, dtype=object))
    if path.endswith(".mat"):
        import scipy.io
        scipy.io.savemat(path, d)
    elif path.endswith(".npz"):
        d = {k: (np.array(v, dtype=str) if k.endswith("_names") else v) for k, v in d.items()}
        np.savez(path, **d)
    else:
        raise ModelError("<arguments>", "--out", f"expected a .npz or .mat file, got {path!r}")
