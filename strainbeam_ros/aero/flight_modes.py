"""Flight modes of the free flexible aircraft about a wings-level trim
(docs/theory/flight-dynamics.md Secs. 5-6; issue 17).

Linearization (Sec. 5): the free-flight residual of the stepper (Eq. 68
stacked with the body's six Newton-Euler equations, beam/free_step.py, the
strips seeing the body state, beam/step_inputs.py) is differentiated at
the trim by central differences in the strains q, their rates v and the
body velocities beta = [v_B, w_B], by forward differences (exact: the
residual is affine in them) in the accelerations q'' and beta', and
centrally in the attitude perturbation theta (zeta = zeta_0 exp(theta),
a rotation vector in B).  With theta' = dw (wings-level trim: zeta_0
constant) the state y = [dq, dv, dbeta, theta] obeys ``E y' = A y``, a
generalized eigenproblem of size 2 n_s + 9.  Heading and position do not
enter the forces (uniform air density): the yaw angle gives one zero
eigenvalue, position none.

Identification (Sec. 6): each eigenvector's kinetic energy splits into the
rigid part (beta^H M_BB beta) and the elastic part (v^H M_FF v); modes with
a rigid share above one half are flight modes, unless the inflow states
carry more (their amplitudes weighted by the strips' apparent mass pi rho
b^2 width: an aerodynamic lag mode).  Their rigid states as
angles (u/V, w/V, v/V; rates divided by |lambda|; the attitude) say
longitudinal or lateral; oscillatory longitudinal pairs are the phugoid
(the largest speed share u/V) and the short period, the oscillatory
lateral pair the Dutch roll, the real lateral roots the roll (the
fastest) and the spiral (the slowest nonzero), the zero root the heading.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ..beam.body_motion import skew

#: relative central-difference step (of max(1, |x|) per state)
FD_STEP = 1e-6
#: eigenvalues below this [1/s] are the heading's neutral root
ZERO_ROOT = 1e-6

_LON = (0, 2, 4)       # u, w, q in beta
_LAT = (1, 3, 5)       # v, p, r


@dataclass
class FlightModes:
    """Result of :func:`flight_modes`: ``flight_modes`` list of dicts
    {name, eigenvalue [re, im] [1/s], frequency_hz (|lambda| / 2 pi),
    damping_ratio (-re / |lambda|), rigid_share, longitudinal_share};
    ``frequencies_hz`` (the elastic oscillatory modes, ascending, |lambda|
    / 2 pi) with their ``elastic_damping``; ``rigid_body_modes`` the
    rigid-dominated eigenvalues (n, 2) [re, im]; ``eigenvalues`` all
    finite ones; ``A``, ``E`` the linear model (state [dq, dv, dbeta,
    theta, dmu (Peters inflow)]); ``trim`` the TrimResult (or TrimState)."""

    flight_modes: list
    frequencies_hz: np.ndarray
    elastic_damping: np.ndarray
    rigid_body_modes: np.ndarray
    eigenvalues: np.ndarray
    A: np.ndarray = field(repr=False, default=None)
    E: np.ndarray = field(repr=False, default=None)
    trim: object = None

    def to_dict(self, count=None) -> dict:
        n = len(self.frequencies_hz) if count is None else int(count)
        return {"frequencies_hz": self.frequencies_hz[:n].tolist(),
                "elastic_damping_ratio": self.elastic_damping[:n].tolist(),
                "rigid_body_modes": rigid_modes_json(self.rigid_body_modes),
                "flight_modes": [dict(m) for m in self.flight_modes]}


def rigid_modes_json(eigenvalues) -> list:
    """The CLI's ``rigid_body_modes`` (``modes --trim`` and, without air,
    ``modes`` of a free model): one ``{eigenvalue: [re, im] [1/s],
    frequency_hz: |im| / 2 pi [Hz]}`` per root (one of each conjugate
    pair)."""
    return [{"eigenvalue": [float(l.real), float(l.imag)],
             "frequency_hz": float(abs(l.imag) / (2 * np.pi))}
            for l in np.asarray(eigenvalues, complex).ravel()]


def linearize_free(sim, h_scale=FD_STEP):
    """(A, E, info) of the free aircraft at the current state of ``sim``
    (a trimmed :class:`~strainbeam_ros.beam.transient.Transient` of a free
    model, wings level: Sec. 5).  With Peters inflow the unsteady strips'
    states join (their equations r_mu = mu' - mu'_model, Sec. 5).  info:
    n_s, n_mu, M_FF and M_BB blocks for the energy split, and ``rext`` the
    extended residual function of the inputs' columns."""
    from ..beam import free_inflow, free_step
    from ..beam.free_flight import mass_blocks, quat_exp, quat_multiply
    s = sim.state
    fl = s.flight
    q0, v0 = s.q.copy(), s.v.copy()
    a0 = s.qdd.copy()
    b0, bd0, z0 = fl.beta.copy(), fl.betad.copy(), fl.zeta.copy()
    t = s.t
    ns = sim.sys.ns
    inflow = free_inflow.active(sim)
    ss = sim.aero.state_strips if inflow else np.zeros(0, int)
    mu0 = s.mu.copy() if inflow else None
    nmu = mu0[ss].size if inflow else 0

    def R(q=q0, v=v0, a=a0, b=b0, bd=bd0, th=None, mu=None):
        z = z0 if th is None else quat_multiply(z0, quat_exp(th))
        m = mu0 if mu is None else mu
        r = free_step.residual(sim, q, v, a, b, bd, z, t, m)[1]
        if not inflow:
            return r
        return np.concatenate([r, -sim._mud_model[ss].ravel()])

    n = ns + 6 + nmu

    def central(f, x0, k, h):
        e = np.zeros_like(x0)
        e.flat[k] = h
        return (f(x0 + e) - f(x0 - e)) / (2 * h)

    r0 = R()
    K = np.empty((n, ns))
    C = np.empty((n, ns))
    M = np.empty((n, ns))
    for j in range(ns):
        h = h_scale * max(1.0, abs(q0[j]))
        K[:, j] = central(lambda x: R(q=x), q0, j, h)
        hv = h_scale * max(1.0, abs(v0[j]))
        C[:, j] = central(lambda x: R(v=x), v0, j, hv)
        e = np.zeros(ns)
        e[j] = hv
        M[:, j] = (R(a=a0 + e) - r0) / hv
    Bb = np.empty((n, 6))
    Mb = np.empty((n, 6))
    for k in range(6):
        h = h_scale * max(1.0, abs(b0[k]))
        Bb[:, k] = central(lambda x: R(b=x), b0, k, h)
        e = np.zeros(6)
        e[k] = h
        Mb[:, k] = (R(bd=bd0 + e) - r0) / h
    Z = np.empty((n, 3))
    for k in range(3):
        Z[:, k] = central(lambda x: R(th=x), np.zeros(3), k, h_scale)
    G = np.empty((n, nmu))
    if inflow:
        idx = np.array([(i, j) for i in ss for j in range(mu0.shape[1])])
        for c, (i, j) in enumerate(idx):
            h = h_scale * max(1.0, abs(mu0[i, j]))
            e = np.zeros_like(mu0)
            e[i, j] = h
            G[:, c] = (R(mu=mu0 + e) - R(mu=mu0 - e)) / (2 * h)
    # back to the trim state (the residual set gravity and the body state)
    R()
    N = 2 * ns + 9 + nmu
    A = np.zeros((N, N))
    E = np.zeros((N, N))
    iq, iv, ib = slice(0, ns), slice(ns, 2 * ns), slice(2 * ns, 2 * ns + 6)
    it, im = slice(2 * ns + 6, 2 * ns + 9), slice(2 * ns + 9, N)
    E[iq, iq] = np.eye(ns)
    A[iq, iv] = np.eye(ns)
    # rows: Eq. 68 and the body (ns + 6), then the inflow (nmu)
    rows = np.r_[ns:2 * ns + 6, 2 * ns + 9:N]
    E[rows, iv] = M
    E[rows, ib] = Mb
    E[im, im] += np.eye(nmu)
    A[rows, iq] = -K
    A[rows, iv] = -C
    A[rows, ib] = -Bb
    A[rows, it] = -Z
    A[rows, im] = -G
    E[it, it] = np.eye(3)
    A[it, 2 * ns + 3:2 * ns + 6] = np.eye(3)       # theta' = w
    st = sim.sys.kin.evaluate(q0.reshape(-1, 4), order=1)
    M_FB, M_BB = mass_blocks(sim.sys, st, sim.model.body)
    return A, E, dict(ns=ns, n_mu=nmu, rows=rows, M_FF=sim.sys.M_FF(st), M_BB=M_BB,
                      residual=r0, rext=R)


def flight_modes(model, trim_result, count=10) -> FlightModes:
    """Flight and elastic modes of ``model`` (with ``free_flight``) about
    ``trim_result``, a wings-level trim: a
    :func:`~strainbeam_ros.aero.trim.trim` result or a state file read
    back (:func:`~strainbeam_ros.aero.trim.load_state`, a TrimState: the
    same strains, controls, thrust and body state, not trimmed again):
    module docstring.  ``count`` elastic frequencies reported."""
    from ..beam.transient import Transient
    if getattr(model, "free_flight", None) is None:
        raise ValueError("flight modes need a model with a 'free_flight' block")
    if trim_result.bank != 0.0:
        raise ValueError("flight modes about a turn are not supported (wings-level trims)")
    sim = Transient(model)
    trim_result.apply(sim)
    A, E, info = linearize_free(sim)
    # the standard problem E^-1 A: LAPACK's geev balances it (ggev of the
    # pencil does not), which the small rigid roots of a stiff structure
    # need (their absolute error is eps |A|, |A| ~ the axial stiffness)
    try:
        lam, vec = sla.eig(np.linalg.solve(E, A))
    except np.linalg.LinAlgError:           # massless strains: the pencil
        lam, vec = sla.eig(A, E)
    ok = np.isfinite(lam) & (np.abs(lam) < 1e6)
    lam, vec = lam[ok], vec[:, ok]
    ns = info["ns"]
    V = float(np.linalg.norm(trim_result.flight.velocity))
    aero = sim.aero
    ss = aero.state_strips
    w_mu = np.repeat(np.pi * aero.rho * aero.b[ss] ** 2 * aero.width[ss], aero.N)
    modes = []
    rig = []
    el_f, el_z = [], []
    for i, l in enumerate(lam):
        y = vec[:, i]
        dv, db, th = y[ns:2 * ns], y[2 * ns:2 * ns + 6], y[2 * ns + 6:2 * ns + 9]
        Tr = float(np.real(np.conj(db) @ info["M_BB"] @ db))
        Te = float(np.real(np.conj(dv) @ info["M_FF"] @ dv))
        al = abs(l)
        if info["n_mu"]:
            # an inflow (aerodynamic lag) mode: its states' "energy" with the
            # strips' apparent mass pi rho b^2 width exceeds the mechanical one
            dm = np.abs(y[2 * ns + 9:]) ** 2
            if float(w_mu @ dm) > Tr + Te:
                continue
        if al < ZERO_ROOT:
            share, lon = 1.0, 0.0 if np.abs(th[2]) > np.abs(th[1]) else 1.0
        else:
            share = Tr / max(Tr + Te, 1e-300)
            ang = np.abs(np.concatenate([db[:3] / V, db[3:] / al, th]))
            lon_part = ang[[0, 2, 4, 7]].sum()
            lat_part = ang[[1, 3, 5, 6, 8]].sum()
            lon = lon_part / max(lon_part + lat_part, 1e-300)
        if share > 0.5:
            if l.imag < -1e-12:
                continue                     # one of each conjugate pair
            rig.append(l)
            uV = abs(db[0] / V) / max(np.abs(np.concatenate([db[:3] / V, db[3:] / max(al, 1e-12),
                                                             th])).sum(), 1e-300)
            modes.append(dict(eigenvalue=[float(l.real), float(l.imag)],
                              frequency_hz=al / (2 * np.pi),
                              damping_ratio=float(-l.real / al) if al > 0 else 0.0,
                              rigid_share=share, longitudinal_share=float(lon),
                              speed_share=float(uV), oscillatory=bool(l.imag > 1e-9)))
        elif l.imag > 1e-9:
            el_f.append(al / (2 * np.pi))
            el_z.append(-l.real / al)
    if info["n_mu"]:
        _follow(modes, model, trim_result)
    else:
        _name(modes)
    order = np.argsort(el_f)
    return FlightModes(modes, np.asarray(el_f)[order][:count], np.asarray(el_z)[order][:count],
                       np.asarray(rig), lam, A, E, trim_result)


NAMES = ("phugoid", "short_period", "dutch_roll", "roll", "spiral", "heading")


def _follow(modes, model, trim_result):
    """Names with Peters inflow states (Sec. 6): the aerodynamic lag adds
    slow real roots that mix with the rigid motion, so each flight mode is
    followed from the quasi-steady twin (the same model and trim with
    quasi-steady strips): the nearest root (relative distance) of the same
    kind (longitudinal or lateral, oscillatory or real) among the
    rigid-dominated ones."""
    import copy
    import dataclasses
    twin = copy.copy(model)
    twin.aero = dataclasses.replace(model.aero, surfaces=tuple(
        dataclasses.replace(sf, model="quasi_steady") for sf in model.aero.surfaces))
    ref = flight_modes(twin, trim_result).flight_modes
    for m in modes:
        m["name"] = "longitudinal" if m["longitudinal_share"] > 0.5 else "lateral"
    taken = set()
    for r in ref:
        if r["name"] not in NAMES:
            continue
        lr = complex(*r["eigenvalue"])
        lon = r["longitudinal_share"] > 0.5
        best, dist = None, np.inf
        for i, m in enumerate(modes):
            if i in taken or (m["longitudinal_share"] > 0.5) != lon \
                    or m["oscillatory"] != r["oscillatory"]:
                continue
            d = abs(complex(*m["eigenvalue"]) - lr) / max(abs(lr), 1e-3)
            if d < dist:
                best, dist = i, d
        if best is not None:
            taken.add(best)
            modes[best]["name"] = r["name"]
    modes.sort(key=lambda m: m["frequency_hz"])


def _name(modes):
    """Names by the eigenvectors (module docstring)."""
    lon_osc = [m for m in modes if m["longitudinal_share"] > 0.5 and m["oscillatory"]]
    lat = [m for m in modes if m["longitudinal_share"] <= 0.5]
    for m in modes:
        m["name"] = "longitudinal" if m["longitudinal_share"] > 0.5 else "lateral"
    if lon_osc:
        ph = max(lon_osc, key=lambda m: m["speed_share"])
        ph["name"] = "phugoid"
        rest = [m for m in lon_osc if m is not ph]
        if rest:
            min(rest, key=lambda m: -m["frequency_hz"])["name"] = "short_period"
    else:
        # an overdamped short period: the two real longitudinal roots
        pass
    osc = [m for m in lat if m["oscillatory"]]
    if osc:
        max(osc, key=lambda m: m["rigid_share"])["name"] = "dutch_roll"
    real = [m for m in lat if not m["oscillatory"] and m["frequency_hz"] * 2 * np.pi > ZERO_ROOT]
    if real:
        max(real, key=lambda m: abs(m["eigenvalue"][0]))["name"] = "roll"
        if len(real) > 1:
            min(real, key=lambda m: abs(m["eigenvalue"][0]))["name"] = "spiral"
    for m in modes:
        if m["frequency_hz"] * 2 * np.pi <= ZERO_ROOT:
            m["name"] = "heading"
    modes.sort(key=lambda m: m["frequency_hz"])


# ----------------------------------------------------------------------
# the flight-control design model (Sec. 5, with inputs and outputs)

_AX = {"x": 0, "y": 1, "z": 2}
_BODY = {"vx": 0, "vy": 1, "vz": 2, "wx": 3, "wy": 4, "wz": 5}
_ATT = {"roll": 0, "pitch": 1, "yaw": 2}


def free_state_space(model, trim_result, inputs=None, outputs=None, h=FD_STEP):
    """Linear model ``x' = A x + B u``, ``y = C x + D u`` of the free
    aircraft about a wings-level trim (Sec. 5), x = [dq, dq', dbeta,
    theta, dmu, dp] (strains, their rates, B's velocities [m/s, rad/s, B],
    the attitude perturbation [rad, B axes], Peters inflow states [m/s],
    the world position of B's origin [m], ``dp' = R0 (dv - v0 x theta)``:
    three neutral roots).

    inputs (names): ``flap:<name>`` [rad], ``thrust:<name>`` [N],
    ``gust:<x|y|z>`` a uniform gust velocity [m/s, world] (default: every
    flap and thruster and gust:z).  outputs: ``body:<vx|vy|vz|wx|wy|wz>``
    (odometry twist, B), ``attitude:<roll|pitch|yaw>`` (small rotation
    about B's axes), ``gauge:<name>``, ``station:<name>:<x|y|z>`` (node
    displacement relative to B [m]), and the sensors of
    aero/free_outputs.py: ``root_force:<member>:<x|y|z>`` [N],
    ``root_moment:<member>:<x|y|z>`` [N m] (wing on body, B frame, about
    the root point), ``imu:<name>:<fx|fy|fz|wx|wy|wz>`` (the model's
    IMUs, their local frames), ``imu:body:<...>`` (B's origin, B frame:
    the node's imu/body), ``odom:<x|y|z|roll|pitch|yaw|vx|vy|vz|wx|wy|wz>``
    (world position [m], world Z-Y-X Euler angles [rad], B twist) (default:
    body rates and attitude and every gauge).  Returns dict(A, B, C, D,
    inputs, outputs, E, A_pencil, n_position=3).  ValueError for an
    unknown name."""
    from ..beam.free_flight import quat_to_matrix
    from ..beam.outputs import gauge_matrix
    from ..beam.step_inputs import UniformGust
    from ..beam.transient import Transient
    from . import free_outputs
    if trim_result.bank != 0.0:
        raise ValueError("the linear model about a turn is not supported (wings-level trims)")
    sim = Transient(model)
    trim_result.apply(sim)
    A, E, info = linearize_free(sim)
    ns = info["ns"]
    aero, fb = sim.aero, sim.free
    if inputs is None:
        inputs = ([f"flap:{n}" for n in aero.flap_names]
                  + [f"thrust:{n}" for n in fb.thruster_names] + ["gust:z"])
    if outputs is None:
        outputs = ([f"body:{k}" for k in _BODY] + [f"attitude:{k}" for k in _ATT]
                   + [f"gauge:{g.name}" for g in model.gauges])
    R = info["rext"]
    rows = info["rows"]
    setters = [_input_setter(sim, name, UniformGust) for name in inputs]
    Bu = np.zeros((A.shape[0], len(inputs)))
    for j, setter in enumerate(setters):
        rr = []
        for sg in (1.0, -1.0):
            setter(sg * h)
            rr.append(R())
        setter(0.0)
        Bu[rows, j] = -(rr[0] - rr[1]) / (2 * h)
    R()                                      # back to the trim's evaluation
    N = A.shape[0]
    As = np.linalg.solve(E, A)
    Bs = np.linalg.solve(E, Bu)
    sensors = [n for n in outputs if free_outputs.is_sensor(n)]
    Cs, Ds = (free_outputs.sensor_rows(sim, model, sensors, ns, As, Bs, setters, h)
              if sensors else (None, None))
    # the position states (odometry): p' = R v, R = R0 exp(theta)
    fl = sim.state.flight
    R0 = quat_to_matrix(fl.zeta)
    v0 = fl.beta[:3]
    Nx = N + 3
    Ax = np.zeros((Nx, Nx))
    Ax[:N, :N] = As
    Ax[N:, 2 * ns:2 * ns + 3] = R0
    Ax[N:, 2 * ns + 6:2 * ns + 9] = -R0 @ skew(v0)
    Bx = np.zeros((Nx, len(inputs)))
    Bx[:N] = Bs
    Ap = np.zeros((Nx, Nx))
    Ap[:N, :N] = A
    Ap[N:] = Ax[N:]
    Ex = np.eye(Nx)
    Ex[:N, :N] = E
    C = np.zeros((len(outputs), Nx))
    D = np.zeros((len(outputs), len(inputs)))
    Gm = gauge_matrix(model)
    gnames = [g.name for g in model.gauges]
    st = sim.sys.kin.evaluate(sim.state.q.reshape(-1, 4), order=1)
    for i, name in enumerate(outputs):
        kind, _, arg = name.partition(":")
        if kind == "body" and arg in _BODY:
            C[i, 2 * ns + _BODY[arg]] = 1.0
        elif kind == "attitude" and arg in _ATT:
            C[i, 2 * ns + 6 + _ATT[arg]] = 1.0
        elif kind == "gauge" and arg in gnames:
            C[i, :ns] = Gm[gnames.index(arg)]
        elif kind == "station":
            st_name, _, ax = arg.partition(":")
            if st_name not in model.stations or ax not in _AX:
                raise ValueError(f"unknown output {name!r}")
            node = model.stations[st_name].node
            C[i, :ns] = st.J[node, 0, _AX[ax]].reshape(-1)
        elif free_outputs.is_sensor(name):
            k = sensors.index(name)
            C[i, :N], D[i] = Cs[k, :N], Ds[k]
            if kind == "odom" and arg in _AX:
                C[i, N + _AX[arg]] = 1.0
        else:
            raise ValueError(f"unknown output {name!r} (body:<vx..wz>, attitude:<roll|pitch|"
                             f"yaw>, gauge:<name>, station:<name>:<x|y|z>, "
                             f"root_force:<member>:<x|y|z>, root_moment:<member>:<x|y|z>, "
                             f"imu:<name|body>:<fx..wz>, odom:<x|y|z|roll|pitch|yaw|vx..wz>)")
    return dict(A=Ax, B=Bx, C=C, D=D, inputs=list(inputs), outputs=list(outputs), E=Ex,
                A_pencil=Ap, n_position=3)


def _input_setter(sim, name, UniformGust):
    """A callable ``set(d)`` that perturbs the input ``name`` by d from its
    trim value (d = 0 restores it), in effect at once
    (``Transient.apply_inputs_now``); ValueError for an unknown name."""
    aero, fb = sim.aero, sim.free
    kind, _, arg = name.partition(":")
    if kind == "flap" and arg in aero.flap_names:
        k = aero.flap_names.index(arg)
        d0 = aero.delta.copy()

        def set_flap(d):
            dk = d0.copy()
            dk[k] += d
            sim.apply_inputs_now(flaps=dk)
        return set_flap
    if kind == "thrust" and arg in fb.thruster_names:
        t0 = dict(zip(fb.thruster_names, fb.thrust.tolist()))

        def set_thrust(d):
            sim.apply_inputs_now(thrust={**t0, arg: t0[arg] + d})
        return set_thrust
    if kind == "gust" and arg in _AX:
        g0 = sim.gust

        def set_gust(d):
            if d == 0.0:
                sim.apply_inputs_now(gust=g0)
            else:
                e = np.zeros(3)
                e[_AX[arg]] = d
                sim.apply_inputs_now(gust=UniformGust(e))
        return set_gust
    raise ValueError(f"unknown input {name!r} (flap:<name>, thrust:<name>, gust:<x|y|z>)")
