"""Flight modes of the free aircraft (strainbeam_ros/aero/flight_modes.py,
docs/theory/flight-dynamics.md Secs. 5-6) against an independent rigid
aircraft written here.

Reference (independent of the solver's code): the six rigid-body
Newton-Euler equations about B's origin (Etkin & Reid 1996 Ch. 4, body
axes: m (v' + w x v + w' x c + w x (w x c)) = F, I_O w' + w x I_O w + m c x
(v' + w x v) = M), the attitude as a small rotation vector (theta' = w
about a wings-level trim), gravity rotated into B, the thrust, and the
strip theory of docs/theory/aerodynamics.md Secs. 2 and 4 (quasi-steady:
lift, drag, moment with the pitch-rate and apparent-mass terms) on strips
lumped with the documented nodal weights (ds/4, ds/2, ds/4 per element).
Mass properties of straight uniform members in closed form (line mass
plus section inertia).  Trim by fsolve, linearization by central
differences of the implicit equations F(x, x') = 0, eigenvalues of the
9-state pencil.

Comparison: the solver's stiff aircraft (every stiffness x 1e3: wing tip
deflection ~2 mm) against the rigid reference, eigenvalue by eigenvalue
(phugoid, short period, Dutch roll, roll, spiral), within 0.2 % of
|lambda| (measured: below 0.09 %); the flexibility left moves them by
O(1/stiffness), so the x 1e2 aircraft is checked to be ten times farther
(5-20): the agreement is convergence to the rigid aircraft, not luck.
"""

import math
import pathlib

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import fsolve

from strainbeam_ros.aero.flight_modes import flight_modes
from strainbeam_ros.aero.trim import trim
from strainbeam_ros.formats.model_file import load_model

from test_trim import quasi, stiff

CONFIG = pathlib.Path(__file__).resolve().parents[2] / "config"


def skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def rot(th):
    """Rotation matrix of the rotation vector th (Rodrigues)."""
    a = np.linalg.norm(th)
    if a < 1e-300:
        return np.eye(3) + skew(th)
    K = skew(th / a)
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K


class RigidAircraft:
    """The rigid aircraft of a model file's numbers (module docstring)."""

    def __init__(self, model):
        self.rho = model.aero.air_density
        strips = []
        m = 0.0
        S1 = np.zeros(3)
        IO = np.zeros((3, 3))
        for mem in model.members:
            W = np.asarray(mem.root_axes, float)
            p0 = np.asarray(mem.root_position, float)
            sec = mem.sections[0]
            L = float(np.sum(mem.element_lengths))
            mu = sec.mass_per_length
            ex = W[0]
            # closed-form line mass and section inertia
            m += mu * L
            S1 += mu * (L * p0 + 0.5 * L * L * ex)
            RR = L * np.outer(p0, p0) + 0.5 * L * L * (np.outer(p0, ex) + np.outer(ex, p0)) \
                + L ** 3 / 3 * np.outer(ex, ex)
            IO += mu * (np.trace(RR) * np.eye(3) - RR) + L * W.T @ np.asarray(sec.inertia) @ W
        self.members = {mem.name: mem for mem in model.members}
        for s in model.aero.surfaces:
            mem = self.members[s.member]
            W = np.asarray(mem.root_axes, float)
            sg = 1.0 if W[2, 2] >= 0 else -1.0
            c = mem.sections[0].chord
            a = 2 * mem.sections[0].reference_axis - 1
            ds = np.asarray(mem.element_lengths, float)
            # nodes: ends and middle of every element, weights ds/4, ds/2, ds/4
            s_nodes = np.concatenate([[0.0], np.repeat(np.cumsum(ds), 2)])
            s_nodes[1::2] = np.cumsum(ds) - 0.5 * ds
            w = np.zeros(len(s_nodes))
            for e, d in enumerate(ds):
                w[2 * e] += d / 4
                w[2 * e + 1] += d / 2
                w[2 * e + 2] += d / 4
            fl = s.flaps[0] if s.flaps else None
            for sn, wn in zip(s_nodes, w):
                inside = fl is not None and fl.s_range[0] - 1e-9 <= sn <= fl.s_range[1] + 1e-9
                strips.append(dict(r=np.asarray(mem.root_position, float) + sn * W[0],
                                   ax=sg * W[0], ay=W[1], az=sg * W[2], w=wn, b=c / 2, a=a,
                                   cla=s.lift_slope, a0=-s.cl0 / s.lift_slope, cd0=s.cd0,
                                   cm0=s.cm0,
                                   flap=(fl.name, fl.sign * fl.cl_delta, fl.sign * fl.cm_delta)
                                   if inside else None))
        body = model.body
        c_b = np.asarray(body.cg, float)
        m += body.mass
        S1 += body.mass * c_b
        IO += np.asarray(body.inertia) + body.mass * (c_b @ c_b * np.eye(3) - np.outer(c_b, c_b))
        self.m, self.S1, self.IO = m, S1, IO
        self.strips = strips
        self.thrusters = body.thrusters
        self.g_w = np.asarray(model.gravity, float)

    def loads(self, v, w, vd, wd, delta):
        """Air force and moment about B's origin (3,), (3,) [N, N m, B]."""
        F = np.zeros(3)
        M = np.zeros(3)
        rho = self.rho
        for s in self.strips:
            r, ax, ay, az, b, a = s["r"], s["ax"], s["ay"], s["az"], s["b"], s["a"]
            vr = -(v + np.cross(w, r))
            UT, UP = -vr @ ay, vr @ az
            V = math.hypot(UT, UP)
            al = math.atan2(UP, UT)
            om, omd = w @ ax, wd @ ax
            ap = vd + np.cross(w, v) + np.cross(wd, r) + np.cross(w, np.cross(w, r))
            wdm = -(ap @ az) + UT * om - a * b * omd
            q = 0.5 * rho * V * V
            cld = cmd = 0.0
            if s["flap"] is not None:
                d = delta.get(s["flap"][0], 0.0)
                cld, cmd = s["flap"][1] * d, s["flap"][2] * d
            c = 2 * b
            Gam = V * (al - s["a0"]) + b * (0.5 - a) * om
            L = rho * b * s["cla"] * V * Gam + q * c * cld
            D = q * c * s["cd0"]
            Nnc = math.pi * rho * b * b * wdm
            Mm = (q * c * c * (s["cm0"] + cmd) + b * (0.5 + a) * (L * math.cos(al)
                                                                 + D * math.sin(al))
                  + a * b * Nnc - math.pi * rho * b ** 3 * (0.5 * UT * om + 0.125 * b * omd))
            fy = s["w"] * (math.sin(al) * L - math.cos(al) * D)
            fz = s["w"] * (math.cos(al) * L + math.sin(al) * D + Nnc)
            f = fy * ay + fz * az
            F += f
            M += np.cross(r, f) + s["w"] * Mm * ax
        return F, M

    def residual(self, x, xd, R0, delta, thrust):
        """Newton-Euler (6) and attitude kinematics (3) of x = [v, w, theta]."""
        v, w, th = x[:3], x[3:6], x[6:]
        vd, wd, thd = xd[:3], xd[3:6], xd[6:]
        g_B = (R0 @ rot(th)).T @ self.g_w
        Fa, Ma = self.loads(v, w, vd, wd, delta)
        m, S1, IO = self.m, self.S1, self.IO
        T = np.zeros(3)
        MT = np.zeros(3)
        for t in self.thrusters:
            f = thrust.get(t.name, 0.0) * np.asarray(t.direction)
            T += f
            MT += np.cross(t.position, f)
        a0 = vd + np.cross(w, v)
        rF = m * a0 + np.cross(wd, S1) + np.cross(w, np.cross(w, S1)) - Fa - m * g_B - T
        rM = IO @ wd + np.cross(w, IO @ w) + np.cross(S1, a0) - Ma - np.cross(S1, g_B) - MT
        return np.concatenate([rF, rM, thd - w])

    def trim_and_modes(self, V):
        """Level trim (alpha, elevator, thrust) and the 9 eigenvalues."""
        def x_of(alpha):
            return np.array([V * math.cos(alpha), 0, -V * math.sin(alpha), 0, 0, 0, 0, 0, 0])

        def R0_of(alpha):
            return rot(np.array([0.0, -alpha, 0.0]))        # nose up by alpha (FLU)

        def bal(p):
            al, de, T = p
            r = self.residual(x_of(al), np.zeros(9), R0_of(al), {"elevator": de}, {"prop": T})
            return [r[0], r[2], r[4]]

        al, de, T = fsolve(bal, [0.02, 0.1, 5.0], xtol=1e-13)
        x0, R0 = x_of(al), R0_of(al)
        d, th = {"elevator": de}, {"prop": T}
        A = np.zeros((9, 9))
        E = np.zeros((9, 9))
        h = 1e-6
        for k in range(9):
            e = np.zeros(9)
            e[k] = h
            A[:, k] = -(self.residual(x0 + e, np.zeros(9), R0, d, th)
                        - self.residual(x0 - e, np.zeros(9), R0, d, th)) / (2 * h)
            E[:, k] = (self.residual(x0, e, R0, d, th)
                       - self.residual(x0, -e, R0, d, th)) / (2 * h)
        return (al, de, T), sla.eig(A, E)[0]


def _by_name(fm):
    return {m["name"]: complex(*m["eigenvalue"]) for m in fm.flight_modes}


def _match(ref, lam):
    """The reference eigenvalue closest to lam."""
    return ref[np.argmin(np.abs(ref - lam))]


def test_stiff_aircraft_flight_modes_match_the_rigid_aircraft():
    ref_cache = {}
    errs = {}
    for factor in (1e2, 1e3):
        m = stiff(None, factor, whole_elevator=False)
        r = trim(m, 25.0, controls=["elevator"])
        if not ref_cache:
            ref_cache["trim"], ref_cache["eig"] = RigidAircraft(m).trim_and_modes(25.0)
        fm = flight_modes(m, r)
        named = _by_name(fm)
        for name in ("phugoid", "short_period", "dutch_roll", "roll", "spiral"):
            assert name in named, (name, fm.flight_modes)
        errs[factor] = {n: abs(named[n] - _match(ref_cache["eig"], named[n])) / abs(named[n])
                        for n in ("phugoid", "short_period", "dutch_roll", "roll", "spiral")}
    al, de, T = ref_cache["trim"]
    # the same trim (at x 1e3 the flexibility left moves alpha by 6e-4 and the small
    # elevator by 1.4 % of themselves; test_trim.py checks the 1/stiffness convergence)
    assert r.alpha == pytest.approx(al, rel=2e-3)
    assert r.controls["elevator"] == pytest.approx(de, rel=3e-2)
    for n in errs[1e3]:
        assert errs[1e3][n] < 2e-3, (n, errs)
        # convergence to the rigid aircraft as 1/stiffness
        assert 5.0 < errs[1e2][n] / errs[1e3][n] < 20.0, (n, errs)
    # the heading is neutral (uniform air: no force depends on it)
    assert abs(named["heading"]) < 1e-8
    # the reference's own spiral is unstable here, as the solver's
    assert named["spiral"].real > 0


def test_phugoid_destabilizes_as_the_wing_gets_more_flexible():
    """Patil, Hodges & Cesnik (2001), J. Aircraft 38(1), 88-94 (Sec. on
    flight dynamics of the HALE aircraft) and Tantaroudas et al. (2026):
    as the wing gets more flexible and its trimmed shape bends up, the
    phugoid's damping falls until the mode is unstable.  The HALE aircraft
    with every stiffness x 10, x 1 and x 0.6 (trimmed tip rise 0.14, 2.0,
    4.5 m): the phugoid damping ratio falls monotonically, from a stable
    mode (x 10) to an unstable one (x 0.6); its frequency stays near
    0.2 rad/s (a slow mode in all three, named by its eigenvector)."""
    zeta, tips = [], []
    for factor in (10.0, 1.0, 0.6):
        m = stiff(None, factor, whole_elevator=False)
        r = trim(m, 25.0, controls=["elevator"])
        tips.append(r.H[m.stations["right_tip"].node, 0][2])
        fm = flight_modes(m, r)
        ph = [x for x in fm.flight_modes if x["name"] == "phugoid"]
        assert len(ph) == 1, fm.flight_modes
        zeta.append(ph[0]["damping_ratio"])
        assert 0.15 < ph[0]["eigenvalue"][1] < 0.3
    assert tips[0] < tips[1] < tips[2]
    assert zeta[0] > zeta[1] > zeta[2]
    assert zeta[0] > 0.05 and zeta[2] < 0.0


def test_linear_free_model_predicts_the_nonlinear_elevator_response():
    """The flight-control design model (aero/flight_modes.py
    free_state_space: inputs flap/thrust/gust, outputs body rates,
    attitude, gauges, stations) against the nonlinear free-flight
    transient: a 2 mrad elevator step from the trim of the flexible HALE
    aircraft, 1 s at dt = 2.5 ms.  The linear response (exact, by the
    matrix exponential) and the transient agree within 1 % of the largest
    response of each output (measured: below 0.45 %; the second-order time error
    and the O(delta) nonlinearity); the lateral outputs stay zero (to
    round-off: the bounds below say how much)."""
    from scipy.linalg import expm
    from strainbeam_ros.aero.flight_modes import free_state_space
    from strainbeam_ros.beam.transient import Transient
    m = quasi(load_model(CONFIG / "hale_aircraft_free.yaml"))
    r = trim(m, 25.0, controls=["elevator"])
    outs = ["body:vx", "body:vz", "body:wy", "attitude:pitch", "gauge:right_root_upper",
            "station:right_tip:z", "body:wx"]
    ss = free_state_space(m, r, inputs=["flap:elevator", "thrust:prop", "gust:z"],
                          outputs=outs)
    A, B, C = ss["A"], ss["B"][:, :1], ss["C"]
    n = A.shape[0]
    du = 2e-3
    sim = Transient(m)
    r.apply(sim)
    z0 = sim.flight.quaternion.copy()
    y0 = np.array(_outputs(m, sim, z0))
    sim.set_inputs(flaps={"elevator": r.controls["elevator"] + du})
    dt, T = 0.0025, 1.0
    lin, non = [], []
    Z = np.zeros((n + 1, n + 1))
    Z[:n, :n] = A
    Z[:n, n:] = B * du
    for k in range(1, int(T / dt) + 1):
        sim.step(dt)
        if k % 40 == 0:
            x = expm(Z * k * dt)[:n, n]
            lin.append(C @ x)
            non.append(np.array(_outputs(m, sim, z0)) - y0)
    lin, non = np.array(lin), np.array(non)
    peak = np.abs(lin).max(axis=0)
    assert np.all(peak[:6] > 0)
    np.testing.assert_array_less(np.abs(lin - non)[:, :6].max(axis=0), 0.01 * peak[:6])
    # the lateral rate stays zero: in the transient to round-off (measured
    # 8e-16 rad/s); in the linear model to round-off of a symmetric trim
    # amplified by expm of a matrix with |A|_1 ~ 2e11 (its a-priori error
    # bound, eps |A T| ~ 4e-5 of the response, says nothing here; measured
    # 0.3-2.5e-12 rad/s, i.e. 1e-9-5e-9 of the pitch rate, moving with the
    # trim's last-bit asymmetry): bounded at 1e-7 of the pitch-rate response,
    # five orders below any real coupling (1 % would be 1e-2)
    assert np.abs(non[:, 6]).max() < 1e-12
    assert np.abs(lin[:, 6]).max() < 1e-7 * peak[2]


def _outputs(m, sim, z0):
    """The outputs of the test above from the nonlinear state (z0 the trim
    attitude)."""
    from strainbeam_ros.beam.free_flight import quat_multiply
    from strainbeam_ros.beam.outputs import gauge_matrix
    f = sim.flight
    # attitude perturbation: zeta = zeta0 exp(theta), small: theta = 2 vec(zeta0^* zeta)
    zc = np.array([z0[0], -z0[1], -z0[2], -z0[3]])
    th = 2.0 * quat_multiply(zc, f.quaternion)[1:]
    g = gauge_matrix(m)[0] @ sim.eps.ravel()
    tip = sim.H[m.stations["right_tip"].node, 0, 2]
    return [f.velocity[0], f.velocity[2], f.angular_velocity[1], th[1], g, tip,
            f.angular_velocity[0]]


def test_flight_modes_with_peters_inflow_tend_to_quasi_steady_at_low_frequency():
    """With Peters inflow (8 states per strip) the linear model carries the
    inflow states (docs/theory/flight-dynamics.md Sec. 5): the slow flight
    modes, at reduced frequencies k = omega b / V of 0.0001-0.02, see the
    lift deficiency C(k) -> 1 (Theodorsen; the finite-state C_N of
    docs/theory/aerodynamics.md Sec. 3), so phugoid and spiral agree with
    the quasi-steady strips' within 1 % of |lambda| and the Dutch roll
    within 5 %; every flight mode is found and named (followed from the
    quasi-steady twin)."""
    import dataclasses
    m = quasi(load_model(CONFIG / "hale_aircraft_free.yaml"))
    r = trim(m, 25.0, controls=["elevator"])
    qs = _by_name(flight_modes(m, r))
    m.aero = dataclasses.replace(m.aero, surfaces=tuple(
        dataclasses.replace(s, model="unsteady") for s in m.aero.surfaces))
    un = _by_name(flight_modes(m, r))
    for n in ("phugoid", "short_period", "dutch_roll", "roll", "spiral", "heading"):
        assert n in un, un
    for n, tol in (("phugoid", 0.01), ("spiral", 0.01), ("dutch_roll", 0.05)):
        assert abs(un[n] - qs[n]) < tol * abs(qs[n]), (n, un[n], qs[n])
    # the faster short period feels the lag (k ~ 0.1): a different root
    assert abs(un["short_period"] - qs["short_period"]) > 0.05 * abs(qs["short_period"])
