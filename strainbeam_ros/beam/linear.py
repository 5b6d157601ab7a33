"""Linear state-space model for controller design (docs/theory/linearization.md).

About the static (aeroelastic) equilibrium at a speed (beam/flutter.py):
``x' = A x + B u``, ``y = C x + D u`` with the state ``x = [d eps (n_s);
d eps' (n_s); d mu (n_mu)]`` (strain [-, 1/m], strain rate, inflow states
[m/s]; n_mu = 0 for a model without ``aero``: a structural model about the
equilibrium under the loads and gravity) and named inputs and outputs:

inputs
  ``force:<station>:<x|y|z>``   body-frame (dead) force at a station [N]
  ``moment:<station>:<x|y|z>``  body-frame (dead) moment at a station [N m]
  ``flap:<name>``               flap deflection [rad] (aero)
  ``gust:<x|y|z>``              gust velocity along a body axis on every strip [m/s]
                                (uniform: no convection delay over the wing) (aero)
  ``gust_rate:<x|y|z>``         its rate [m/s^2] (apparent mass of the gust) (aero)
  ``body_accel:<x|y|z>``        linear acceleration of B's origin [m/s^2], B frame
                                (inertial loads only: the air sees B's velocity
                                through the freestream, not through this input)
  ``body_alpha:<x|y|z>``        angular acceleration of B [rad/s^2], B frame
  ``body_rate:<x|y|z>``         angular velocity of B [rad/s], B frame, about the
                                load case's steady rotation (centrifugal loads and,
                                with aero, the strips' air velocities)
outputs
  ``gauge:<name>``              strain gauge reading [-]
  ``station:<name>:<x|y|z>``    station displacement in the body frame [m]
  ``root:<member>:<N|Mx|My|Mz>`` internal force of the member's root element,
                                k (eps - eps0) + c eps' [N, N m]: extension,
                                twist and the two bending moments
  ``root_force:<member>:<x|y|z>``  force of the wing on the body [N] and
  ``root_moment:<member>:<x|y|z>`` its moment about the root point [N m], B frame
                                (root members; beam/outputs.py root_wrench)
  ``imu:<name>:<fx|fy|fz|wx|wy|wz>`` the IMU's specific force [m/s^2] and angular
                                velocity [rad/s], its node's local frame
                                (beam/outputs.py)

The root wrench and the IMU specific force contain the wing's accelerations
(d'Alembert loads, ``eps''``): their rows are ``C = C_x + C_a A[n_s:2n_s]``
and ``D = D_u + C_a B[n_s:2n_s]`` with ``C_a`` the derivative with respect
to ``eps''``, so a body acceleration has a direct feedthrough (the wing's
inertia on the body), as does a body rate into the IMU rate.  Every
derivative is analytic (node-level chain rule through the kinematics'
Jacobian J, the mass matrix, the loads' follower terms) or the strips'
analytic Jacobians (AeroModel.node_jacobians), except the air loads'
dependence on the body rotation (``body_rate``, ``body_alpha`` with aero):
central differences of the strip loads, relative error about 1e-9.
The other outputs have ``D = 0``.  ``A`` is ``E^-1 F`` of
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
from .body_motion import BodyState, body_accel, skew
from .flutter import linearize, linearize_structure
from .system import BeamSystem

_AX = {"x": 0, "y": 1, "z": 2}
_ROOT = {"N": 0, "Mx": 1, "My": 2, "Mz": 3}
_IMU = {"fx": 0, "fy": 1, "fz": 2, "wx": 3, "wy": 4, "wz": 5}
#: relative step of the central differences of the strip loads in the body
#: rotation (error ~ step^2 truncation + 1e-16/step round-off)
BODY_STEP = 1e-5


@dataclass
class StateSpace:
    """A, B, C, D (2-D arrays), state/input/output names, speed [m/s] (0
    for a structural model), and the LinearAeroelastic it was built from."""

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
    """Every flap and gust:z with aero; body_accel:z without."""
    if getattr(model, "aero", None) is None:
        return ["body_accel:z"]
    names = [f"flap:{f.name}" for s in model.aero.surfaces for f in s.flaps]
    return names + ["gust:z"]


def default_outputs(model):
    return ([f"gauge:{g.name}" for g in model.gauges]
            + [f"station:{n}:z" for n in model.stations])


class _Point:
    """The equilibrium's node-level quantities the input columns and output
    rows are built from (N nodes, n_s strains, m directions):

    J (m=n_s: N, 4, 3) stacked as (n_s, N, 4, 3); the node loads f0 (N, 4,
    3) of the equilibrium (applied, air, minus the body-motion inertia
    M H_b); the node accelerations acc0 = H_b; the body state bs0; and the
    derivatives of the node loads with respect to eps, eps', eps'', mu
    (each (m, N, 4, 3))."""

    def __init__(self, model, sys, lin, loads):
        self.model, self.sys, self.lin = model, sys, lin
        st = self.st = sys.kin.evaluate(lin.static.eps, order=1)
        N, ns = sys.N, sys.ns
        self.ns, self.nm = ns, lin.n_mu
        self.H = st.H
        self.J = np.moveaxis(st.J.reshape(N, 4, 3, ns), -1, 0)    # (ns, N, 4, 3)
        bs = lin.body
        self.bs0 = bs if bs is not None else BodyState(np.zeros(3), np.zeros(3),
                                                       np.zeros(3), -sys.g)
        P0 = self.bs0.P
        Om0 = self.bs0.Omega
        self.acc0 = body_accel(self.bs0, st.H)
        f_ext, intens = sys.node_load_matrix(st, loads, 0.0)
        self.aero = lin.aero
        f_air = lin.blocks["f"] if self.aero is not None else 0.0
        self.f0 = f_ext + f_air - sys.mass_times(self.acc0)
        self.dacc_q = self.J @ P0.T
        self.dacc_qd = 2.0 * self.J @ Om0.T
        self.df_q = (_dfext(sys, st, intens, self.J) - self._M(self.dacc_q))
        self.df_qd = -self._M(self.dacc_qd)
        self.df_qdd = -self._M(self.J)
        self.df_mu = np.zeros((self.nm, N, 4, 3))
        self.jac = None
        if self.aero is not None:
            a = self.aero
            self.body_air = a.air_motion(bs)
            self.mu0 = lin.blocks["mu0"]
            wrt = ("H", "Hd", "Hdd", "mu", "delta", "gust", "gust_rate")
            self.jac = a.node_jacobians(st.H[a.nodes], mu=self.mu0, wrt=wrt, delta=lin.delta,
                                        body=self.body_air)
            Jn = self.J[:, a.nodes].reshape(ns, a.n, 12)
            for g, tgt in (("H", self.df_q), ("Hd", self.df_qd), ("Hdd", self.df_qdd)):
                d = np.einsum("nij,mnj->mni", self.jac[g][0], Jn)
                self._scatter(tgt, d)
            ss = a.state_strips
            k = 0
            for i in ss:
                for j in range(a.N):
                    d = np.zeros((1, a.n, 12))
                    d[0, i] = self.jac["mu"][0][i, :, j]
                    self._scatter(self.df_mu[k:k + 1], d)
                    k += 1
        from .outputs import FlightOutputs
        self.fo = FlightOutputs(sys)

    def _M(self, X):
        """M X for stacked node arrays X (m, N, 4, 3)."""
        m, N = X.shape[0], self.sys.N
        Y = np.moveaxis(X, 0, -1).reshape(4 * N, 3 * m)
        return np.moveaxis(np.asarray(self.sys.M4 @ Y).reshape(N, 4, 3, m), -1, 0)

    def _scatter(self, target, d_strips):
        """Add strip-node loads (m, n_strips, 12) onto target (m, N, 4, 3)."""
        m = d_strips.shape[0]
        np.add.at(target, (slice(None), self.aero.nodes),
                  d_strips.reshape(m, self.aero.n, 4, 3))

    def strip_loads_body(self, bs):
        """Strip loads (N, 4, 3) and inflow rates of the state strips
        (flattened strip-major) at the equilibrium with body state ``bs``."""
        a = self.aero
        fs, mud = a.strip_loads(self.H[a.nodes], mu=self.mu0, delta=self.lin.delta,
                                body=a.air_motion(bs))
        f = np.zeros((self.sys.N, 4, 3))
        np.add.at(f, a.nodes, fs)
        return f, mud[a.state_strips].reshape(-1)

    def wrench(self, dH, df):
        """Linearized root wrench (m, n_roots, 6) of node perturbations dH,
        df (m, N, 4, 3) about (H, f0): W(H, f) is bilinear (beam/outputs.py)."""
        fo, H, f0 = self.fo, self.H, self.f0
        F = np.einsum("rn,mnc->mrc", fo.S, df[:, :, 0])
        mv = np.cross(H[None, :, 0], df[:, :, 0]) + np.cross(H[None, :, 1:], df[:, :, 1:]).sum(2)
        if dH is not None:
            mv = mv + np.cross(dH[:, :, 0], f0[None, :, 0]) \
                + np.cross(dH[:, :, 1:], f0[None, :, 1:]).sum(2)
        p0 = H[fo.root_nodes, 0]
        M = np.einsum("rn,mnc->mrc", fo.S, mv) - np.cross(p0[None], F)
        return np.concatenate([F, M], axis=2)

    def imu(self, k, dH, dHd, dacc, dw):
        """Linearized reading (m, 6) of IMU k (index into model.imus) for
        node perturbations dH, dHd (rates), dacc (accelerations) (m, N, 4, 3)
        and body rates dw (m, 3) (any may be None)."""
        n = int(self.fo.imu_nodes[k])
        W = self.H[n, 1:]
        m = next(x.shape[0] for x in (dH, dHd, dacc, dw) if x is not None)
        out = np.zeros((m, 6))
        a0 = self.acc0[n, 0] - self.sys.g
        if dH is not None:
            dW = dH[:, n, 1:]
            out[:, :3] += dW @ a0
            out[:, 3:] += dW @ self.bs0.w
        if dacc is not None:
            out[:, :3] += dacc[:, n, 0] @ W.T
        om = np.zeros((m, 3))
        if dHd is not None:
            om += 0.5 * np.cross(W[None], dHd[:, n, 1:]).sum(1)
        if dw is not None:
            om += dw
        out[:, 3:] += om @ W.T
        return out


def _dfext(sys, st, intens, J):
    """d f_ext / d eps (n_s, N, 4, 3) of the applied loads that turn with
    the nodes (follower forces, moments; the formula of
    BeamSystem.external_force), zero for dead forces and gravity."""
    Fd, Md, Ff, Mf, mu = intens
    out = np.zeros_like(J)
    live = np.flatnonzero(np.any(Ff != 0, 1) | np.any(Mf != 0, 1) | np.any(Md != 0, 1))
    if not live.size:
        return out
    W = st.H[live, 1:]
    dW = J[:, live, 1:]                                   # (m, nl, 3, 3)
    out[:, live, 0] = np.einsum("ni,mnic->mnc", Ff[live], dW)
    dmu = np.einsum("mnic,nc->mni", dW, Md[live])
    mul = mu[live]
    for row, (a, b) in ((1, (2, 1)), (2, (0, 2)), (3, (1, 0))):
        out[:, live, row] = dmu[:, :, a, None] * W[None, :, b] + mul[None, :, a, None] * dW[:, :, b]
    return out


def state_space(model, loads=None, inputs=None, outputs=None, speed=None,
                system: BeamSystem = None, air=None, flaps=None) -> StateSpace:
    """The named linear model about the static equilibrium at ``speed``
    [m/s] (default the file's freestream); ``air``, ``flaps`` as in
    :func:`~.flutter.linearize`.  A model without ``aero`` gives the
    structural model (:func:`~.flutter.linearize_structure`; ``speed``,
    ``air``, ``flaps`` and the air inputs are refused).  ModelError for an
    unknown name."""
    from ..beam.loads import LoadSet
    loads = LoadSet() if loads is None else loads
    sys = system or BeamSystem(model)
    if sys.aero is None:
        for name, val in (("--speed", speed), ("air", air), ("flaps", flaps)):
            if val is not None:
                raise ModelError(model.source, "aero", f"'{name}' needs a model with 'aero'")
        lin = linearize_structure(model, loads, system=sys)
    else:
        lin = linearize(model, loads, speed, system=sys, air=air, flaps=flaps)
    inputs = list(inputs) if inputs else default_inputs(model)
    outputs = list(outputs) if outputs else default_outputs(model)
    ns, nm = lin.ns, lin.n_mu
    n = 2 * ns + nm
    pt = _Point(model, sys, lin, loads)
    G = np.zeros((n, len(inputs)))
    U = [None] * len(inputs)              # node-level effect of each input
    for j, name in enumerate(inputs):
        G[:, j], U[j] = _input_column(name, model, sys, pt)
    A = lin.A
    B = G.copy()
    B[ns:2 * ns] = sla.solve(lin.M, G[ns:2 * ns])
    Cm = np.zeros((len(outputs), n))
    Dm = np.zeros((len(outputs), len(inputs)))
    for i, name in enumerate(outputs):
        Cm[i], Dm[i] = _output_row(name, model, sys, pt, A, B, U)
    snames = ([f"eps[{e}].{c}" for e in range(model.n_elements)
               for c in ("eps_x", "k_x", "k_y", "k_z")])
    snames = snames + [f"d/dt {s}" for s in snames]
    aero = sys.aero
    if aero is not None:
        snames += [f"mu[{model.members[model.node_member[aero.nodes[i]]].name}@"
                   f"{model.node_s[aero.nodes[i]]:g}][{k}]" for i in aero.state_strips
                   for k in range(aero.N)]
    return StateSpace(A, B, Cm, Dm, snames, inputs, outputs, lin.speed, lin)


def _bad(model, name, what, valid):
    raise ModelError("<arguments>", what, f"unknown {what[:-1]} '{name}' (expected "
                                          f"{valid})")


_INPUTS = ("force:<station>:<x|y|z>, moment:<station>:<x|y|z>, flap:<name>, gust:<x|y|z>, "
           "gust_rate:<x|y|z>, body_accel:<x|y|z>, body_alpha:<x|y|z> or body_rate:<x|y|z>")
_OUTPUTS = ("gauge:<name>, station:<name>:<x|y|z>, root:<member>:<N|Mx|My|Mz>, "
            "root_force:<member>:<x|y|z>, root_moment:<member>:<x|y|z> or "
            "imu:<name>:<fx|fy|fz|wx|wy|wz>")


def _input_column(name, model, sys, pt):
    """(column of G in E x' = F x + G u, node-level effect dict: df the node
    loads (N, 4, 3) beyond those of eps'', dacc the node accelerations, dw
    the body rate (3,))."""
    parts = name.split(":")
    ns, nm = pt.ns, pt.nm
    col = np.zeros(2 * ns + nm)
    kind = parts[0]
    st, aero = pt.st, pt.aero
    eff = dict(df=np.zeros((sys.N, 4, 3)), dacc=None, dw=None)
    axis = _AX.get(parts[-1]) if len(parts) >= 2 else None
    if kind in ("force", "moment") and len(parts) == 3 and axis is not None:
        if parts[1] not in model.stations:
            _bad(model, name, "inputs", f"a station of {', '.join(model.stations) or '(none)'}")
        node = model.stations[parts[1]].node
        e = np.zeros(3)
        e[axis] = 1.0
        f = eff["df"]
        if kind == "force":
            f[node, 0] = e
        else:
            W = st.H[node, 1:]
            mu = W @ e                           # local components of the moment
            f[node, 1] = mu[2] * W[1]
            f[node, 2] = mu[0] * W[2]
            f[node, 3] = mu[1] * W[0]
        col[ns:2 * ns] = st.adjoint(f)
        return col, eff
    if kind in ("body_accel", "body_alpha", "body_rate") and len(parts) == 2 \
            and axis is not None:
        e = np.zeros(3)
        e[axis] = 1.0
        bs = pt.bs0
        if kind == "body_accel":
            dacc = np.zeros((sys.N, 4, 3))
            dacc[:, 0] = e
        else:
            dP = skew(e) if kind == "body_alpha" else skew(e) @ bs.Omega + bs.Omega @ skew(e)
            dacc = pt.H @ dP.T
        eff["dacc"] = dacc
        eff["df"] = -pt._M(dacc[None])[0]
        if kind == "body_rate":
            eff["dw"] = e
        if aero is not None and kind != "body_accel":
            # the strips see B's rotation (AeroModel.air_motion): central
            # differences in it (relative error ~1e-9, module docstring)
            h = BODY_STEP * max(1.0, float(np.abs(bs.w).max() if kind == "body_rate"
                                           else np.abs(bs.alpha).max()))
            fm = []
            for sgn in (1.0, -1.0):
                d = sgn * h * e
                b = (BodyState(bs.w + d, bs.alpha, bs.a, bs.f0) if kind == "body_rate"
                     else BodyState(bs.w, bs.alpha + d, bs.a, bs.f0))
                fm.append(pt.strip_loads_body(b))
            eff["df"] = eff["df"] + (fm[0][0] - fm[1][0]) / (2 * h)
            col[2 * ns:] = (fm[0][1] - fm[1][1]) / (2 * h)
        col[ns:2 * ns] = st.adjoint(eff["df"])
        return col, eff
    if aero is not None:
        ss = aero.state_strips
        if kind == "flap" and len(parts) == 2:
            if parts[1] not in aero.flap_names:
                _bad(model, name, "inputs",
                     f"a flap of {', '.join(aero.flap_names) or '(none)'}")
            j = aero.flap_names.index(parts[1])
            group, k = "delta", j
        elif kind in ("gust", "gust_rate") and len(parts) == 2 and axis is not None:
            group, k = kind, axis
        else:
            group = None
        if group is not None:
            d = pt.jac[group][0][None, :, :, k]
            pt._scatter(eff["df"][None], d)
            col[ns:2 * ns] = st.adjoint(eff["df"])
            if group != "gust_rate":
                col[2 * ns:] = pt.jac[group][1][ss][:, :, k].reshape(-1)
            return col, eff
    elif kind in ("flap", "gust", "gust_rate"):
        raise ModelError(model.source, "aero", f"input '{name}' needs a model with 'aero'")
    _bad(model, name, "inputs", _INPUTS)


def _output_row(name, model, sys, pt, A, B, U):
    """(row of C, row of D) of one named output."""
    parts = name.split(":")
    ns, nm = pt.ns, pt.nm
    row = np.zeros(2 * ns + nm)
    drow = np.zeros(len(U))
    kind = parts[0]
    st = pt.st
    if kind == "gauge" and len(parts) == 2:
        from .outputs import gauge_matrix
        gs = [g for g in model.gauges if g.name == parts[1]]
        if not gs:
            _bad(model, name, "outputs", f"a gauge of "
                                         f"{', '.join(g.name for g in model.gauges) or '(none)'}")
        row[:ns] = gauge_matrix(model, gs)[0]
        return row, drow
    if kind == "station" and len(parts) == 3 and parts[2] in _AX:
        if parts[1] not in model.stations:
            _bad(model, name, "outputs", f"a station of {', '.join(model.stations) or '(none)'}")
        node = model.stations[parts[1]].node
        row[:ns] = st.J[node, 0, _AX[parts[2]]].reshape(-1)
        return row, drow
    if kind == "root" and len(parts) == 3 and parts[2] in _ROOT:
        if parts[1] not in model.member_index:
            _bad(model, name, "outputs", f"a member of {', '.join(model.member_index)}")
        e = int(model.member_elements(parts[1])[0])
        j = _ROOT[parts[2]]
        sec = model.sections[e]
        k = np.asarray(sec.stiffness, float)[j]
        row[4 * e:4 * e + 4] = k
        row[ns + 4 * e:ns + 4 * e + 4] = sec.damping * k
        return row, drow
    if kind in ("root_force", "root_moment") and len(parts) == 3 and parts[2] in _AX:
        if parts[1] not in pt.fo.root_members:
            _bad(model, name, "outputs", f"a root member of {', '.join(pt.fo.root_members)}")
        r = pt.fo.root_members.index(parts[1])
        c = _AX[parts[2]] + (3 if kind == "root_moment" else 0)

        def pick(dH, df):
            return pt.wrench(dH, df)[:, r, c]
        x_q = pick(pt.J, pt.df_q)
        x_qd = pick(None, pt.df_qd)
        x_mu = pick(None, pt.df_mu) if nm else np.zeros(0)
        x_a = pick(None, pt.df_qdd)
        u = pick(None, np.stack([ef["df"] for ef in U])) if U else np.zeros(0)
        return _with_accel(row, drow, x_q, x_qd, x_mu, x_a, u, A, B, ns)
    if kind == "imu" and len(parts) == 3 and parts[2] in _IMU:
        names = [x.name for x in model.imus]
        if parts[1] not in names:
            _bad(model, name, "outputs", f"an IMU of {', '.join(names) or '(none)'}")
        k, c = names.index(parts[1]), _IMU[parts[2]]
        x_q = pt.imu(k, pt.J, None, pt.dacc_q, None)[:, c]
        x_qd = pt.imu(k, None, pt.J, pt.dacc_qd, None)[:, c]
        x_a = pt.imu(k, None, None, pt.J, None)[:, c]
        x_mu = np.zeros(nm)
        u = np.zeros(len(U))
        for j, ef in enumerate(U):
            dacc = None if ef["dacc"] is None else ef["dacc"][None]
            dw = None if ef["dw"] is None else ef["dw"][None]
            if dacc is not None or dw is not None:
                u[j] = pt.imu(k, None, None, dacc, dw)[0, c]
        return _with_accel(row, drow, x_q, x_qd, x_mu, x_a, u, A, B, ns)
    _bad(model, name, "outputs", _OUTPUTS)


def _with_accel(row, drow, x_q, x_qd, x_mu, x_a, u, A, B, ns):
    """C and D rows of an output y = x_q d eps + x_qd d eps' + x_mu d mu +
    x_a d eps'' + u . du with d eps'' = A[ns:2ns] x + B[ns:2ns] u."""
    row[:ns] = x_q
    row[ns:2 * ns] = x_qd
    row[2 * ns:] = x_mu
    row += x_a @ A[ns:2 * ns]
    drow[:] = u + x_a @ B[ns:2 * ns]
    return row, drow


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
