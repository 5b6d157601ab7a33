"""Output rows of the free aircraft's flight-control design model
(aero/flight_modes.py ``free_state_space``; docs/theory/flight-dynamics.md
Sec. 5): the sensors the node publishes, linearized about the trim.

Every reading is a function of the stepper's free-flight state and its
rates, ``y(q, q', q'', beta, beta', theta, mu, u)``, evaluated exactly as
the stepper's read-outs are (the residual evaluation of beam/free_step.py,
then beam/outputs.py ``FlightOutputs`` on its node loads: the root wrench
contains the d'Alembert loads, the IMUs the node accelerations).  Its
derivatives are central differences (step ``FD_STEP`` relative to
max(1, |x|)); the accelerations are eliminated with the linear model
itself, ``[q'', beta'] = A_s[acc] x + B_s[acc] u``, so

    C = y_x + y_acc A_s[acc],        D = y_u + y_acc B_s[acc]

(a flap or gust has a direct feedthrough into the root wrench and the
IMUs through the air loads and the accelerations they cause; a thrust
through the accelerations).

Names (B the body frame; the IMU rows in the IMU node's local frame):

* ``root_force:<member>:<x|y|z>`` [N], ``root_moment:<member>:<x|y|z>``
  [N m]: the wrench of the root member on the body, B frame, moment about
  the member's root point (beam/outputs.py, as the prescribed
  ``linearize`` names them);
* ``imu:<name>:<fx|fy|fz|wx|wy|wz>``: the model's virtual IMUs, specific
  force [m/s^2] and angular velocity [rad/s];
* ``imu:body:<fx|...|wz>``: B's origin (what the node publishes on
  ``imu/body``): specific force ``v' + w x v - g_B`` and ``w``, B frame
  (an IMU of the model named ``body`` would be ambiguous: refused);
* ``odom:<x|y|z>`` the world position of B's origin [m] (the position
  states appended to the model), ``odom:<roll|pitch|yaw>`` the Z-Y-X Euler
  angles of B in the world frame [rad] (``attitude:`` is the small
  rotation about B's axes instead), ``odom:<vx|vy|vz|wx|wy|wz>`` the
  odometry twist, B frame (= ``body:<...>``).
"""

from __future__ import annotations

import numpy as np

from ..beam.quaternion import euler_from_matrix

_IMU = {"fx": 0, "fy": 1, "fz": 2, "wx": 3, "wy": 4, "wz": 5}
_AX = {"x": 0, "y": 1, "z": 2}
_EULER = {"roll": 0, "pitch": 1, "yaw": 2}
_TWIST = {"vx": 0, "vy": 1, "vz": 2, "wx": 3, "wy": 4, "wz": 5}


def is_sensor(name) -> bool:
    """True for the names this module linearizes (module docstring)."""
    return name.split(":")[0] in ("root_force", "root_moment", "imu", "odom")


def parse(model, sim, name):
    """(kind, index) of a sensor output name; ValueError naming it when
    unknown.  kinds: 'wrench' (root member r, component 0..5), 'imu' (k,
    c), 'body_imu' (c), 'pos' (axis), 'euler' (angle), 'twist' (state)."""
    parts = name.split(":")
    kind = parts[0]
    fo = _flight_outputs(sim)
    if kind in ("root_force", "root_moment") and len(parts) == 3 and parts[2] in _AX:
        if parts[1] not in fo.root_members:
            raise ValueError(f"unknown output {name!r} (root members: "
                             f"{', '.join(fo.root_members)})")
        return "wrench", (fo.root_members.index(parts[1]),
                          _AX[parts[2]] + (3 if kind == "root_moment" else 0))
    if kind == "imu" and len(parts) == 3 and parts[2] in _IMU:
        names = [u.name for u in model.imus]
        if parts[1] == "body":
            if "body" in names:
                raise ValueError(f"output {name!r} is ambiguous: the model has an IMU "
                                 f"named 'body' (rename it)")
            return "body_imu", _IMU[parts[2]]
        if parts[1] not in names:
            raise ValueError(f"unknown output {name!r} (IMUs: body, "
                             f"{', '.join(names) or '(none of the model)'})")
        return "imu", (names.index(parts[1]), _IMU[parts[2]])
    if kind == "odom" and len(parts) == 2:
        a = parts[1]
        if a in _AX:
            return "pos", _AX[a]
        if a in _EULER:
            return "euler", _EULER[a]
        if a in _TWIST:
            return "twist", _TWIST[a]
    raise ValueError(f"unknown output {name!r} (root_force:<member>:<x|y|z>, "
                     f"root_moment:<member>:<x|y|z>, imu:<name|body>:<fx|fy|fz|wx|wy|wz>, "
                     f"odom:<x|y|z|roll|pitch|yaw|vx|vy|vz|wx|wy|wz>)")


def _flight_outputs(sim):
    if getattr(sim, "_outputs", None) is None:
        from ..beam.outputs import FlightOutputs
        sim._outputs = FlightOutputs(sim.sys)
    return sim._outputs


def readings(sim, st, zeta):
    """All sensor readings of the last residual evaluation (at ``st``,
    attitude ``zeta``) as one vector: the root wrenches (n_roots * 6), the
    IMUs (n_imus * 6), B's IMU (6), the Euler angles (3)."""
    from ..beam.outputs import constraint_loads
    from ..beam.free_flight import quat_to_matrix
    bufs = sim._last_bufs
    Hd, acc, f, inert = bufs[7], bufs[10], bufs[11], bufs[12]
    f_total = f - inert
    if sim.cons.m:
        f_total = f_total + constraint_loads(sim.cons, st, sim.lam)
    body = sim._ff_body
    # (f_total already holds - inert and the constraint loads: none left to subtract)
    r = _flight_outputs(sim)._readings(st.H, Hd, acc, f_total, np.zeros_like(f_total),
                                       sim.sys.g, body.w)
    return np.concatenate([np.ravel(np.c_[r.root_force, r.root_moment]),
                           np.ravel(np.c_[r.imu_specific_force, r.imu_angular_velocity]),
                           body.f0, body.w, euler_from_matrix(quat_to_matrix(zeta))])


def sensor_rows(sim, model, names, ns, As, Bs, inputs, h):
    """(C, D) rows (len(names), n_x) and (len(names), n_u) of the sensor
    outputs ``names`` at the trim state of ``sim`` (module docstring).
    ``As``, ``Bs`` the standard-form linear model (state [dq, dq', dbeta,
    theta, dmu], without the position states); ``inputs`` a list of
    callables ``set(d)`` that perturb one input by d (d = 0 restores it);
    ``h`` the relative step.  Position rows (``odom:<x|y|z>``) are left
    zero here (flight_modes.py fills them on the position states)."""
    from ..beam import free_inflow, free_step
    from ..beam.free_flight import quat_exp, quat_multiply
    s = sim.state
    fl = s.flight
    q0, v0, a0 = s.q.copy(), s.v.copy(), s.qdd.copy()
    b0, bd0, z0 = fl.beta.copy(), fl.betad.copy(), fl.zeta.copy()
    t = s.t
    inflow = free_inflow.active(sim)
    ss = sim.aero.state_strips if inflow else np.zeros(0, int)
    mu0 = s.mu.copy() if s.mu is not None else None
    parsed = [parse(model, sim, n) for n in names]
    n_r = len(_flight_outputs(sim).root_members)
    n_i = len(model.imus)

    def Y(q=q0, v=v0, a=a0, b=b0, bd=bd0, th=None, mu=None):
        z = z0 if th is None else quat_multiply(z0, quat_exp(th))
        st = free_step.residual(sim, q, v, a, b, bd, z, t, mu0 if mu is None else mu)[0]
        return readings(sim, st, z)

    def central(fun, x0, k, hk):
        e = np.zeros_like(x0)
        e.flat[k] = hk
        return (fun(x0 + e) - fun(x0 - e)) / (2.0 * hk)

    n_y = Y().size
    N = As.shape[0]
    Yx = np.zeros((n_y, N))
    Ya = np.zeros((n_y, ns + 6))              # d y / d[q'', beta']
    for j in range(ns):
        hq = h * max(1.0, abs(q0[j]))
        Yx[:, j] = central(lambda x: Y(q=x), q0, j, hq)
        hv = h * max(1.0, abs(v0[j]))
        Yx[:, ns + j] = central(lambda x: Y(v=x), v0, j, hv)
        Ya[:, j] = central(lambda x: Y(a=x), a0, j, hv)
    for k in range(6):
        hb = h * max(1.0, abs(b0[k]))
        Yx[:, 2 * ns + k] = central(lambda x: Y(b=x), b0, k, hb)
        Ya[:, ns + k] = central(lambda x: Y(bd=x), bd0, k, hb)
    for k in range(3):
        Yx[:, 2 * ns + 6 + k] = central(lambda x: Y(th=x), np.zeros(3), k, h)
    if inflow:
        c = 2 * ns + 9
        for i in ss:
            for j in range(mu0.shape[1]):
                hm = h * max(1.0, abs(mu0[i, j]))
                e = np.zeros_like(mu0)
                e[i, j] = hm
                Yx[:, c] = (Y(mu=mu0 + e) - Y(mu=mu0 - e)) / (2.0 * hm)
                c += 1
    Yu = np.zeros((n_y, len(inputs)))
    for j, setter in enumerate(inputs):
        rr = []
        for sg in (1.0, -1.0):
            setter(sg * h)
            rr.append(Y())
        setter(0.0)
        Yu[:, j] = (rr[0] - rr[1]) / (2.0 * h)
    Y()                                      # back to the trim's evaluation
    acc = np.r_[ns:2 * ns, 2 * ns:2 * ns + 6]
    Cf = Yx + Ya @ As[acc]
    Df = Yu + Ya @ Bs[acc]
    C = np.zeros((len(names), N))
    D = np.zeros((len(names), len(inputs)))
    for i, (kind, idx) in enumerate(parsed):
        if kind == "wrench":
            k = 6 * idx[0] + idx[1]
        elif kind == "imu":
            k = 6 * n_r + 6 * idx[0] + idx[1]
        elif kind == "body_imu":
            k = 6 * (n_r + n_i) + idx
        elif kind == "euler":
            k = 6 * (n_r + n_i) + 6 + idx
        elif kind == "twist":
            C[i, 2 * ns + idx] = 1.0
            continue
        else:                                # position: on the appended states
            continue
        C[i], D[i] = Cf[k], Df[k]
    return C, D
