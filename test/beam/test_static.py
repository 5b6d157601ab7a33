"""Static solutions (paper Eqs. 69-70) against closed forms and independent codes.

Discretization: strains are constant per element, so for a statically
determinate beam each element strain is the element average of the exact
one and tip displacements converge as O(ds^2).  Tolerances below are set
from that rate at the mesh used (and the convergence itself is checked).
"""

import numpy as np
import pytest
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

from beams import (DistributedLoad, LoadSet, LumpedMass, cantilever, member, rot_z,
                   section, tip_load, Model, Station)
from strainbeam_ros.errors import SolverError
from strainbeam_ros.beam.static import solve_static

EI = 50.0   # Table 1 flat bending stiffness [N m^2]
#: the elastica references are inextensible: a Table 1 beam with EA raised
#: from 1e6 N (axial strain P/EA would shift the tip by ~3e-4 L at
#: P L^2/EI = 10) to 1e11 N
STIFF_AXIAL = dict(sec=section(EA=1e11))


def tip(res, model, name="tip"):
    return res.H[model.stations[name].node, 0]


# ---------------------------------------------------------------- linear
def test_linear_tip_force_converges_at_second_order():
    """Euler-Bernoulli: w = P L^3 / (3 EI).  The constant-strain midpoint
    sum gives w_n = P L^3/(3 EI) (1 - 1/(4 n^2)) exactly; check that rate."""
    P = 1e-3
    errs = []
    for n in (4, 8, 16):
        m = cantilever(n)
        w = tip(solve_static(m, tip_load(m, force=(0, 0, P))), m)[2]
        errs.append(abs(w / (P / (3 * EI)) - 1))
        assert w / (P / (3 * EI)) == pytest.approx(1 - 1 / (4 * n * n), abs=1e-5)
    assert errs[0] / errs[1] == pytest.approx(4, rel=0.05)
    assert errs[1] / errs[2] == pytest.approx(4, rel=0.05)


def test_distributed_moment():
    """Uniform distributed moment m_y along the span: bending moment
    m (L - s), tip deflection m L^3 / (3 EI) (linear, O(ds^2))."""
    mu = 1e-3
    m = cantilever(32)
    loads = LoadSet(distributed=[DistributedLoad("wing", np.zeros(3), np.array([0, -mu, 0]))])
    w = tip(solve_static(m, loads), m)[2]
    assert w == pytest.approx(mu / (3 * EI), rel=2e-3)


def test_distributed_force_and_s_range():
    """Uniform w on the whole span: w L^4 / (8 EI); on the outer half only:
    Euler-Bernoulli superposition w (41/384) L^4 / EI."""
    q = 1e-3
    m = cantilever(32)
    full = LoadSet(distributed=[DistributedLoad("wing", np.array([0, 0, q]), np.zeros(3))])
    assert tip(solve_static(m, full), m)[2] == pytest.approx(q / (8 * EI), rel=2e-3)
    half = LoadSet(distributed=[DistributedLoad("wing", np.array([0, 0, q]), np.zeros(3),
                                                s_range=(0.5, 1.0))])
    assert tip(solve_static(m, half), m)[2] == pytest.approx(q * 41 / 384 / EI, rel=2e-3)


def test_gravity_with_mass_offset():
    """Gravity on a cantilever whose centre of mass sits at r_y off the
    reference line: sag m g L^4 / (8 EI_y) and tip twist
    -m g r_y L^2 / (2 GJ) (the weight at +y gives a torque -m g r_y about
    x).  Small loads, linear theory."""
    g, ry, mass = 1e-3, 0.02, 0.1
    m = cantilever(32, sec=section(cg=(ry, 0.0)), gravity=(0, 0, -g))
    r = solve_static(m)
    assert tip(r, m)[2] == pytest.approx(-mass * g / (8 * EI), rel=2e-3)
    twist = r.eps[:, 1].sum() * (1 / 32)
    assert twist == pytest.approx(-mass * g * ry / (2 * 80.0), rel=1e-6)


def test_lumped_mass_under_gravity():
    """A tip mass M on a (nearly) massless beam: M g L^3 / (3 EI); its
    centre-of-mass offset along w_x adds the moment M g r_x."""
    M, g, rx = 0.5, 1e-3, 0.1
    m = cantilever(32, sec=section(m=1e-9), gravity=(0, 0, -g),
                   lumped=[LumpedMass("wing", 1.0, M, np.array([rx, 0, 0]), np.zeros((3, 3)))])
    w = tip(solve_static(m), m)[2]
    ref = -M * g / (3 * EI) - M * g * rx / (2 * EI)
    assert w == pytest.approx(ref, rel=1e-3)


def test_composite_coupling_closed_form():
    """Paper Table 2 coupled stiffness, small tip force F_z.  Each element
    strain is k^-1 [0, 0, -F (L - s), 0] averaged, so (linear theory):
    tip twist -C_23 F L^2 / 2 (exact), tip z  C_33 F L^3/3, tip y
    -C_43 F L^3/3 (to O(ds^2)), with C = k^-1."""
    k = np.array([[2.23e6, 0, -1.47e3, -5.24e4], [0, 63.2, 0, 0],
                  [-1.47e3, 0, 126.0, 34.7], [-5.24e4, 0, 34.7, 6.92e3]])
    k[1, 2] = k[2, 1] = 2.0   # add bending-twist coupling to exercise k_xy
    C = np.linalg.inv(k)
    F = 1e-3
    m = cantilever(32, sec=section(stiffness=k))
    r = solve_static(m, tip_load(m, force=(0, 0, F)))
    p = tip(r, m)
    assert r.eps[:, 1].sum() / 32 == pytest.approx(-C[1, 2] * F / 2, rel=1e-5)
    assert p[2] == pytest.approx(C[2, 2] * F / 3, rel=2e-3)
    assert p[1] == pytest.approx(-C[3, 2] * F / 3, rel=2e-3)
    assert p[1] != 0


def test_initially_curved_beam_out_of_plane_load():
    """Quarter-circle cantilever (initial curvature k_z = 1/R) with a tip
    force normal to its plane: Castigliano gives
    P R^3 [pi/(4 EI) + (3 pi/4 - 2)/GJ] (Timoshenko & Young).  Also: the
    unloaded beam is exactly the arc, tip at (R, R, 0)."""
    R, P = 1.0, 1e-3
    m = cantilever(32, L=np.pi / 2 * R, eps0=[0, 0, 0, 1 / R])
    r0 = solve_static(m)
    assert np.allclose(tip(r0, m), [R, R, 0], atol=1e-12)
    d = tip(solve_static(m, tip_load(m, force=(0, 0, P))), m) - tip(r0, m)
    ref = P * R ** 3 * (np.pi / 4 / EI + (3 * np.pi / 4 - 2) / 80.0)
    assert d[2] == pytest.approx(ref, rel=1e-3)


def test_split_beam_statics():
    """A member splitting into two branches (paper Fig. 3b).  A load on one
    branch: the root member carries the whole moment (closed form), the
    unloaded branch stays straight and turns rigidly with the split node."""
    P = 1e-3
    model = Model([member("root", 8, 0.5), member("front", 8, 0.5, parent="root", s=0.5, axes=rot_z(0.3)),
                   member("rear", 8, 0.5, parent="root", s=0.5, axes=rot_z(-0.3))],
                  stations={"front_tip": Station("front_tip", "front", 0.5),
                            "rear_tip": Station("rear_tip", "rear", 0.5)}).index()
    r = solve_static(model, tip_load(model, force=(0, 0, P), station="front_tip"))
    rear = model.member_elements("rear")
    assert np.abs(r.eps[rear]).max() < 1e-12
    # rear tip = split node + 0.5 * (its w_x)
    split = model.member_nodes("rear")[0]
    assert np.allclose(r.H[model.stations["rear_tip"].node, 0],
                       r.H[split, 0] + 0.5 * r.H[split, 1], atol=1e-13)
    # root element moment: force P at the front tip, arm measured along x
    xf = 0.5 + 0.5 * np.cos(0.3)
    root_e = model.member_elements("root")
    s_mid = (np.arange(8) + 0.5) * 0.5 / 8
    assert np.allclose(-r.eps[root_e, 2] * EI, P * (xf - s_mid), rtol=1e-3)


# ---------------------------------------------------------------- nonlinear
def elastica_tip(alpha):
    """Bisshopp & Drucker (1945) closed form of the cantilever under a dead
    tip load, alpha = P L^2 / EI: (horizontal shortening u/L, vertical
    deflection w/L) from complete and incomplete elliptic integrals."""
    def residual(t0):
        k = np.sqrt((1 + np.sin(t0)) / 2)
        phi1 = np.arcsin(1 / (k * np.sqrt(2)))
        return ellipk(k ** 2) - ellipkinc(phi1, k ** 2) - np.sqrt(alpha)
    t0 = brentq(residual, 1e-12, np.pi / 2 - 1e-12)
    k = np.sqrt((1 + np.sin(t0)) / 2)
    phi1 = np.arcsin(1 / (k * np.sqrt(2)))
    w = 1 - 2 / np.sqrt(alpha) * (ellipe(k ** 2) - ellipeinc(phi1, k ** 2))
    return 1 - np.sqrt(2 * np.sin(t0) / alpha), w


def test_elastica_reference_matches_published_table():
    """The elliptic-integral reference reproduces Mattiasson (1981), Table 1."""
    for alpha, u, w in [(1, 0.05643, 0.30172), (2, 0.16064, 0.49346),
                        (5, 0.38763, 0.71379), (10, 0.55500, 0.81061)]:
        assert elastica_tip(alpha) == pytest.approx((u, w), abs=1e-5)


@pytest.mark.parametrize("alpha", [1.0, 5.0, 10.0, 20.0])
def test_large_deflection_dead_tip_load(alpha):
    """Newton with load stepping up to P L^2 / EI = 20 (issue 2).  With 32
    elements the O(ds^2) error is below 1e-3 L (measured 2e-4 at 20)."""
    m = cantilever(32, **STIFF_AXIAL)
    r = solve_static(m, tip_load(m, force=(0, 0, alpha * EI)))
    assert r.converged
    u_ref, w_ref = elastica_tip(alpha)
    p = tip(r, m)
    assert 1 - p[0] == pytest.approx(u_ref, abs=1e-3)
    assert p[2] == pytest.approx(w_ref, abs=1e-3)


def test_large_deflection_converges_with_refinement():
    """Error at P L^2 / EI = 10 falls ~4x per mesh doubling."""
    u_ref, w_ref = elastica_tip(10.0)
    errs = []
    for n in (8, 16, 32):
        m = cantilever(n, **STIFF_AXIAL)
        p = tip(solve_static(m, tip_load(m, force=(0, 0, 10 * EI))), m)
        errs.append(np.hypot(1 - p[0] - u_ref, p[2] - w_ref))
    assert 3.0 < errs[0] / errs[1] < 5.0 and 3.0 < errs[1] / errs[2] < 5.0


def test_tip_moment_rolls_into_full_circle():
    """M = 2 pi EI / L (dead or follower: a pure end moment stays in the
    bending plane) gives k_y = -2 pi / L exactly: the tip returns to the
    root with its tangent along +x."""
    m = cantilever(8)
    for follower in (False, True):
        r = solve_static(m, tip_load(m, moment=(0, -2 * np.pi * EI, 0), follower=follower))
        assert np.allclose(r.eps[:, 2], -2 * np.pi, atol=1e-9)
        assert np.allclose(tip(r, m), 0, atol=1e-12)


def planar_bvp(alpha, follower):
    """Independent reference: the planar elastica EI theta'' = -P cos(theta
    - theta_L) (follower force normal to the tip) or -P cos(theta) (dead),
    theta(0) = 0, theta'(L) = 0, solved by scipy's collocation BVP solver;
    returns the tip (x, z)."""
    s = np.linspace(0, 1, 201)

    def f(s, y, p):
        th_l = p[0] if follower else 0.0
        return np.vstack([y[1], -alpha * np.cos(y[0] - th_l), np.cos(y[0]), np.sin(y[0])])

    def bc(ya, yb, p):
        return np.array([ya[0], yb[1], ya[2], ya[3], (yb[0] - p[0])])

    guess = np.vstack([0.5 * s, 0.5 + 0 * s, s, 0.25 * s * s])
    sol = solve_bvp(f, bc, s, guess, p=[0.5], tol=1e-10, max_nodes=20000)
    assert sol.success
    return sol.y[2, -1], sol.y[3, -1]


@pytest.mark.parametrize("alpha", [2.0, 5.0])
def test_follower_vs_dead_tip_force(alpha):
    """A follower force normal to the tip and a dead vertical force of the
    same size, against the BVP reference: the follower bends further (it
    keeps pushing normal to the beam); 32 elements, 1e-3 L."""
    m = cantilever(32, **STIFF_AXIAL)
    for follower in (False, True):
        r = solve_static(m, tip_load(m, force=(0, 0, alpha * EI), follower=follower))
        x, z = planar_bvp(alpha, follower)
        p = tip(r, m)
        assert p[0] == pytest.approx(x, abs=1e-3)
        assert p[2] == pytest.approx(z, abs=1e-3)
    xd, _ = planar_bvp(alpha, False)
    xf, _ = planar_bvp(alpha, True)
    assert xf < xd


def test_fixed_point_agrees_with_newton_and_stalls_for_large_loads():
    """Paper Eq. 69/70 iteration: same answer as Newton at a moderate load;
    at P L^2 / EI = 10 it does not converge (docs/theory/statics.md), which
    is reported as a SolverError, never a silent answer."""
    m = cantilever(16)
    loads = tip_load(m, force=(0, 200.0 / 50, 30.0 / 50))
    rn = solve_static(m, loads)
    rf = solve_static(m, loads, method="fixed_point")
    assert np.allclose(rn.eps, rf.eps, atol=1e-8)
    with pytest.raises(SolverError):
        solve_static(m, tip_load(m, force=(0, 0, 10 * EI)), method="fixed_point", max_iter=300)


def test_paper_section_3_1_case():
    """Paper Sec. 3.1: Table 1 beam, tip force (0, 200, 30) N.  The strain
    model converges with refinement (paper Fig. 7); the 16- and
    32-element tips agree within 0.3% of the span."""
    res = []
    for n in (16, 32):
        m = cantilever(n)
        r = solve_static(m, tip_load(m, force=(0, 200.0, 30.0)))
        assert r.converged
        res.append(tip(r, m))
    assert np.abs(res[0] - res[1]).max() < 3e-3
