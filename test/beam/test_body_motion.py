"""Prescribed body-frame motion: inertial terms, tangent, root wrench, IMUs.

Each test names its reference; tolerances follow from the discretization
(the strain-based element converges at second order in ds) or are
round-off when the two sides are the same arithmetic in exact terms.
"""

import numpy as np
import pytest

from beams import LumpedMass, Station, cantilever, section, tip_load
from strainbeam_ros.beam.body_motion import BodyMotion, gyroscopic
from strainbeam_ros.beam.loads import LoadSet, PointLoad
from strainbeam_ros.beam.modal import solve_modes
from strainbeam_ros.beam.model import Constraint, Imu, NodeRef
from strainbeam_ros.beam.static import StaticProblem, solve_static
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.beam.transient import Transient

G = np.array([0.7, -1.2, -9.81])


def _offset_model(n=8, gravity=(0, 0, 0), imus=()):
    """Table 1 cantilever with a section cg offset and an offset lumped mass
    with inertia (so every 4x4 mass block entry is exercised)."""
    sec = section(cg=(0.01, -0.02))
    lm = [LumpedMass("wing", 0.5, 0.05, np.array([0.02, 0.03, -0.01]),
                     np.diag([2e-5, 3e-5, 4e-5]))]
    m = cantilever(n=n, sec=sec, lumped=lm, gravity=gravity)
    if imus:
        m.imus = list(imus)
        m.index()
    return m


# ---------------------------------------------------------------------------
# body acceleration == gravity

def test_uniform_body_acceleration_equals_gravity_static():
    """Equivalence principle: a body acceleration a is a gravity -a.  The
    nodal gravity weights N are the row sums of the mass blocks M, so the
    two load vectors agree to round-off (not only to discretization)."""
    loads = tip_load(_offset_model(), force=(0.0, 0.3, 1.0))
    r_g = solve_static(_offset_model(gravity=G), loads, tol=1e-13)
    loads.body_motion = BodyMotion(linear_acceleration=-G)
    r_a = solve_static(_offset_model(), loads, tol=1e-13)
    scale = np.abs(r_g.eps).max()
    assert scale > 1e-3
    assert np.abs(r_a.eps - r_g.eps).max() < 1e-11 * scale
    for k in ("force", "moment"):
        a = r_a.outputs.root_wrench()["wing"][k]
        g = r_g.outputs.root_wrench()["wing"][k]
        assert np.abs(a - g).max() < 1e-11 * np.abs(g).max()


def test_uniform_body_acceleration_equals_gravity_transient():
    """Same in a transient from rest (tight Newton tolerance so both runs
    stop on round-off, not on the 1e-6 default)."""
    a = Transient(_offset_model(gravity=G), LoadSet(), tol=1e-12)
    b = Transient(_offset_model(), LoadSet(body_motion=BodyMotion(linear_acceleration=-G)),
                  tol=1e-12)
    for _ in range(40):
        a.step(2e-3)
        b.step(2e-3)
    scale = np.abs(a.q).max()
    assert scale > 1e-3
    assert np.abs(a.q - b.q).max() < 1e-10 * scale
    ra, rb = a.outputs(), b.outputs()
    assert np.abs(ra.root_moment - rb.root_moment).max() < 1e-9 * np.abs(ra.root_moment).max()


def test_specific_force_replaces_the_model_gravity():
    """An IMU's specific force f = A - g (+9.81 up at rest): with f given
    the model's own gravity is not applied, so a 2.5 g specific force on a
    model with any gravity equals a model of gravity -f at rest."""
    f = np.array([0.5, 0.0, 2.5 * 9.81])
    ref = Transient(_offset_model(gravity=-f), LoadSet(), tol=1e-12)
    sim = Transient(_offset_model(gravity=G), LoadSet(), tol=1e-12)
    sim.set_body_motion((0, 0, 0), (0, 0, 0), f, specific_force=True)
    sim.reset()                       # consistent initial acceleration under it
    for _ in range(20):
        ref.step(2e-3)
        sim.step(2e-3)
    assert np.abs(sim.q - ref.q).max() < 1e-10 * np.abs(ref.q).max()
    st = sim.solve_static(tol=1e-13)
    st_ref = solve_static(_offset_model(gravity=-f), LoadSet(), tol=1e-13)
    assert np.abs(st.eps - st_ref.eps).max() < 1e-10 * np.abs(st_ref.eps).max()


# ---------------------------------------------------------------------------
# spinning cantilever

#: Uniform cantilever rotating about an axis through its root perpendicular
#: to it (hub radius 0), flapwise (out of the rotation plane) frequencies
#: omega sqrt(m L^4 / EI) against lambda = Omega sqrt(m L^4 / EI):
#: the classic table of Wright, Smith, Thresher & Wang (1982, J. Appl.
#: Mech. 49:197; also in Hodges & Rutkowski 1981 and most later papers), as
#: it is commonly reproduced (the paper itself was not available here);
#: the values are checked to all 5 digits by the independent collocation
#: solution below (test_rotating_beam_table_against_collocation).
WRIGHT_FLAP = {1.0: (3.6817, 22.1810), 5.0: (6.4495, 25.4461), 10.0: (11.2023, 33.6404)}


def _chebyshev_flap(lam, N=60, count=2):
    """Independent reference: Chebyshev collocation of the rotating
    Euler-Bernoulli flap equation w_xxxx - (T w_x)_x = omega^2 w on [0, 1]
    (m = EI = L = 1, T = lam^2 (1 - x^2) / 2), clamped at 0 (w = w_x = 0),
    free at 1 (w_xx = w_xxx = 0, T(1) = 0), boundary rows replacing the
    rows next to each end (Trefethen, Spectral Methods in MATLAB, ch. 7)."""
    import scipy.linalg as sla

    k = np.arange(N + 1)
    x = np.cos(np.pi * k / N)
    c = np.r_[2.0, np.ones(N - 1), 2.0] * (-1.0) ** k
    dX = x[:, None] - x[None, :]
    D = np.outer(c, 1 / c) / (dX + np.eye(N + 1))
    D -= np.diag(D.sum(axis=1))
    xi, D = (x + 1) / 2, 2 * D
    D2 = D @ D
    D3, D4 = D2 @ D, D2 @ D2
    A = D4 - (np.diag(-lam ** 2 * xi) @ D + np.diag(lam ** 2 * (1 - xi ** 2) / 2) @ D2)
    B = np.eye(N + 1)
    for row, op in ((N, np.eye(N + 1)[N]), (N - 1, D[N]), (0, D2[0]), (1, D3[0])):
        A[row], B[row] = op, 0.0
    ev = sla.eig(A, B, right=False)
    ev = ev[np.isfinite(ev)].real
    return np.sort(np.sqrt(ev[ev > 0]))[:count]


@pytest.mark.parametrize("lam", sorted(WRIGHT_FLAP))
def test_rotating_beam_table_against_collocation(lam):
    """The quoted table values against the independent collocation
    solution (converged to ~1e-6 at N = 60): they agree to the table's
    5 digits."""
    assert np.allclose(_chebyshev_flap(lam), WRIGHT_FLAP[lam], rtol=3e-5, atol=0)


def _spinning_model(n, EA=1e8):
    # Euler-Bernoulli beam: rotary inertia 1e-8 of m L^2 (its effect on the
    # frequencies is of that order); EA large: the table's beam is inextensible
    sec = section(m=1.0, EA=EA, GJ=1.0, EIy=1.0, EIz=1.0, inertia=(2e-8, 1e-8, 1e-8))
    return cantilever(n=n, sec=sec)


def _flap(model, lam):
    res = solve_modes(model, LoadSet(body_motion=BodyMotion((0.0, 0.0, lam))), count=8)
    out = res.node_shapes
    flap = np.abs(out[:, :, 2]).max(axis=1) > np.abs(out[:, :, :2]).max(axis=(1, 2))
    return res.omega[flap][:2]


@pytest.mark.parametrize("lam", sorted(WRIGHT_FLAP))
def test_spinning_cantilever_flap_frequencies(lam):
    """Flap frequencies (centrifugal stiffening) vs Wright et al. (1982).
    The element converges at second order, so the Richardson extrapolation
    (4 w_40 - w_20)/3 must hit the 5-digit table within its rounding plus
    a small remainder (1e-4 relative); the raw n = 40 values within 1e-3."""
    ref = np.array(WRIGHT_FLAP[lam])
    w20 = _flap(_spinning_model(20), lam)
    w40 = _flap(_spinning_model(40), lam)
    assert np.all(np.abs(w40 / ref - 1) < [5e-4, 2e-3])
    e20, e40 = np.abs(w20 / ref - 1), np.abs(w40 / ref - 1)
    assert np.all(e20 / e40 > 3.0)                     # second order
    rich = (4 * w40 - w20) / 3
    assert np.all(np.abs(rich / ref - 1) < 1e-4)


def test_spinning_cantilever_lag_modes_soften_and_couple_gyroscopically():
    """In-plane (lead-lag) frequencies of the same beam: the rigid-rotation
    shift omega_lag^2 = omega_flap^2 - Omega^2 holds for an inextensible
    beam (the in-plane centrifugal softening; e.g. Hodges & Dowell 1974).
    The gyroscopic matrix 2 J^T (M x Omega) J is skew-symmetric."""
    lam = 5.0
    model = _spinning_model(40)
    res = solve_modes(model, LoadSet(body_motion=BodyMotion((0.0, 0.0, lam))), count=8)
    shapes = res.node_shapes
    lag = np.abs(shapes[:, :, 1]).max(axis=1) > np.abs(shapes[:, :, 2]).max(axis=1)
    w_lag = res.omega[lag][0]
    w_flap = _flap(model, lam)[0]
    assert abs(w_lag - np.sqrt(w_flap ** 2 - lam ** 2)) < 2e-3 * w_lag
    sys = BeamSystem(model)
    st = sys.kin.evaluate(res.static.eps, order=2)
    bs = BodyMotion((0.0, 0.0, lam)).state(0.0, sys.g)
    Gm = gyroscopic(sys, st, bs)
    assert np.abs(Gm + Gm.T).max() < 1e-12 * np.abs(Gm).max()


def test_spinning_cantilever_tip_extension():
    """Radial beam spinning at Omega: EA u'' = -m Omega^2 (x + u), u(0) = 0,
    u'(L) = 0, so u(L) = tan(kL)/k - L and the root tension EA u'(0) =
    EA (1/cos(kL) - 1), k^2 = m Omega^2 / EA (closed form).  kL = 0.5: a
    9 % extension.  Error falls at second order."""
    EA, Om, L = 1.0e4, 50.0, 1.0
    k = np.sqrt(Om ** 2 / EA)
    u_ref = np.tan(k * L) / k - L
    N_ref = EA * (1 / np.cos(k * L) - 1)
    errs = []
    for n in (10, 20, 40):
        res = solve_static(_spinning_model(n, EA=EA),
                           LoadSet(body_motion=BodyMotion((0.0, 0.0, Om))), tol=1e-12)
        errs.append(abs(res.H[-1, 0, 0] - L - u_ref) / u_ref)
        F = res.outputs.root_wrench()["wing"]["force"]
    assert errs[-1] < 3e-5
    assert errs[0] / errs[1] > 3.5 and errs[1] / errs[2] > 3.5
    # root tension: the wing pulls the body outward (+x) by EA u'(0)
    assert abs(F[0] / N_ref - 1) < 1e-4 and np.abs(F[1:]).max() < 1e-9 * N_ref


# ---------------------------------------------------------------------------
# spin-up manoeuvre (Kane, Ryan & Banerjee 1987)

KANE = dict(L=10.0, EI=14000.0, m=1.2, EA=2.8e7, Ts=15.0, Os=6.0)


def _kane_omega(t):
    L, Ts, Os = KANE["L"], KANE["Ts"], KANE["Os"]
    t = np.asarray(t, float)
    om = np.where(t < Ts, Os / Ts * (t - Ts / (2 * np.pi) * np.sin(2 * np.pi * t / Ts)), Os)
    omd = np.where(t < Ts, Os / Ts * (1 - np.cos(2 * np.pi * t / Ts)), 0.0)
    return om, omd


def _kane_ritz(t_eval, n_poly=8, n_modes=4):
    """Independent solution: Rayleigh-Ritz (polynomials x^2 .. x^9, reduced
    to the lowest n_modes non-rotating modes) of the first-order
    stiffened chordwise equation of a beam on a hub of radius 0 in the
    rotating frame (Kane, Ryan & Banerjee 1987, their linearized model with
    the geometric stiffness of the centrifugal tension T):
    m (v_tt - Omega^2 v + Omega_t x) + EI v_xxxx - (T v_x)_x = 0,
    T = m Omega^2 (L^2 - x^2) / 2, integrated with scipy's DOP853."""
    import math

    import scipy.linalg as sla
    from scipy.integrate import solve_ivp

    L, EI, m = KANE["L"], KANE["EI"], KANE["m"]
    Ts, Os = KANE["Ts"], KANE["Os"]
    xg, wg = np.polynomial.legendre.leggauss(40)
    x, w = 0.5 * L * (xg + 1), 0.5 * L * wg
    k = np.arange(n_poly) + 2
    phi = (x[:, None] / L) ** k
    d1 = k * (x[:, None] / L) ** (k - 1) / L
    d2 = k * (k - 1) * (x[:, None] / L) ** (k - 2) / L ** 2
    M = (phi * (w * m)[:, None]).T @ phi
    K = (d2 * (w * EI)[:, None]).T @ d2
    Kg = (d1 * (w * m * (L ** 2 - x ** 2) / 2)[:, None]).T @ d1
    F = (phi * (w * m * x)[:, None]).sum(axis=0)
    lam2, V = sla.eigh(K, M)                     # mass-normalized modes
    V = V[:, :n_modes]
    Kr, Kgr, Fr = np.diag(lam2[:n_modes]), V.T @ Kg @ V - np.eye(n_modes), V.T @ F
    tip = V.sum(axis=0)                          # phi_k(L) = 1

    def rhs(t, y):
        if t < Ts:
            om = Os / Ts * (t - Ts / (2 * math.pi) * math.sin(2 * math.pi * t / Ts))
            omd = Os / Ts * (1 - math.cos(2 * math.pi * t / Ts))
        else:
            om, omd = Os, 0.0
        q = y[:n_modes]
        return np.concatenate([y[n_modes:], -(Kr + (om * om) * Kgr) @ q - omd * Fr])

    sol = solve_ivp(rhs, (0.0, t_eval[-1]), np.zeros(2 * n_modes), t_eval=t_eval,
                    method="DOP853", rtol=1e-9, atol=1e-12)
    return tip @ sol.y[:n_modes]


def test_kane_spin_up_against_rayleigh_ritz():
    """Spin-up of Kane, Ryan & Banerjee (1987, J. Guid. Control Dyn. 10:139):
    L = 10 m, EI = 14000 N m^2, rho A = 1.2 kg/m, EA = 2.8e7 N, Omega(t) =
    (6/15) [t - 15/(2 pi) sin(2 pi t / 15)] rad/s for t < 15 s, then 6
    rad/s, as a body-motion table (angular velocity and its exact rate).
    The chordwise tip deflection in the rotating frame against the
    independent Rayleigh-Ritz solution above (its peak, -0.574 m near
    t = 6.75 s, does not move by 1e-4 m between 3 and 5 modes).  The
    strain-based solution is geometrically exact and extensible, so it
    differs from the linearized model at second order in v/L (~0.1 %
    measured at 32 elements); with 8 and 16 elements the discretization
    error dominates and falls (0.7 % -> 0.23 % of the peak)."""
    L, EI, m, EA = KANE["L"], KANE["EI"], KANE["m"], KANE["EA"]
    sec = section(m=m, EA=EA, GJ=1e4, EIy=EI, EIz=EI, inertia=(2e-6, 1e-6, 1e-6))
    tab = np.arange(0.0, 20.0 + 1e-9, 0.005)
    om, omd = _kane_omega(tab)
    z = np.zeros_like(tab)
    bm = BodyMotion(np.c_[z, z, om], np.c_[z, z, omd], t=tab)
    errs = []
    for n, T_end in ((8, 10.0), (16, 20.0)):
        sim = Transient(cantilever(n=n, L=L, sec=sec), LoadSet(body_motion=bm),
                        rho_inf=1.0, tol=1e-8)
        ts, tip = [0.0], [0.0]
        while sim.t < T_end - 1e-9:
            sim.step(0.02)
            ts.append(sim.t)
            tip.append(sim.H[-1, 0, 1])
        ts, tip = np.array(ts), np.array(tip)
        ref = _kane_ritz(ts)
        errs.append(np.abs(tip - ref).max() / np.abs(ref).max())
    assert errs[1] < 4e-3 and errs[0] > 2 * errs[1]
    k = int(np.argmin(tip))
    assert abs(tip[k] - ref.min()) < 4e-3 * abs(ref.min()) and abs(ts[k] - 6.75) < 0.1
    # after the spin-up (constant 6 rad/s) the beam swings about v = 0
    assert np.abs(tip[ts > 15.0]).max() < 0.05 * np.abs(ref).max()


# ---------------------------------------------------------------------------
# root wrench

def test_root_wrench_statics_of_tip_loads():
    """Free-body statics of a massless-load case (closed form): a dead tip
    force F and moment C on a large deflection give F and (p_tip - p0) x F
    + C at the root, to round-off (with a steady spin on top, the
    centrifugal loads are part of the equilibrium and checked by the
    virtual-work test below)."""
    model = cantilever(n=10)
    F, C = np.array([5.0, 100.0, 60.0]), np.array([1.0, -2.0, 0.5])
    res = solve_static(model, tip_load(model, force=F, moment=C), tol=1e-12)
    w = res.outputs.root_wrench()["wing"]
    p = res.H[model.stations["tip"].node, 0]
    assert np.linalg.norm(p - [1, 0, 0]) > 0.1           # large deflection
    assert np.allclose(w["force"], F, rtol=0, atol=1e-11)
    assert np.allclose(w["moment"], np.cross(p, F) + C, rtol=0, atol=1e-11)


def test_root_wrench_propped_cantilever_shares_the_load_with_the_pin():
    """Propped cantilever (clamped root, absolute pin at the tip) under its
    weight w L: the root carries 5/8 w L and the moment w L^2 / 8, the pin
    3/8 w L (Euler-Bernoulli closed form, e.g. Roark Table 8.1 case 1c);
    small deflection (1e-5 L), so the linear result holds to O(ds^2) plus
    (deflection / L); the pinned tip adds a second-order membrane force."""
    g = np.array([0.0, 0.0, -9.81])
    pin = Constraint("prop", "pin", NodeRef("wing", 1.0))
    model = cantilever(n=20, gravity=g, constraints=[pin],
                       sec=section(EIy=5e5, EIz=1.25e7))
    res = solve_static(model, LoadSet(), tol=1e-12)
    wL = 0.1 * 1.0 * 9.81
    w = res.outputs.root_wrench()["wing"]
    assert abs(w["force"][2] / (-5 / 8 * wL) - 1) < 1e-3
    # weight on the +x side: the wing turns the body about +y
    assert abs(w["moment"][1] / (wL * 1.0 / 8) - 1) < 2e-3
    assert np.abs(w["force"][:2]).max() < 1e-6 * wL
    # the pin's reaction closes the balance exactly
    pin_force = res.reactions[0]["force"]
    assert np.allclose(w["force"] - pin_force, [0, 0, -wL], atol=1e-12)


def test_root_wrench_is_the_virtual_work_of_a_rigid_clamp_motion():
    """Definition check by finite differences, independent of the cross
    products in outputs.py: move the clamp rigidly (translation du,
    rotation dphi about the root point) at frozen strains and take the work
    of all loads conjugate to H (applied dead and follower loads, gravity,
    the d'Alembert loads of a steady body motion with alpha != 0, an offset
    lumped mass, a section cg offset).  dW/du = F and dW/dphi = M."""
    from scipy.spatial.transform import Rotation

    from strainbeam_ros.beam.body_motion import body_accel

    model = _offset_model(n=6, gravity=G)
    loads = tip_load(model, force=(0.1, 0.3, 0.8), moment=(0.02, -0.01, 0.03), follower=True)
    loads.point.append(PointLoad(model.stations["mid"].node, np.array([0.0, -0.2, 0.1]),
                                 np.array([0.01, 0.0, 0.0])))
    loads.body_motion = BodyMotion((0.3, -0.2, 1.5), (0.5, 0.4, -0.3), (1.0, -0.5, 2.0))
    res = solve_static(model, loads, tol=1e-12)
    sys = BeamSystem(model)
    prob = StaticProblem(sys, loads)
    st = sys.kin.evaluate(res.eps, order=1)
    f, _ = sys.node_load_matrix(st, loads, 0.0)
    f = f - sys.mass_times(body_accel(prob.body, st.H))

    def work(du, dphi):
        R = Rotation.from_rotvec(dphi).as_matrix()
        H = st.H.copy()
        H[:, 0] = H[:, 0] @ R.T + du                 # root at the origin
        H[:, 1:] = H[:, 1:] @ R.T
        return float(np.sum(f * H))

    h = 1e-6
    F_fd = np.array([(work(h * e, 0 * e) - work(-h * e, 0 * e)) / (2 * h) for e in np.eye(3)])
    M_fd = np.array([(work(0 * e, h * e) - work(0 * e, -h * e)) / (2 * h) for e in np.eye(3)])
    w = res.outputs.root_wrench()["wing"]
    scale = np.abs(M_fd).max()
    assert np.abs(w["force"] - F_fd).max() < 1e-7 * np.abs(F_fd).max()
    assert np.abs(w["moment"] - M_fd).max() < 1e-7 * scale


def test_root_wrench_in_a_transient_is_the_rate_of_change_of_momentum():
    """Newton's second law for the whole wing (inertial body frame, fixed
    root point): the wrench the wing exerts on the body is the applied and
    gravity resultant minus the rate of change of the momenta, F = F_a -
    dP/dt, M = M_a - dL/dt, with P and L (about the root) summed from the
    nodal velocities through the mass blocks (the momenta of the discrete
    kinetic energy) and differentiated by central differences over +-2 ms.
    A soft beam with damping and a smooth load ramp from static
    equilibrium keeps the motion smooth, so the difference quotient's error
    is ~1e-3 of the acceleration (measured); rho_inf = 1 makes the
    integrator's velocity the trapezoidal integral of the true
    acceleration.  The applied resultant (F_a, M_a) uses the static wrench
    already checked against virtual work above."""
    from strainbeam_ros.beam.loads import Signal
    from strainbeam_ros.beam.outputs import FlightOutputs

    sec = section(m=1.0, EA=1e3, GJ=1.0, EIy=1.0, EIz=2.0, inertia=(2e-3, 1e-3, 1e-3),
                  cg=(0.01, -0.02), damping=1e-3)
    lm = [LumpedMass("wing", 0.5, 0.3, np.array([0.02, 0.03, -0.01]),
                     np.diag([2e-3, 3e-3, 4e-3]))]
    model = cantilever(n=6, sec=sec, lumped=lm, gravity=G)
    loads = tip_load(model, force=(0.0, 0.5, 2.0), moment=(0.05, 0.0, 0.0),
                     signal=Signal("ramp", t0=0.0, t1=0.5))
    sim = Transient(model, loads, rho_inf=1.0, tol=1e-11)
    sim.solve_static()
    sys = sim.sys
    fo = FlightOutputs(sys)
    h = 5e-4

    def momenta():
        st = sys.kin.evaluate(sim.q.reshape(-1, 4), order=1)
        p = sys.mass_times(st.forward(sim.v))            # (N, 4, 3) M H'
        P = p[:, 0].sum(axis=0)
        Lm = (np.cross(st.H[:, 0], p[:, 0]) + np.cross(st.H[:, 1:], p[:, 1:]).sum(axis=1)).sum(0)
        return P, Lm

    for _ in range(100):
        sim.step(2e-3)
    hist = []
    for k in range(3):
        hist.append(momenta())
        if k == 1:
            out = sim.outputs()
            st = sys.kin.evaluate(sim.q.reshape(-1, 4), order=1)
            f, _ = sys.node_load_matrix(st, loads, sim.t)
            Fa, Ma = fo.wrench(st.H, f)
        for _ in range(4):
            sim.step(h)
    dP = (hist[2][0] - hist[0][0]) / (8 * h)
    dL = (hist[2][1] - hist[0][1]) / (8 * h)
    assert np.abs(dP).max() > 0.03 * np.abs(Fa).max()       # really dynamic
    assert np.abs(dL).max() > 0.03 * np.abs(Ma).max()
    assert np.abs(out.root_force[0] - (Fa[0] - dP)).max() < 5e-3 * np.abs(dP).max()
    assert np.abs(out.root_moment[0] - (Ma[0] - dL)).max() < 5e-3 * np.abs(dL).max()


# ---------------------------------------------------------------------------
# virtual IMUs

def _stiff_model(imus):
    sec = section(m=0.5, EA=1e10, GJ=1e7, EIy=1e8, EIz=1e8, inertia=(2e-4, 1e-4, 1e-4))
    m = cantilever(n=6, sec=sec, gravity=G)
    m.imus = list(imus)
    return m.index()


def _rigid_reading(p, w, alpha, a, v_rel=0.0):
    """Rigid-body kinematics of a point fixed in B at p: specific force
    a + alpha x p + w x (w x p) - g, angular velocity w (classical)."""
    return a + np.cross(alpha, p) + np.cross(w, np.cross(w, p)) - G, w


def test_imus_on_a_stiff_wing_read_rigid_body_kinematics_static():
    """Steady body motion (w, alpha, a) of a very stiff wing (tip deflection
    ~1e-8 m): the IMUs at the tip and at mid span read the rigid-body
    specific force and rate of their point, to the relative size of the
    elastic deflection (1e-6)."""
    imus = [Imu("tip", "wing", 1.0), Imu("mid", "wing", 0.5)]
    model = _stiff_model(imus)
    w, al, a = np.array([0.3, -0.4, 1.2]), np.array([0.5, 0.2, -0.7]), np.array([1.0, 2.0, 3.0])
    res = solve_static(model, LoadSet(body_motion=BodyMotion(w, al, a)), tol=1e-12)
    out = res.outputs.imu_dict()
    for name, s in (("tip", 1.0), ("mid", 0.5)):
        f_ref, w_ref = _rigid_reading(np.array([s, 0, 0]), w, al, a)
        assert np.abs(out[name]["specific_force"] - f_ref).max() < 1e-6 * np.abs(f_ref).max()
        assert np.abs(out[name]["angular_velocity"] - w_ref).max() < 1e-6 * np.abs(w_ref).max()


def test_imus_on_a_stiff_wing_read_rigid_body_kinematics_transient():
    """A time-varying body motion (table: roll rate ramp, a pull-up
    acceleration) on the same stiff wing, from rest: after the start the
    IMUs read the rigid-body values of their point at every sample.  The
    wing's first mode (~1e4 rad/s) is damped out by the integrator
    (rho_inf = 0) within a few steps; the quasi-static elastic response
    is ~1e-8 m.  Tolerance 1e-4 of the reading: the table's alpha steps
    excite the stiff wing slightly at every kink."""
    imus = [Imu("tip", "wing", 1.0)]
    model = _stiff_model(imus)
    t = np.array([0.0, 0.1, 0.2, 0.3])
    wt = np.array([[0, 0, 0], [0.5, 0.0, 0.2], [1.0, 0.3, 0.2], [1.0, 0.3, 0.2]])
    at = np.array([[0, 0, 0], [0, 0, 10.0], [0, 0, 15.0], [0, 0, 5.0]])
    bm = BodyMotion(wt, None, at, t=t)
    sim = Transient(model, LoadSet(body_motion=bm), rho_inf=0.0, tol=1e-10)
    checked = 0
    while sim.t < 0.34:
        sim.step(2e-3)
        k = int(round(sim.t / 2e-3))
        if k % 10 == 5:         # away from the table's kinks
            w, al, a = bm.values(sim.t)
            f_ref, w_ref = _rigid_reading(np.array([1.0, 0, 0]), w, al, a)
            out = sim.outputs()
            assert np.abs(out.imu_specific_force[0] - f_ref).max() < 1e-4 * np.abs(f_ref).max()
            assert np.abs(out.imu_angular_velocity[0] - w_ref).max() < 1e-4 * np.abs(w_ref).max()
            checked += 1
    assert checked >= 15


def test_body_motion_table_values():
    """Piecewise-linear table held outside its range; the default angular
    acceleration is the exact slope of the angular velocity."""
    bm = BodyMotion([[0, 0, 0], [0, 0, 1.0], [0, 0, 1.0]], t=[0.0, 0.5, 1.0],
                    linear_acceleration=[[0, 0, 0], [2, 0, 0], [4, 0, 0]])
    w, al, a = bm.values(0.25)
    assert np.allclose(w, [0, 0, 0.5]) and np.allclose(al, [0, 0, 2.0]) and np.allclose(a, [1, 0, 0])
    w, al, a = bm.values(0.75)
    assert np.allclose(al, 0) and np.allclose(a, [3, 0, 0])
    w, al, a = bm.values(5.0)
    assert np.allclose(w, [0, 0, 1]) and np.allclose(al, 0) and np.allclose(a, [4, 0, 0])
    w, al, a = bm.values(-1.0)
    assert np.allclose(w, 0) and np.allclose(al, 0)
    with pytest.raises(ValueError):
        BodyMotion([[0, 0, 0], [0, 0, 1]], t=[0.0, 0.0])


# ---------------------------------------------------------------------------
# tangent

def _fd_columns(fun, x, h):
    cols = []
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = h
        cols.append((fun(x + e) - fun(x - e)) / (2 * h))
    return np.array(cols).T


def test_body_motion_tangent_against_finite_differences():
    """The new tangent terms against central differences of the residual
    (error O(h^2) ~ 1e-10 relative at h = 1e-5): the static tangent with
    centrifugal, Euler (alpha != 0) and translational terms, dead and
    follower loads, gravity, offset lumped mass, at a strongly deformed
    state; and in the transient at eps' = 0, eps'' = 0 the strain
    derivative (stiffness) and the rate derivative (gyroscopic matrix) of
    the residual, which there are exactly K + K_b and C + G."""
    model = _offset_model(n=4, gravity=G)
    loads = tip_load(model, force=(0.0, 1.0, 2.0), moment=(0.1, 0, 0), follower=True)
    loads.body_motion = BodyMotion((0.3, -0.5, 2.0), (1.0, 2.0, -3.0), (1.0, 2.0, 3.0))
    sys = BeamSystem(model)
    prob = StaticProblem(sys, loads)
    rng = np.random.default_rng(1)
    eps = sys.eps0 + 0.3 * rng.standard_normal(sys.ns)
    lam0 = np.zeros(0)
    _, T, _, _ = prob.residual(eps, lam0)
    Tfd = _fd_columns(lambda e: prob.residual(e, lam0, tangent=False)[0], eps, 1e-5)
    assert np.abs(T - Tfd).max() < 1e-8 * np.abs(T).max()
    # transient: d r / d q at rest (body stiffness) and d r / d q' (gyroscopic)
    sim = Transient(model, loads)
    z = np.zeros(sys.ns)
    Kq = _fd_columns(lambda q: sim.residual(q, z, z, 0.0)[0], eps, 1e-5)
    Kv = _fd_columns(lambda v: sim.residual(eps, v, z, 0.0)[0], z, 1e-2)   # linear in v at 0
    from strainbeam_ros.beam.body_motion import body_tangent
    st = sys.kin.evaluate(eps.reshape(-1, 4), order=2)
    bs = prob.body
    _, dR, _ = sys.external_force(st, loads, 0.0, tangent=True)
    K_an = sys.K - dR + body_tangent(sys, st, bs)
    assert np.abs(Kq - K_an).max() < 1e-8 * np.abs(K_an).max()
    G_an = gyroscopic(sys, st, bs)
    # the residual is affine in v at v = 0 apart from the quadratic J' v term,
    # which central differences cancel: what is left is round-off / h
    assert np.abs(Kv - G_an).max() < 1e-6 * np.abs(G_an).max()


def test_modes_without_body_motion_unchanged():
    """A zero body motion takes exactly today's path (same numbers)."""
    model = _offset_model(n=6, gravity=G)
    a = solve_modes(model, LoadSet(), count=5)
    b = solve_modes(model, LoadSet(body_motion=BodyMotion()), count=5)
    assert np.array_equal(a.omega, b.omega)
