"""Strip-theory aerodynamics (aero/strips.py) against closed forms and
classical unsteady thin-airfoil theory.

References (none of them written here):
* Theodorsen, NACA Rep. 496 (1935): C(k) = H1(k) / (H1(k) + i H0(k))
  (Hankel functions of the second kind, scipy.special.hankel2), and the
  lift and moment of a plunging/pitching thin airfoil (as in Bisplinghoff,
  Ashley & Halfman 1955, Eqs. 5-308/309; Hodges & Pierce 2011, Eq. 5.316).
* Wagner's function from C(k) by the Fourier integral
  phi(s) = 1 + (2/pi) int_0^inf G(k)/k cos(ks) dk (Bisplinghoff, Ashley &
  Halfman, Eq. 5-335), and R.T. Jones' approximation (NACA Rep. 681).
* Peters, Karunamoorthy & Cao, J. Aircraft 32(2), 1995: finite-state inflow.
* Steady strip theory on a rigid wing: L' = q c cl_alpha (alpha - alpha_0),
  D' = q c cd0, M' = q c^2 cm0 + (quarter-chord arm) L' about the axis.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm
from scipy.special import hankel2

from beams import member, section
from strainbeam_ros.aero.strips import (AeroModel, AeroSpec, Flap, Surface,
                                      peters_lift_deficiency, peters_matrices)
from strainbeam_ros.beam.model import Model, Station
from strainbeam_ros.beam.static import StaticProblem, solve_static
from strainbeam_ros.beam.system import BeamSystem


def theodorsen(k):
    k = np.asarray(k, float)
    h1, h0 = hankel2(1, k), hankel2(0, k)
    return h1 / (h1 + 1j * h0)


def pitched_axes(theta):
    """Right wing (span along -y), w_y forward, turned nose up by theta about w_x."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[0.0, -1.0, 0.0], [c, 0.0, s], [-s, 0.0, c]])


def wing(n=8, L=4.0, theta=0.05, stiff=1.0, chord=0.5, ref=0.4, V=20.0, rho=1.2, **surf):
    sec = section(m=0.75, EA=1e9 * stiff, GJ=1e4 * stiff, EIy=2e4 * stiff, EIz=4e6 * stiff,
                  inertia=(0.1, 5e-4, 0.0995))
    sec = dataclasses.replace(sec, chord=chord, reference_axis=ref)
    m = Model([member("wing", n, L, sec, axes=pitched_axes(theta))],
              stations={"tip": Station("tip", "wing", L)})
    m.aero = AeroSpec(rho, (-V, 0.0, 0.0), (Surface("wing", **surf),))
    return m.index()


# ---------------------------------------------------------------- inflow

def test_peters_coefficients_and_limits():
    """Peters et al. (1995) b_n, c_n for N = 4 (their Table / the closed
    form), and the limits C_N(0) = 1 exactly, C_N(k -> inf) = 1 - b.A^-1 c / 2
    which tends to Theodorsen's C(inf) = 1/2 as N grows."""
    A, b, c, g, h_inf = peters_matrices(4)
    assert b.tolist() == [12.0, -30.0, 20.0, -1.0]
    np.testing.assert_allclose(c, [2, 1, 2 / 3, 1 / 2])
    for N in (4, 6, 8):
        assert abs(peters_lift_deficiency(0.0, N)[0] - 1.0) < 1e-14
        _, _, _, _, h = peters_matrices(N)
        assert abs(peters_lift_deficiency(1e7, N)[0] - (1 - h)) < 1e-6
    hs = [peters_matrices(N)[4] for N in (4, 6, 8)]
    assert abs(0.5 - hs[2]) < abs(0.5 - hs[1]) < abs(0.5 - hs[0]) < 0.015
    # -(V/b) A^-1 is stable (every eigenvalue in the left half plane)
    for N in (2, 4, 6, 8, 10):
        assert np.linalg.eigvals(-np.linalg.inv(peters_matrices(N)[0])).real.max() < 0


@pytest.mark.parametrize("N,tol", [(4, 0.036), (6, 0.017), (8, 0.0105)])
def test_finite_state_lift_deficiency_matches_theodorsen(N, tol):
    """max |C_N(k) - C(k)| over 0 < k <= 2 (2000 points): the finite-state
    truncation error of Peters et al. (their Fig. 2 shows errors of a few
    per cent at N = 4 falling with N); tolerances a little above the
    computed maxima 3.45e-2, 1.58e-2, 9.7e-3, and the error must fall with N."""
    k = np.linspace(1e-3, 2.0, 2000)
    err = np.abs(peters_lift_deficiency(k, N) - theodorsen(k))
    assert err.max() < tol
    # at high k the truncation is much better than at low k
    assert err[k > 1.0].max() < 0.5 * err.max()


def test_wagner_step_response():
    """A step in the 3/4-chord upwash on one strip from the steady state
    (lambda = 0): the circulatory lift ratio 1 - lambda_0/w34 against
    Wagner's function computed here from the exact C(k) (Fourier integral),
    within 0.005 (the N = 8 truncation error, cf. the C(k) test); the
    exact values are checked against R.T. Jones' approximation (his fit is
    good to about 0.01)."""
    m = wing(n=1, V=10.0, chord=2.0, ref=0.5)
    aero = AeroModel(m)
    b = aero.b[0]
    V = aero.speed
    # inflow equations of the strip from the model: mu' = -(V/b) A^-1 (mu + g w34)
    Amu = -(V / b) * aero.Ainv
    s_eval = np.array([0.0, 1.0, 2.0, 4.0, 10.0, 20.0])
    # after the step: lambda jumps to g w34 (A lambda' = c w34'), mu = lambda - g w34 = 0
    w34 = 1.0
    rhs = -(V / b) * aero.Ainv @ aero.g * w34
    phi_model = []
    for s in s_eval:
        t = s * b / V
        # mu(t) = int_0^t expm(Amu (t - tau)) rhs dtau, via the augmented exponential
        Z = np.zeros((aero.N + 1, aero.N + 1))
        Z[:aero.N, :aero.N] = Amu * t
        Z[:aero.N, aero.N] = rhs * t
        mu = expm(Z)[:aero.N, aero.N]
        # lambda_0 from the strip's own load function (steady loads at V, w34)
        lam0 = 0.5 * aero.bv @ mu + aero.h_inf * w34
        phi_model.append(1.0 - lam0 / w34)

    def G_over_k(k):
        return theodorsen(k).imag / k

    phi_exact = []
    for s in s_eval:
        if s == 0:
            phi_exact.append(0.5)
            continue
        # int_0^inf G(k)/k cos(ks) dk: [0, 1] plain (log singularity), tail by QAWF
        a1 = quad(lambda k: G_over_k(k) * np.cos(k * s), 0, 1, limit=400)[0]
        a2 = quad(G_over_k, 1, np.inf, weight="cos", wvar=s, limlst=200)[0]
        phi_exact.append(1.0 + 2.0 / np.pi * (a1 + a2))
    phi_exact = np.array(phi_exact)
    jones = 1 - 0.165 * np.exp(-0.0455 * s_eval) - 0.335 * np.exp(-0.3 * s_eval)
    assert np.abs(jones - phi_exact).max() < 0.01
    np.testing.assert_allclose(phi_model, phi_exact, atol=5e-3)


# ---------------------------------------------------- steady, rigid wing

def test_steady_rigid_wing_lift_drag_and_root_moment():
    """Very stiff wing at incidence theta: total lift q c L cl_a (theta -
    alpha_0) normal to the wind, drag q c L cd0 along it, root bending
    moment (lift times L/2) and torsion moment L [q c^2 cm0 + b (1/2 + a)
    (L' cos + D' sin)] in closed form; trapezoidal lumping is exact for a
    uniform load, so the tolerance is the stiff wing's residual deformation
    (relative 1e-5)."""
    L, c, V, rho, th = 4.0, 0.5, 20.0, 1.2, 0.05
    cla, cl0, cm0, cd0, ref = 5.8, 0.3, -0.05, 0.01, 0.4
    m = wing(n=8, L=L, theta=th, stiff=1e6, chord=c, ref=ref, V=V, rho=rho,
             lift_slope=cla, cl0=cl0, cm0=cm0, cd0=cd0)
    res = solve_static(m)
    sys = BeamSystem(m)
    st = sys.kin.evaluate(res.eps, order=1)
    fs, d = sys.aero.distribution(st)
    q = 0.5 * rho * V ** 2
    Lp = q * c * (cla * th + cl0)
    Dp = q * c * cd0
    a = 2 * ref - 1
    Mp = q * c * c * cm0 + 0.5 * c * (0.5 + a) * (Lp * math.cos(th) + Dp * math.sin(th))
    F = fs[:, 0].sum(axis=0)
    np.testing.assert_allclose(F, [-Dp * L, 0.0, Lp * L], rtol=1e-5, atol=1e-5 * Lp * L)
    r = st.H[sys.aero.nodes, 0]
    Mroot = np.cross(r, fs[:, 0]).sum(axis=0) + (
        (fs[:, 2] * st.H[sys.aero.nodes, 3]).sum(axis=1)[:, None] * st.H[sys.aero.nodes, 1]
    ).sum(axis=0)
    # r x F with r = (0, -s, 0): M_x = -Lp L^2/2, M_z = -Dp L^2/2 ; torsion about -y
    np.testing.assert_allclose(Mroot, [-Lp * L * L / 2, -Mp * L, -Dp * L * L / 2],
                               rtol=1e-5, atol=1e-5 * Lp * L * L)
    np.testing.assert_allclose(d["alpha"], th, atol=1e-6)


def test_static_tangent_with_air_loads_is_exact():
    """The static tangent of a flexible wing with air loads (K - dR/d eps,
    analytic node derivatives chained with J_he and the load Hessian)
    against central differences of the residual (relative 1e-7: the
    O(h^2) truncation plus round-off of the differences)."""
    m = wing(theta=0.1)
    sys = BeamSystem(m)
    prob = StaticProblem(sys)
    res = solve_static(m, system=sys)
    assert res.H[-1, 0, 2] > 0.05            # the air loads bend it up
    eps = res.eps.ravel() + 1e-3 * np.random.default_rng(0).standard_normal(sys.ns)
    _, T, _, _ = prob.residual(eps, np.zeros(0))
    h = 1e-6
    Tn = np.empty_like(T)
    for j in range(sys.ns):
        e = np.zeros(sys.ns)
        e[j] = h
        Tn[:, j] = (prob.residual(eps + e, np.zeros(0), tangent=False)[0]
                    - prob.residual(eps - e, np.zeros(0), tangent=False)[0]) / (2 * h)
    assert np.abs(T - Tn).max() < 1e-7 * np.abs(T).max()


def test_linear_blocks_match_central_differences():
    """K_A, C_A, M_A, G_mu and the inflow rows of AeroModel.linear_blocks
    about a deformed state at rest against central differences of the
    generalized air load R_A = J^T f(H, J eps', J eps'', mu) and of
    mu' (relative 1e-6)."""
    m = wing(theta=0.1, n=4)
    sys = BeamSystem(m)
    aero = sys.aero
    res = solve_static(m, system=sys)
    eps0 = res.eps.ravel()
    st0 = sys.kin.evaluate(eps0.reshape(-1, 4), order=2)
    mu0 = aero.steady_states(st0.H[aero.nodes]) + 0.01
    blk = aero.linear_blocks(st0, mu0)

    def RA(eps, epsd=None, epsdd=None, mu=mu0):
        st = sys.kin.evaluate(eps.reshape(-1, 4), order=1)
        Hd = st.forward(np.zeros(sys.ns) if epsd is None else epsd)[aero.nodes]
        Hdd = st.forward(np.zeros(sys.ns) if epsdd is None else epsdd)[aero.nodes]
        f, mud = aero.strip_loads(st.H[aero.nodes], Hd, Hdd, mu)
        return st.adjoint(aero.full_loads(f, sys.N)), mud.ravel()

    h = 1e-6
    ns = sys.ns
    K = np.empty((ns, ns))
    C = np.empty((ns, ns))
    Mm = np.empty((ns, ns))
    We = np.empty((aero.n * aero.N, ns))
    Wd = np.empty((aero.n * aero.N, ns))
    for j in range(ns):
        e = np.zeros(ns)
        e[j] = h
        (rp, mp), (rm, mm) = RA(eps0 + e), RA(eps0 - e)
        K[:, j], We[:, j] = (rp - rm) / (2 * h), (mp - mm) / (2 * h)
        (rp, mp), (rm, mm) = RA(eps0, e), RA(eps0, -e)
        C[:, j], Wd[:, j] = (rp - rm) / (2 * h), (mp - mm) / (2 * h)
        Mm[:, j] = -(RA(eps0, None, e)[0] - RA(eps0, None, -e)[0]) / (2 * h)
    G = np.empty((ns, aero.n * aero.N))
    for j in range(aero.n * aero.N):
        dm = np.zeros(aero.n * aero.N)
        dm[j] = 1e-4
        G[:, j] = (RA(eps0, mu=mu0 + dm.reshape(mu0.shape))[0]
                   - RA(eps0, mu=mu0 - dm.reshape(mu0.shape))[0]) / 2e-4
    for got, ref in ((blk["K_A"], K), (blk["C_A"], C), (blk["M_A"], Mm), (blk["G_mu"], G),
                     (blk["W_eps"], We), (blk["W_epsd"], Wd)):
        assert np.abs(got - ref).max() <= 1e-6 * np.abs(ref).max()
    # apparent mass is symmetric (docs/theory/aerodynamics.md Sec. 5)
    assert np.abs(blk["M_A"] - blk["M_A"].T).max() < 1e-10 * np.abs(blk["M_A"]).max()


# ---------------------------------------------------- typical section

class TypicalSection:
    """Plunge h (down) and pitch theta (nose up) of one strip of the beam's
    own AeroModel, b = 1, at reference axis a: the 2-DOF harness that
    drives the beam's section-load and inflow code (docs/validation.md)."""

    def __init__(self, a, U, rho=1.0, N=8, model="unsteady"):
        m = wing(n=1, chord=2.0, ref=(a + 1) / 2, V=U, rho=rho, theta=0.0,
                 inflow_states=N, model=model)
        self.aero = AeroModel(m)
        self.k = 1                                      # the mid strip

    def Q(self, x):
        """Generalized forces [Q_h, Q_theta] per unit span and mu' of the
        strip for x = [h, th, hd, thd, hdd, thdd, mu...] (complex ok)."""
        h, th, hd, thd, hdd, thdd = x[:6]
        mu = x[6:]
        n = self.aero.n
        ct, st = np.cos(th), np.sin(th)
        dt = np.result_type(x)
        H = np.zeros((n, 4, 3), dt)
        H[:, 0] = np.array([0.0, 0.0, -1.0]) * h
        H[:, 1] = [0, -1, 0]
        H[:, 2] = np.array([ct, 0 * ct, st])
        H[:, 3] = np.array([-st, 0 * st, ct])
        dHh = np.zeros((4, 3))
        dHh[0] = [0, 0, -1]
        dHt = np.zeros((4, 3), dt)
        dHt[2] = H[0, 3]
        dHt[3] = -H[0, 2]
        Hd = np.broadcast_to(dHh * hd + dHt * thd, (n, 4, 3))
        Hdd = np.broadcast_to(dHh * hdd + dHt * thdd - np.array([0, 0, 1, 1])[:, None]
                              * H[0] * thd ** 2, (n, 4, 3))
        MU = np.broadcast_to(mu, (n, self.aero.N))
        f, mud = self.aero.strip_loads(H, Hd, Hdd, MU)
        w = self.aero.width[self.k]
        fk = f[self.k] / w
        return np.array([(fk * dHh).sum(), (fk * dHt).sum()]), mud[self.k]

    def jacobian(self):
        """d[Q; mu'] / dx at rest, zero inflow (complex step)."""
        nx = 6 + self.aero.N
        J = np.zeros((2 + self.aero.N, nx))
        for j in range(nx):
            x = np.zeros(nx, complex)
            x[j] = 1e-30j
            Qv, mud = self.Q(x)
            J[:, j] = np.concatenate([Qv.imag, mud.imag]) / 1e-30
        return J


def section_system(a, xth, r2, sigma, mu_m, U, N=8, model="unsteady"):
    """First-order model of the Hodges & Pierce typical section (b = 1,
    omega_theta = 1, rho = 1): state [h, th, hd, thd, mu]."""
    ts = TypicalSection(a, U, N=N, model=model)
    J = ts.jacobian()
    m = mu_m * np.pi
    Ms = m * np.array([[1.0, xth], [xth, r2]])
    Ks = m * np.diag([sigma ** 2, r2])
    Nm = ts.aero.N
    Qq, Qd, Qdd, Qmu = J[:2, :2], J[:2, 2:4], J[:2, 4:6], J[:2, 6:]
    Mq, Md, Mmu = J[2:, :2], J[2:, 2:4], J[2:, 6:]
    E = np.eye(4 + Nm)
    E[2:4, 2:4] = Ms - Qdd
    F = np.zeros((4 + Nm, 4 + Nm))
    F[:2, 2:4] = np.eye(2)
    F[2:4, :2] = -(Ks - Qq)
    F[2:4, 2:4] = Qd
    F[2:4, 4:] = Qmu
    F[4:, :2], F[4:, 2:4], F[4:, 4:] = Mq, Md, Mmu
    return E, F


HP = dict(a=-0.2, xth=0.1, r2=6 / 25, sigma=0.4, mu_m=20.0)


def theodorsen_k_method(a, xth, r2, sigma, mu_m):
    """Flutter speed U/(b w_theta) and frequency of the typical section
    with Theodorsen's exact loads by the k-method (g = 0, exact at the
    crossing), written from Bisplinghoff, Ashley & Halfman / Hodges &
    Pierce independently of aero/strips.py (b = 1, rho = 1, w_theta = 1)."""
    m = mu_m * np.pi
    Ms = m * np.array([[1.0, xth], [xth, r2]])
    Ks = m * np.diag([sigma ** 2, r2])

    def Z(k):
        C = theodorsen(k)
        ik = 1j / k
        # -L/w^2 and M/w^2 for unit h/b, theta (h down, theta nose up), U/w = 1/k
        Lh = np.pi * (-1.0) + 2 * np.pi * C * ik
        Lt = np.pi * (1j / k + a) + 2 * np.pi * C * (1 / k ** 2 + (0.5 - a) * ik)
        Mh = np.pi * (-a) + 2 * np.pi * (a + 0.5) * C * ik
        Mt = (np.pi * (-(0.5 - a) * ik + (1 / 8 + a * a))
              + 2 * np.pi * (a + 0.5) * C * (1 / k ** 2 + (0.5 - a) * ik))
        Aa = np.array([[-Lh, -Lt], [Mh, Mt]])
        z = np.linalg.eigvals(np.linalg.solve(Ks, Ms + Aa))
        return z

    from scipy.optimize import brentq
    # the flutter branch: the eigenvalue whose imaginary part changes sign
    ks = np.linspace(0.05, 2.0, 400)
    im = np.array([np.sort_complex(Z(k)).imag for k in ks])
    for col in range(2):
        sgn = np.sign(im[:, col])
        idx = np.flatnonzero(sgn[:-1] != sgn[1:])
        if idx.size:
            i = idx[-1]
            kf = brentq(lambda k: np.sort_complex(Z(k))[col].imag, ks[i], ks[i + 1])
            z = np.sort_complex(Z(kf))[col].real
            w = 1 / math.sqrt(z)
            return w / kf, w
    raise AssertionError("no flutter crossing")


def section_flutter(N=8, model="unsteady"):
    from scipy.optimize import brentq

    def growth(U):
        E, F = section_system(U=U, N=N, model=model, **HP)
        ev = np.linalg.eigvals(np.linalg.solve(E, F))
        osc = np.abs(ev.imag) > 1e-8
        return ev[osc].real.max(), ev[osc][np.argmax(ev[osc].real)]

    lo, hi = (1.5, 2.6) if model == "unsteady" else (0.3, 1.5)
    Uf = brentq(lambda U: growth(U)[0], lo, hi, xtol=1e-7)
    return Uf, abs(growth(Uf)[1].imag)


def test_typical_section_frequency_response_is_theodorsen_with_C_N():
    """The beam strip's generalized air forces on plunge and pitch at
    harmonic motion equal Theodorsen's with C(k) replaced by C_N(k) (to
    round-off: signs, axis position, apparent mass and inflow coupling), and
    are within the C_N truncation error (1.05e-2 relative to the circulatory
    part) of Theodorsen's exact ones."""
    a, U = -0.2, 1.7
    ts = TypicalSection(a, U)
    J = ts.jacobian()
    Qq, Qd, Qdd, Qmu = J[:2, :2], J[:2, 2:4], J[:2, 4:6], J[:2, 6:]
    Mq, Md, Mmu = J[2:, :2], J[2:, 2:4], J[2:, 6:]
    for k in (0.05, 0.1, 0.3, 0.6, 1.0, 1.5):
        w = k * U
        s = 1j * w
        Qs = (Qq + s * Qd + s * s * Qdd
              + Qmu @ np.linalg.solve(s * np.eye(ts.aero.N) - Mmu, Mq + s * Md))
        for C in (peters_lift_deficiency(k, 8)[0], theodorsen(k)):
            # Theodorsen: L (up) and M (nose up) for h = e^{st}, theta = e^{st}
            circ_h = 2 * np.pi * U * C * s
            circ_t = 2 * np.pi * U * C * (U + (0.5 - a) * s)
            Lh = np.pi * s * s + circ_h
            Lt = np.pi * (U * s - a * s * s) + circ_t
            Mh = np.pi * a * s * s + (a + 0.5) * circ_h
            Mt = (np.pi * (-(0.5 - a) * U * s - (1 / 8 + a * a) * s * s) + (a + 0.5) * circ_t)
            ref = np.array([[-Lh, -Lt], [Mh, Mt]])
            if C == theodorsen(k):
                circ = np.abs(np.array([[circ_h, circ_t], [circ_h, circ_t]]))
                assert np.all(np.abs(Qs - ref) <= 1.05e-2 * circ * np.array([[1], [0.5 + a]])
                              / np.abs(C) + 1e-12)
            else:
                np.testing.assert_allclose(Qs, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_typical_section_flutter_hodges_pierce():
    """Hodges & Pierce (2011) Sec. 5.6 section: a = -1/5, x_theta = 1/10,
    mu = 20, r^2 = 6/25, sigma = 2/5.  The beam's strip code with Peters
    N = 8 in a 2-DOF harness flutters where Theodorsen's exact k-method
    (computed here) does, within 0.5% (the N = 8 truncation error moves
    the crossing by ~0.2%); Hodges & Pierce give U_F/(b w_theta) ~ 2.17-2.18
    and omega/omega_theta ~ 0.65 for this case.  Divergence
    sqrt(mu r^2/(1 + 2a)) = sqrt(8) exactly (static, any inflow model).
    Quasi-steady strips flutter far too early (docs/theory/aerodynamics.md Sec. 4)."""
    Uk, wk = theodorsen_k_method(**HP)
    assert 2.15 < Uk < 2.22 and 0.6 < wk < 0.7
    Uf, wf = section_flutter(8)
    assert abs(Uf / Uk - 1) < 5e-3
    assert abs(wf / wk - 1) < 5e-3
    # divergence: the stiffness K_s - dQ/dq is singular at U = sqrt(8)
    from scipy.optimize import brentq

    def det(U):
        J = TypicalSection(HP["a"], U).jacobian()
        m = HP["mu_m"] * np.pi
        Ks = m * np.diag([HP["sigma"] ** 2, HP["r2"]])
        # static: lambda = 0 -> quasi-steady stiffness (mu eliminated)
        Kq = J[:2, :2] - J[:2, 6:] @ np.linalg.solve(J[2:, 6:], J[2:, :2])
        return np.linalg.det(Ks - Kq)

    Ud = brentq(det, 2.0, 3.5, xtol=1e-10)
    assert abs(Ud - math.sqrt(8)) < 1e-6
    Uq, _ = section_flutter(model="quasi_steady")
    assert Uq < 0.6 * Uk


# ------------------------------------------ mirrored wing, body motion

def test_mirrored_left_wing_lifts_the_same_way():
    """A left wing (w_x = +y, so w_z points down) at the same incidence,
    cl0, cm0 and flap deflection as the right wing is its mirror image:
    same upward lift and drag, same tip rise (static, flexible), mirrored
    spanwise force (strip frame sign s = -1, docs/theory/aerodynamics.md Sec. 1)."""
    th = 0.05
    c, s_ = math.cos(th), math.sin(th)
    res = {}
    for side, axes in (("right", pitched_axes(th)),
                       ("left", np.array([[0.0, 1.0, 0.0], [c, 0.0, s_], [s_, 0.0, -c]]))):
        m = wing(theta=th, cl0=0.2, cm0=-0.05,
                 flaps=(Flap("aileron", (2.0, 4.0), 1.0, -0.2),))
        mem = m.members[0]
        m.members[0] = dataclasses.replace(mem, root_axes=axes)
        m.index()
        sys = BeamSystem(m)
        sys.aero.delta[:] = 0.03
        st_res = solve_static(m, system=sys)
        st = sys.kin.evaluate(st_res.eps, order=1)
        fs, d = sys.aero.distribution(st)
        res[side] = (fs[:, 0].sum(0), st_res.H[-1, 0], sys.aero.sign[0], d["alpha"])
    (Fr, pr, sr, ar), (Fl, pl, sl, al) = res["right"], res["left"]
    assert sr == 1.0 and sl == -1.0
    assert Fr[2] > 0
    np.testing.assert_allclose(Fl, Fr * [1, -1, 1], rtol=1e-9, atol=1e-9 * Fr[2])
    np.testing.assert_allclose(pl, pr * [1, -1, 1], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(al, ar, atol=1e-12)


def test_body_motion_roll_damping_and_sink_rate():
    """Body-motion seam (BodyMotion): a rigid right wing rolling at p
    (about +x_B) sees upwash p s at span s, lift q c cl_a p s / V and the
    strip-theory roll damping moment -q c cl_a (p/V) L^3/3 (trapezoidal
    lumping of a quadratic integrand: relative error h^2/(2 L^2) = 0.2%
    for 16 node intervals); a body sinking at w (velocity -w z_B) sees
    alpha = atan(w/V) everywhere."""
    from strainbeam_ros.aero.strips import BodyVelocity as BodyMotion
    L, V, rho, c, cla = 4.0, 20.0, 1.2, 0.5, 6.0
    m = wing(n=8, L=L, theta=0.0, stiff=1e6, chord=c, V=V, rho=rho, lift_slope=cla)
    sys = BeamSystem(m)
    st = sys.kin.evaluate(m.eps0, order=1)
    p = 0.05
    sys.aero.body = BodyMotion(angular_velocity=np.array([p, 0.0, 0.0]))
    fs, _, d = sys.aero.strip_loads(st.H[sys.aero.nodes], steady=True, details=True)
    s = m.node_s[sys.aero.nodes]
    np.testing.assert_allclose(d["U_P"], p * s, rtol=1e-12, atol=1e-15)
    q = 0.5 * rho * V * V
    r = st.H[sys.aero.nodes, 0]
    Mx = np.cross(r, fs[:, 0]).sum(0)[0]
    ref = -q * c * cla * (p / V) * L ** 3 / 3
    assert abs(Mx / ref - 1) < 2.5e-3 and Mx < 0
    w = 0.4
    sys.aero.body = BodyMotion(velocity=np.array([0.0, 0.0, -w]))
    _, _, d = sys.aero.strip_loads(st.H[sys.aero.nodes], steady=True, details=True)
    np.testing.assert_allclose(d["alpha"], math.atan2(w, V), rtol=1e-12)
